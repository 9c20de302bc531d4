"""Converters between the standard messages of the bam topics and plain numpy arrays.

Every ``*_from_msg`` validates: wrong names, wrong length, wrong frame or non-finite values raise
:class:`~bam_msgs_py.names.ContractError` with a message saying what was wrong. Every ``fill_*``
writes into an existing message so the 1 kHz paths can reuse one message object.

The 1 kHz streams also have serialized forms, for publishers that publish bytes and raw
subscriptions (``raw=True``): ``*_cdr`` encode and ``*_from_cdr`` decode the standard CDR of the
same message types (:mod:`bam_msgs_py.cdr`), with the same checks and the same errors as their
message counterparts, and no message object. A message in the stream's fixed layout (our names,
frame, sequence lengths) is one ``struct`` call; any other message of the type is decoded in
full and checked (e.g. an extra effort sequence, another frame: the frame error of the message
path), and bytes that are no CDR of the type are a :class:`~bam_msgs_py.cdr.CdrError` (a
ContractError). About 20 µs less per message received and 10 µs less per message published than
rclpy's deserialize/serialize plus the message converters (bench/graph_latency.py).
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from bam_msgs_py.cdr import (
    JointStateLayout,
    WrenchLayout,
    decode_joint_state,
    decode_wrench,
)
from bam_msgs_py.names import (
    ACTUATOR_NAMES,
    BASE_FRAME,
    FT_FRAME,
    JOINT_NAMES,
    ContractError,
)

_NS = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time → integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def ns_to_stamp(ns: int, out: Time | None = None) -> Time:
    """Integer nanoseconds → builtin_interfaces/Time (written into ``out`` if given)."""
    if ns < 0:
        raise ContractError(f"negative stamp {ns} ns")
    t = out if out is not None else Time()
    t.sec, t.nanosec = divmod(int(ns), _NS)
    return t


def _check_finite(values: Sequence[float], what: str) -> None:
    """ContractError if any of the floats ``values`` is nan or ±inf (a plain-float loop: ~0.2 µs
    for the 3-4 values of a 1 kHz input, np.all ~2 µs)."""
    for v in values:
        if v - v != 0.0:  # nan or ±inf
            raise ContractError(f"{what} has non-finite values: {list(values)}")


def _finite(values: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        _check_finite(arr.tolist(), what)
    elif not np.all(np.isfinite(arr)):
        raise ContractError(f"{what} has non-finite values: {arr.tolist()}")
    return arr


def _finite_floats(values: Sequence[float] | np.ndarray, what: str) -> array.array:
    """``values`` as an ``array.array('d')`` (what the message fields hold), all finite.

    The 1 kHz ``fill_*`` paths use this instead of numpy: a plain-float check of 3-4 values, and
    an ``array.array`` is taken by the generated message setters as is (a list is re-validated
    element by element). Same checks and error text as :func:`_finite`.
    """
    try:
        out = array.array("d", values)
    except TypeError:  # e.g. numpy integers, or a non-flat sequence
        arr = _finite(values, what)
        if arr.ndim != 1:
            raise ContractError(f"{what}: need a flat sequence, got shape {arr.shape}") from None
        out = array.array("d", arr.tolist())
    _check_finite(out, what)
    return out


def _check_names(names: Sequence[str], expected: Sequence[str], what: str) -> None:
    if tuple(names) != tuple(expected):
        raise ContractError(f"{what}: names {list(names)} != expected {list(expected)}")


@dataclass(frozen=True, slots=True)
class JointSample:
    """One joint-state sample: stamp (ns), position (rad, rad, m), velocity (rad/s, rad/s, m/s)."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True, slots=True)
class WrenchSample:
    """One wrench sample: stamp (ns), frame id, force (N), torque (N·m)."""

    stamp_ns: int
    frame_id: str
    force: np.ndarray
    torque: np.ndarray


def _check_joint_state(names: Sequence[str], n_position: int, n_velocity: int) -> None:
    _check_names(names, JOINT_NAMES, "joint state")
    n = len(JOINT_NAMES)
    if n_position != n or n_velocity != n:
        raise ContractError(
            f"joint state: need {n} positions and velocities, got {n_position} and {n_velocity}"
        )


def joint_state_from_msg(msg: JointState) -> JointSample:
    """Validate a ``/bam/joint_states`` message and return its arrays."""
    _check_joint_state(msg.name, len(msg.position), len(msg.velocity))
    return JointSample(
        stamp_to_ns(msg.header.stamp),
        _finite(msg.position, "joint position"),
        _finite(msg.velocity, "joint velocity"),
    )


def fill_joint_state(
    msg: JointState, stamp_ns: int, position: Sequence[float], velocity: Sequence[float]
) -> JointState:
    """Write a ``/bam/joint_states`` message (names, frame-less header, position, velocity)."""
    pos = _finite_floats(position, "joint position")
    vel = _finite_floats(velocity, "joint velocity")
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = BASE_FRAME
    if tuple(msg.name) != JOINT_NAMES:
        msg.name = list(JOINT_NAMES)
    msg.position = pos
    msg.velocity = vel
    if len(msg.effort):
        msg.effort = array.array("d")
    return msg


def command_from_msg(msg: JointState) -> tuple[int, np.ndarray]:
    """Validate a ``/bam/command`` message; return (stamp ns, efforts in ACTUATOR_NAMES order).

    Brake efforts must be ≥ 0 (a brake has no sign); the motor effort is signed.
    """
    _check_command(msg.name, len(msg.effort))
    effort = _finite(msg.effort, "command effort")
    _check_brakes(effort.tolist())
    return stamp_to_ns(msg.header.stamp), effort


def _check_command(names: Sequence[str], n_effort: int) -> None:
    _check_names(names, ACTUATOR_NAMES, "command")
    if n_effort != len(ACTUATOR_NAMES):
        raise ContractError(f"command: need {len(ACTUATOR_NAMES)} efforts, got {n_effort}")


def _check_brakes(effort: Sequence[float]) -> None:
    """A brake has no sign: the brake efforts (the first three) must be >= 0."""
    if len(effort) == len(ACTUATOR_NAMES) and (
        effort[0] < 0.0 or effort[1] < 0.0 or effort[2] < 0.0
    ):
        raise ContractError(f"command: brake torques must be >= 0 N·m, got {list(effort[:3])}")


def _fill_per_actuator(
    msg: JointState, stamp_ns: int, values: array.array, what: str
) -> JointState:
    if len(values) != len(ACTUATOR_NAMES):
        raise ContractError(f"{what}: need {len(ACTUATOR_NAMES)} values, got ({len(values)},)")
    ns_to_stamp(stamp_ns, msg.header.stamp)
    if tuple(msg.name) != ACTUATOR_NAMES:
        msg.name = list(ACTUATOR_NAMES)
    if len(msg.position):
        msg.position = array.array("d")
    if len(msg.velocity):
        msg.velocity = array.array("d")
    msg.effort = values
    return msg


def fill_command(msg: JointState, stamp_ns: int, effort: Sequence[float]) -> JointState:
    """Write a ``/bam/command`` message from efforts in ACTUATOR_NAMES order (N·m)."""
    arr = _finite_floats(effort, "command effort")
    _check_brakes(arr)
    return _fill_per_actuator(msg, stamp_ns, arr, "command efforts")


def actuator_state_from_msg(msg: JointState) -> tuple[int, np.ndarray]:
    """Validate a ``/bam/actuator_state`` message; return (stamp ns, currents in A)."""
    _check_names(msg.name, ACTUATOR_NAMES, "actuator state")
    if len(msg.effort) != len(ACTUATOR_NAMES):
        raise ContractError(f"actuator state: need {len(ACTUATOR_NAMES)} currents")
    return stamp_to_ns(msg.header.stamp), _finite(msg.effort, "actuator current")


def fill_actuator_state(msg: JointState, stamp_ns: int, current_a: Sequence[float]) -> JointState:
    """Write a ``/bam/actuator_state`` message: measured coil currents (A) in ``effort``."""
    return _fill_per_actuator(
        msg, stamp_ns, _finite_floats(current_a, "actuator current"), "actuator currents"
    )


def _all_finite(*values: float) -> bool:
    """Every value finite: plain-float checks (six take ~0.3 µs, np.all twice ~4 µs)."""
    isfinite = math.isfinite
    return all(isfinite(v) for v in values)


def _check_frame(frame_id: str, expected_frame: str) -> None:
    if frame_id != expected_frame:
        raise ContractError(f"wrench: frame_id {frame_id!r} != expected {expected_frame!r}")


def wrench_from_msg(msg: WrenchStamped, expected_frame: str) -> WrenchSample:
    """Validate a WrenchStamped against its expected frame id and return its arrays."""
    _check_frame(msg.header.frame_id, expected_frame)
    f, t = msg.wrench.force, msg.wrench.torque
    force = np.array([f.x, f.y, f.z], dtype=float)
    torque = np.array([t.x, t.y, t.z], dtype=float)
    fx, fy, fz = force.tolist()
    tx, ty, tz = torque.tolist()
    if not _all_finite(fx, fy, fz, tx, ty, tz):
        raise ContractError(
            f"wrench: non-finite values force={force.tolist()} torque={torque.tolist()}"
        )
    return WrenchSample(stamp_to_ns(msg.header.stamp), msg.header.frame_id, force, torque)


def _wrench_values(
    frame_id: str, force: Sequence[float], torque: Sequence[float]
) -> tuple[float, float, float, float, float, float]:
    """The six floats of an outgoing wrench, checked (frame known, values finite)."""
    if frame_id not in _WRENCH_LAYOUTS:
        raise ContractError(f"wrench: unknown frame_id {frame_id!r}")
    fx, fy, fz = force
    tx, ty, tz = torque
    fx, fy, fz, tx, ty, tz = float(fx), float(fy), float(fz), float(tx), float(ty), float(tz)
    if not _all_finite(fx, fy, fz, tx, ty, tz):
        raise ContractError("wrench: non-finite values")
    return fx, fy, fz, tx, ty, tz


def fill_wrench(
    msg: WrenchStamped,
    stamp_ns: int,
    frame_id: str,
    force: Sequence[float],
    torque: Sequence[float] = (0.0, 0.0, 0.0),
) -> WrenchStamped:
    """Write a WrenchStamped (force in N, torque in N·m) in the given frame."""
    fx, fy, fz, tx, ty, tz = _wrench_values(frame_id, force, torque)
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    w = msg.wrench
    w.force.x, w.force.y, w.force.z = fx, fy, fz
    w.torque.x, w.torque.y, w.torque.z = tx, ty, tz
    return msg


# ------------------------------------------------------------------ serialized (CDR) streams

_JOINT_STATE_LAYOUT = JointStateLayout(
    BASE_FRAME, JOINT_NAMES, len(JOINT_NAMES), len(JOINT_NAMES), 0
)
"""What :func:`fill_joint_state` writes: frame ``bam_base``, the joint names, q, q̇, no effort."""
_COMMAND_LAYOUT = JointStateLayout("", ACTUATOR_NAMES, 0, 0, len(ACTUATOR_NAMES))
"""What :func:`fill_command` writes: no frame, the actuator names, the four efforts only."""
_WRENCH_LAYOUTS = {frame: WrenchLayout(frame) for frame in (BASE_FRAME, FT_FRAME)}


def joint_state_cdr(stamp_ns: int, position: Sequence[float], velocity: Sequence[float]) -> bytes:
    """:func:`fill_joint_state` as CDR bytes (same checks)."""
    pos = _finite_floats(position, "joint position")
    vel = _finite_floats(velocity, "joint velocity")
    _check_joint_state(JOINT_NAMES, len(pos), len(vel))
    if stamp_ns < 0:
        raise ContractError(f"negative stamp {stamp_ns} ns")
    return _JOINT_STATE_LAYOUT.pack(stamp_ns, pos, vel)


def joint_state_from_cdr(
    data: bytes | memoryview,
) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """:func:`joint_state_from_msg` of a serialized message: (stamp ns, q, q̇) as tuples."""
    t = _JOINT_STATE_LAYOUT.unpack(data)
    if t is None:
        f = decode_joint_state(data)
        _check_joint_state(f.name, len(f.position), len(f.velocity))
        t = (f.stamp_ns, f.position, f.velocity, f.effort)
    _check_finite(t[1], "joint position")
    _check_finite(t[2], "joint velocity")
    return t[0], t[1], t[2]


def command_cdr(stamp_ns: int, effort: Sequence[float]) -> bytes:
    """:func:`fill_command` as CDR bytes (same checks)."""
    arr = _finite_floats(effort, "command effort")
    _check_brakes(arr)
    if len(arr) != len(ACTUATOR_NAMES):
        raise ContractError(
            f"command efforts: need {len(ACTUATOR_NAMES)} values, got ({len(arr)},)"
        )
    if stamp_ns < 0:
        raise ContractError(f"negative stamp {stamp_ns} ns")
    return _COMMAND_LAYOUT.pack(stamp_ns, (), (), arr)


def command_from_cdr(data: bytes | memoryview) -> tuple[int, list[float]]:
    """:func:`command_from_msg` of a serialized message: (stamp ns, the four efforts)."""
    t = _COMMAND_LAYOUT.unpack(data)
    if t is None:
        f = decode_joint_state(data)
        _check_command(f.name, len(f.effort))
        t = (f.stamp_ns, f.position, f.velocity, f.effort)
    effort = list(t[3])
    _check_finite(effort, "command effort")
    _check_brakes(effort)
    return t[0], effort


def wrench_cdr(
    stamp_ns: int,
    frame_id: str,
    force: Sequence[float],
    torque: Sequence[float] = (0.0, 0.0, 0.0),
) -> bytes:
    """:func:`fill_wrench` as CDR bytes (same checks)."""
    values = _wrench_values(frame_id, force, torque)
    if stamp_ns < 0:
        raise ContractError(f"negative stamp {stamp_ns} ns")
    return _WRENCH_LAYOUTS[frame_id].pack(stamp_ns, *values)


def wrench_from_cdr(
    data: bytes | memoryview, expected_frame: str
) -> tuple[int, tuple[float, float, float], tuple[float, float, float]]:
    """:func:`wrench_from_msg` of a serialized message: (stamp ns, force N, torque N·m)."""
    layout = _WRENCH_LAYOUTS.get(expected_frame)
    t = layout.unpack(data) if layout is not None else None
    if t is None:
        f = decode_wrench(data)
        _check_frame(f.frame_id, expected_frame)
        t = (f.stamp_ns, *f.force, *f.torque)
    stamp, fx, fy, fz, tx, ty, tz = t
    if not _all_finite(fx, fy, fz, tx, ty, tz):
        raise ContractError(f"wrench: non-finite values force={[fx, fy, fz]} torque={[tx, ty, tz]}")
    return stamp, (fx, fy, fz), (tx, ty, tz)
