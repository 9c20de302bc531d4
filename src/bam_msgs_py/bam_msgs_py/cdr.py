"""Standard CDR of ``sensor_msgs/JointState`` and ``geometry_msgs/WrenchStamped``, without ROS.

The bytes are those rmw_fastrtps writes (and ``rclpy.serialization.serialize_message``
returns): a 4-byte encapsulation header ``00 01 00 00`` (plain CDR, little endian, XCDR1), then
the fields in declaration order, each aligned to its own size (4 for int32, uint32 and the
lengths of strings and sequences, 8 for float64) counted from the end of the header. A string is
a uint32 length that counts its terminating NUL, the UTF-8 bytes and the NUL; a sequence is a
uint32 count and its elements (an empty sequence of float64 has no alignment after its count).
Padding bytes carry no value: Fast-CDR leaves whatever its buffer held, this module writes zeros
and never reads them. A buffer may go on past the message (``serialize_message`` returns
Fast-CDR's size estimate, longer after empty sequences; on the wire a message has its own
length): the readers ignore what follows (test/msgs/test_cdr.py checks all of it against
rclpy).

Two levels:

- :func:`encode_joint_state` / :func:`decode_joint_state` and :func:`encode_wrench` /
  :func:`decode_wrench`: any message of the type (any frame id, names, sequence lengths);
  decoding also reads big-endian CDR (``00 00``). Bad bytes raise :class:`CdrError`.
- :class:`JointStateLayout` and :class:`WrenchLayout`: the one byte layout of messages whose
  frame id, names and sequence lengths are fixed, packed and unpacked by one precompiled
  :class:`struct.Struct` each: the 1 kHz path. ``unpack`` returns None for bytes of any other
  layout (the caller then decodes them in full).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from operator import itemgetter
from typing import NamedTuple

from bam_msgs_py.names import ContractError

__all__ = [
    "ENCAPSULATION",
    "CdrError",
    "JointStateFields",
    "JointStateLayout",
    "WrenchFields",
    "WrenchLayout",
    "decode_joint_state",
    "decode_wrench",
    "encode_joint_state",
    "encode_wrench",
    "split_stamp",
]

ENCAPSULATION = b"\x00\x01\x00\x00"
"""Plain CDR, little endian (what rmw_fastrtps writes)."""
_BIG_ENDIAN = b"\x00\x00"
_NS = 1_000_000_000
_INT32_MAX = 2**31 - 1


class CdrError(ContractError):
    """Bytes that are not a CDR message of the expected type, or a value CDR cannot carry."""


class JointStateFields(NamedTuple):
    """A ``sensor_msgs/JointState``: header stamp (ns), frame id, names, position, velocity and
    effort (floats)."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class WrenchFields(NamedTuple):
    """A ``geometry_msgs/WrenchStamped``: header stamp (ns), frame id, force and torque."""

    stamp_ns: int
    frame_id: str
    force: tuple[float, float, float]
    torque: tuple[float, float, float]


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """Nanoseconds → (sec, nanosec) of ``builtin_interfaces/Time``; CdrError if negative or past
    int32 seconds."""
    sec, nanosec = divmod(stamp_ns, _NS)
    if stamp_ns < 0 or sec > _INT32_MAX:
        raise CdrError(f"stamp {stamp_ns} ns is outside builtin_interfaces/Time (0 .. 2^31 s)")
    return sec, nanosec


def _string(text: str) -> bytes:
    raw = text.encode("utf-8")
    if b"\x00" in raw:
        raise CdrError(f"string {text!r} holds a NUL character")
    return struct.pack("<I", len(raw) + 1) + raw + b"\x00"


# ------------------------------------------------------------------ fixed layouts


class _Plan:
    """A message's byte layout as constant bytes, padding and value fields, built field by field
    (offsets from the end of the encapsulation header), compiled into two structs: ``pack``
    (constants and zero padding in one ``s`` field per gap between value fields) and ``unpack``
    (constants as ``s`` fields to compare, padding skipped as ``x``)."""

    def __init__(self) -> None:
        self.offset = 0
        self._pack = ["<4s"]  # the encapsulation header
        self._unpack = ["<4s"]
        self._gap = bytearray()  # constant bytes (and zero padding) since the last value field
        self.gaps: list[bytes] = [ENCAPSULATION]
        self.checks: list[tuple[int, bytes]] = [(0, ENCAPSULATION)]
        self._n_unpacked = 1  # items the unpack struct returns so far
        self._pending_const = bytearray()  # constant bytes not yet closed into an unpack field

    def _close_const(self) -> None:
        if self._pending_const:
            self._unpack.append(f"{len(self._pending_const)}s")
            self.checks.append((self._n_unpacked, bytes(self._pending_const)))
            self._n_unpacked += 1
            self._pending_const = bytearray()

    def align(self, n: int) -> None:
        pad = -self.offset % n
        if pad:
            self._close_const()
            self._unpack.append(f"{pad}x")
            self._gap += bytes(pad)
            self.offset += pad

    def const(self, data: bytes) -> None:
        self._pending_const += data
        self._gap += data
        self.offset += len(data)

    def uint32(self, value: int) -> None:
        self.align(4)
        self.const(struct.pack("<I", value))

    def string(self, text: str) -> None:
        self.align(4)
        self.const(_string(text))

    def values(self, code: str, n: int, size: int) -> slice:
        """``n`` value fields of struct code ``code``, each ``size`` bytes (aligned first; none
        when ``n`` is 0): their slice of the unpacked tuple."""
        if n == 0:
            return slice(self._n_unpacked, self._n_unpacked)
        self.align(size)
        self._close_const()
        self._pack.append(f"{len(self._gap)}s{n}{code}")
        self.gaps.append(bytes(self._gap))
        self._gap = bytearray()
        self._unpack.append(f"{n}{code}")
        first = self._n_unpacked
        self._n_unpacked += n
        self.offset += n * size
        return slice(first, first + n)

    def compile(self) -> tuple[struct.Struct, struct.Struct]:
        self._close_const()
        pack_fmt = "".join(self._pack) + (f"{len(self._gap)}s" if self._gap else "")
        if self._gap:
            self.gaps.append(bytes(self._gap))
        return struct.Struct(pack_fmt), struct.Struct("".join(self._unpack))


def _header_plan(frame_id: str) -> _Plan:
    """The layout up to and with ``std_msgs/Header`` (stamp as values, frame id constant)."""
    plan = _Plan()
    plan.values("i", 1, 4)  # stamp.sec
    plan.values("I", 1, 4)  # stamp.nanosec
    plan.string(frame_id)
    return plan


class _Layout:
    """What both layouts share: the compiled structs and the check of the constant bytes."""

    size: int

    def _compile(self, plan: _Plan) -> None:
        self._pack, self._unpack = plan.compile()
        self.size = self._pack.size
        self._gaps = plan.gaps
        idx, expected = zip(*plan.checks, strict=True)
        self._const = itemgetter(*idx)
        self._expected = expected

    def _unpacked(self, data: bytes | bytearray | memoryview) -> tuple | None:
        """The unpacked items if ``data`` has this layout (up to 7 bytes after the message are
        ignored; a longer buffer takes the full decoder), else None."""
        if not 0 <= len(data) - self.size < 8:
            return None
        t = self._unpack.unpack_from(data)
        return t if self._const(t) == self._expected else None


class JointStateLayout(_Layout):
    """The CDR layout of JointState messages with this frame id, these names and sequence
    lengths: :meth:`pack` writes one, :meth:`unpack` reads one (None for any other layout)."""

    def __init__(
        self,
        frame_id: str,
        names: Sequence[str],
        n_position: int,
        n_velocity: int,
        n_effort: int,
    ) -> None:
        self.frame_id = frame_id
        self.names = tuple(names)
        self.lengths = (int(n_position), int(n_velocity), int(n_effort))
        plan = _header_plan(frame_id)
        plan.uint32(len(self.names))
        for name in self.names:
            plan.string(name)
        slices = []
        for n in self.lengths:
            plan.uint32(n)
            slices.append(plan.values("d", n, 8))
        self._slices = tuple(slices)
        self._compile(plan)
        # gaps: header, after sec, after nanosec, then one before each non-empty sequence and the
        # trailing constants (if any): the pack arguments are built in that order.
        self._g = tuple(self._gaps)

    def pack(
        self,
        stamp_ns: int,
        position: Sequence[float],
        velocity: Sequence[float],
        effort: Sequence[float] = (),
    ) -> bytes:
        """The message's bytes (values as they are: check finiteness first if it matters)."""
        if (len(position), len(velocity), len(effort)) != self.lengths:
            raise CdrError(
                f"JointState layout {self.lengths} cannot hold sequences of lengths "
                f"{(len(position), len(velocity), len(effort))}"
            )
        sec, nanosec = split_stamp(stamp_ns)
        g = self._g
        args: list = [g[0], g[1], sec, g[2], nanosec]
        i = 3
        for seq in (position, velocity, effort):
            if len(seq):
                args.append(g[i])
                args.extend(seq)
                i += 1
        if i < len(g):
            args.append(g[i])
        try:
            return self._pack.pack(*args)
        except struct.error as exc:
            raise CdrError(f"JointState values not packable: {exc}") from None

    def unpack(
        self, data: bytes | bytearray | memoryview
    ) -> tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None:
        """(stamp ns, position, velocity, effort) if ``data`` has this layout, else None."""
        t = self._unpacked(data)
        if t is None:
            return None
        p, v, e = self._slices
        return t[1] * _NS + t[2], t[p], t[v], t[e]


class WrenchLayout(_Layout):
    """The CDR layout of WrenchStamped messages in this frame: :meth:`pack` writes one,
    :meth:`unpack` reads one (None for any other layout)."""

    def __init__(self, frame_id: str) -> None:
        self.frame_id = frame_id
        plan = _header_plan(frame_id)
        plan.values("d", 6, 8)  # force x y z, torque x y z
        self._compile(plan)
        self._g = tuple(self._gaps)

    def pack(
        self,
        stamp_ns: int,
        fx: float,
        fy: float,
        fz: float,
        tx: float = 0.0,
        ty: float = 0.0,
        tz: float = 0.0,
    ) -> bytes:
        """The message's bytes (values as they are: check finiteness first if it matters)."""
        sec, nanosec = split_stamp(stamp_ns)
        g = self._g
        try:
            return self._pack.pack(g[0], g[1], sec, g[2], nanosec, g[3], fx, fy, fz, tx, ty, tz)
        except struct.error as exc:
            raise CdrError(f"WrenchStamped values not packable: {exc}") from None

    def unpack(
        self, data: bytes | bytearray | memoryview
    ) -> tuple[int, float, float, float, float, float, float] | None:
        """(stamp ns, fx, fy, fz, tx, ty, tz) if ``data`` has this layout, else None."""
        t = self._unpacked(data)
        if t is None:
            return None
        return (t[1] * _NS + t[2], *t[-6:])


# ------------------------------------------------------------------ any message


def encode_joint_state(fields: JointStateFields) -> bytes:
    """Any JointState as CDR bytes."""
    layout = JointStateLayout(
        fields.frame_id,
        fields.name,
        len(fields.position),
        len(fields.velocity),
        len(fields.effort),
    )
    return layout.pack(fields.stamp_ns, fields.position, fields.velocity, fields.effort)


def encode_wrench(fields: WrenchFields) -> bytes:
    """Any WrenchStamped as CDR bytes."""
    return WrenchLayout(fields.frame_id).pack(fields.stamp_ns, *fields.force, *fields.torque)


class _Reader:
    """Reads CDR fields in order (little or big endian, from the header), bounds-checked."""

    def __init__(self, data: bytes | bytearray | memoryview, what: str) -> None:
        self.data = memoryview(data).cast("B")
        self.what = what
        if len(self.data) < 4:
            raise CdrError(f"{what}: {len(self.data)} bytes, too short for a CDR message")
        head = bytes(self.data[:2])
        if head == ENCAPSULATION[:2]:
            self.endian = "<"
        elif head == _BIG_ENDIAN:
            self.endian = ">"
        else:
            raise CdrError(f"{what}: unsupported CDR encapsulation {bytes(self.data[:4]).hex()}")
        self.pos = 4

    def _take(self, n: int, align: int) -> int:
        start = self.pos + (-(self.pos - 4) % align)
        if start + n > len(self.data):
            raise CdrError(f"{self.what}: truncated at byte {start} (need {n} more)")
        self.pos = start + n
        return start

    def int32(self) -> int:
        return struct.unpack_from(self.endian + "i", self.data, self._take(4, 4))[0]

    def uint32(self) -> int:
        return struct.unpack_from(self.endian + "I", self.data, self._take(4, 4))[0]

    def string(self) -> str:
        n = self.uint32()
        if n == 0:
            return ""
        start = self._take(n, 1)
        raw = bytes(self.data[start : start + n])
        if raw[-1] != 0:
            raise CdrError(f"{self.what}: string at byte {start} is not NUL-terminated")
        try:
            return raw[:-1].decode("utf-8")
        except UnicodeDecodeError:
            raise CdrError(f"{self.what}: string at byte {start} is not UTF-8") from None

    def strings(self) -> tuple[str, ...]:
        n = self.uint32()
        if n * 4 > len(self.data) - self.pos:
            raise CdrError(f"{self.what}: {n} strings cannot fit in the message")
        return tuple(self.string() for _ in range(n))

    def doubles(self, n: int | None = None) -> tuple[float, ...]:
        if n is None:
            n = self.uint32()
            if n == 0:
                return ()
        if n * 8 > len(self.data) - self.pos:
            raise CdrError(f"{self.what}: {n} float64 values cannot fit in the message")
        return struct.unpack_from(f"{self.endian}{n}d", self.data, self._take(8 * n, 8))

    def stamp(self) -> int:
        sec = self.int32()
        return sec * _NS + self.uint32()


def decode_joint_state(data: bytes | bytearray | memoryview) -> JointStateFields:
    """Any JointState from its CDR bytes; CdrError if they are not one."""
    r = _Reader(data, "JointState")
    stamp = r.stamp()
    frame = r.string()
    names = r.strings()
    return JointStateFields(stamp, frame, names, r.doubles(), r.doubles(), r.doubles())


def decode_wrench(data: bytes | bytearray | memoryview) -> WrenchFields:
    """Any WrenchStamped from its CDR bytes; CdrError if they are not one."""
    r = _Reader(data, "WrenchStamped")
    stamp = r.stamp()
    frame = r.string()
    fx, fy, fz, tx, ty, tz = r.doubles(6)
    return WrenchFields(stamp, frame, (fx, fy, fz), (tx, ty, tz))
