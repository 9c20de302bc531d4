"""Fast, vectorized reading of the bam 1 kHz streams of a rosbag2 bag (MCAP or sqlite3) — no ROS.

Deserializing message by message costs ~45 µs each in Python (11 s for a 60 s session); here
only the wanted topics are read, their serialized messages grouped by byte length, one message
per group walked to find where the stamp and the float64 arrays sit, the group's fixed bytes
(names, frame id, sequence lengths) checked equal across it, and the numbers taken with one
``numpy`` view per field. Messages that do not fit a group's layout fall back to the lenient
deserializer of :mod:`bam_session.session_bag`. Every failure is a :class:`BagError` with
one sentence.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_msgs_py.names import (
    ACTUATOR_NAMES,
    JOINT_NAMES,
    PARAMETER_EVENT_TYPE,
    TOPIC_TYPES,
    ContractError,
    Topics,
    bag_topic_keys,
    label_in,
    resolve,
)
from bam_msgs_py.study_marks import STATUS_NAME as TRIAL_STATUS
from bam_session.session_bag import BagError, _custom_data, deserialize

__all__ = ["EXPECTED_LAYOUTS", "BagArrays", "ParameterChange", "Stream", "load_bag"]

FloatArray = NDArray[np.float64]
_U32 = struct.Struct("<I")


@dataclass
class Stream:
    """One topic's messages: header stamps (ns), receive times (ns), float fields (n, k).

    ``fields`` maps a field name to an (n, k) array: ``position``/``velocity``/``effort`` for
    JointState, ``force``/``torque`` for WrenchStamped. ``names`` the JointState names (first
    message) and ``frame_id`` the header frame of the first message."""

    topic: str
    msgtype: str
    stamp_ns: NDArray[np.int64]
    recv_ns: NDArray[np.int64]
    fields: dict[str, FloatArray]
    names: tuple[str, ...] = ()
    frame_id: str = ""
    valid: NDArray[np.bool_] | None = None
    """Which messages have the stream's shape (:data:`EXPECTED_LAYOUTS`, else the most common
    one): only those fill ``fields`` (the others' rows are NaN). None: all."""
    undecodable: int = 0
    """Messages that could not be deserialized at all (not valid either)."""

    @property
    def invalid(self) -> int:
        """Messages of another shape (left out of ``fields``; the undecodable ones not counted)."""
        if self.valid is None:
            return 0
        return int(self.valid.size - np.count_nonzero(self.valid)) - self.undecodable


@dataclass(frozen=True)
class ParameterChange:
    """One ``/parameter_events`` message: ``node`` (no leading slash) declared ``new`` and
    changed ``changed`` parameters (name → value) and deleted ``deleted``, at ``stamp_ns`` (the
    event's own stamp: the node's clock when it changed, device time in lockstep) received at
    ``recv_ns`` (bag time)."""

    stamp_ns: int
    recv_ns: int
    node: str
    new: dict[str, Any]
    changed: dict[str, Any]
    deleted: tuple[str, ...] = ()


@dataclass
class BagArrays:
    """What :func:`load_bag` found: streams by topic, decoded /diagnostics, metadata."""

    path: str
    streams: dict[str, Stream]
    diagnostics: list[tuple[int, dict[str, dict[str, str]]]]
    """(header stamp ns, {status name: {key: value}}) per /diagnostics message."""
    custom_data: dict[str, str]
    counts: dict[str, int] = field(default_factory=dict)
    """Messages per topic in the bag (every topic, also those not decoded)."""
    types: dict[str, str] = field(default_factory=dict)
    study_marks: list[tuple[int, dict[str, str]]] = field(default_factory=list)
    """(header stamp ns, key/values) of every ``bam_study: trial`` status on
    ``/bam/study/trial`` (:mod:`bam_msgs_py.study_marks`), in bag order."""
    parameter_events: list[ParameterChange] = field(default_factory=list)
    """``/parameter_events``, when the bag has them (bam's recorder records them)."""
    undecodable: dict[str, int] = field(default_factory=dict)
    """Messages per topic that could not be deserialized at all (skipped)."""
    namespace: str = "/"
    """The graph's namespace in the bag (``streams`` are keyed by the contract's names)."""


# ------------------------------------------------------------------ CDR layout of one message


def _align(pos: int, n: int) -> int:
    return pos + (-pos % n)


def _layout(
    body: bytes | memoryview, msgtype: str
) -> tuple[dict[str, tuple[int, int]], tuple[str, ...], str, list[tuple[int, int]]]:
    """Field → (byte offset in the body, number of doubles); names; frame id; the byte ranges
    that define the layout (string and sequence lengths, strings). Padding bytes are not in
    them: Fast-CDR leaves them uninitialised. Raises struct.error/ValueError on a bad message."""
    fixed: list[tuple[int, int]] = []
    (n,) = _U32.unpack_from(body, 8)
    frame = bytes(body[12 : 12 + n - 1]).decode("utf-8", "replace") if n else ""
    fixed.append((8, 12 + n))
    pos = 12 + n
    out: dict[str, tuple[int, int]] = {}
    names: list[str] = []
    if msgtype == "sensor_msgs/msg/JointState":
        pos = _align(pos, 4)
        (count,) = _U32.unpack_from(body, pos)
        fixed.append((pos, pos + 4))
        pos += 4
        for _ in range(count):
            pos = _align(pos, 4)
            (n,) = _U32.unpack_from(body, pos)
            names.append(bytes(body[pos + 4 : pos + 3 + n]).decode("utf-8", "replace"))
            fixed.append((pos, pos + 4 + n))
            pos += 4 + n
        for name in ("position", "velocity", "effort"):
            pos = _align(pos, 4)
            (count,) = _U32.unpack_from(body, pos)
            fixed.append((pos, pos + 4))
            pos += 4
            if count:
                pos = _align(pos, 8)
            out[name] = (pos, count)
            pos += 8 * count
    elif msgtype == "geometry_msgs/msg/WrenchStamped":
        pos = _align(pos, 8)
        out["force"] = (pos, 3)
        out["torque"] = (pos + 24, 3)
        pos += 48
    else:
        raise ValueError(f"no fast layout for {msgtype}")
    if pos > len(body):
        raise ValueError("message shorter than its layout")
    return out, tuple(names), frame, fixed


def _from_messages(msgs: list, msgtype: str) -> dict[str, FloatArray]:
    if msgtype == "sensor_msgs/msg/JointState":
        return {
            k: np.array([list(getattr(m, k)) for m in msgs], dtype=float)
            for k in ("position", "velocity", "effort")
        }
    f = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in msgs])
    tq = np.array([[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in msgs])
    return {"force": f.reshape(-1, 3), "torque": tq.reshape(-1, 3)}


Layout = tuple[tuple[str, ...], tuple[tuple[str, int], ...]]
"""A message's shape: its JointState names (empty for a wrench) and (field, count) pairs."""

EXPECTED_LAYOUTS: dict[str, Layout] = {
    Topics.JOINT_STATES: (JOINT_NAMES, (("position", 3), ("velocity", 3), ("effort", 0))),
    Topics.COMMAND: (ACTUATOR_NAMES, (("position", 0), ("velocity", 0), ("effort", 4))),
}
"""The shape a bam message of these streams has (names in order, field lengths): anything else
on the topic (a foreign publisher's message, a message of the wrong shape) is not valid. The
other streams (wrenches) have one shape only."""


def _decode_stream(
    topic: str, msgtype: str, raws: list[bytes], recv: list[int], expected: Layout | None = None
) -> Stream:
    """Vectorized decode of one topic's serialized messages (see the module docstring). Every
    message's shape is noted; ``fields`` hold the messages of the ``expected`` shape (else the
    most common one), :attr:`Stream.valid` says which those are."""
    n = len(raws)
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=n)
    stamp = np.zeros(n, dtype=np.int64)
    ok = np.zeros(n, dtype=bool)
    frame = ""
    bad = 0
    parts: list[tuple[NDArray[np.intp], Layout, dict[str, FloatArray]]] = []
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        sample = raws[int(idx[0])]
        if int(length) < 16 or bytes(sample[:2]) != b"\x00\x01":
            continue  # big-endian or garbage: the per-message path decides
        try:
            layout, nm, fr, ranges = _layout(memoryview(sample)[4:], msgtype)
        except (struct.error, ValueError):
            continue
        block = np.frombuffer(b"".join(raws[int(i)] for i in idx), dtype=np.uint8)
        block = block.reshape(idx.size, int(length))
        # bytes that must be equal in every message of the group: the layout-defining ones
        fixed = np.zeros(int(length), dtype=bool)
        fixed[:4] = True
        for a, b in ranges:
            fixed[4 + a : 4 + b] = True
        same = np.all(block[:, fixed] == block[0, fixed], axis=1)
        good = idx[same]
        block = block[same]
        if good.size == 0:
            continue
        sec = block[:, 4:8].copy().view("<i4").ravel().astype(np.int64)
        nsec = block[:, 8:12].copy().view("<u4").ravel().astype(np.int64)
        stamp[good] = sec * 1_000_000_000 + nsec
        vals = {
            name: block[:, 4 + off : 4 + off + 8 * cnt].copy().view("<f8").reshape(good.size, cnt)
            for name, (off, cnt) in layout.items()
        }
        shape = (nm, tuple((name, cnt) for name, (_off, cnt) in layout.items()))
        parts.append((good, shape, vals))
        ok[good] = True
        if not frame:
            frame = fr
    rest = np.flatnonzero(~ok)
    if rest.size:
        msgs, kept = [], []
        for i in rest.tolist():
            try:
                msgs.append(deserialize(raws[i], msgtype))
                kept.append(i)
            except BagError:
                bad += 1  # not even a message of its type: not valid, counted
        for i, m in zip(kept, msgs, strict=True):
            stamp[i] = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
            vals = _from_messages([m], msgtype)
            names = tuple(getattr(m, "name", ()))
            shape = (names, tuple((k, v.shape[1]) for k, v in vals.items()))
            parts.append((np.array([i], dtype=np.intp), shape, vals))
            if not frame:
                frame = m.header.frame_id
    weight: dict[Layout, int] = {}
    for idx, shape, _v in parts:
        weight[shape] = weight.get(shape, 0) + idx.size
    target = expected if expected is not None else max(weight, key=weight.__getitem__, default=None)
    valid = np.zeros(n, dtype=bool)
    fields: dict[str, FloatArray] = {}
    if target is not None:
        fields = {name: np.full((n, cnt), np.nan) for name, cnt in target[1]}
        for idx, shape, vals in parts:
            if shape != target:
                continue
            valid[idx] = True
            for name, arr in vals.items():
                fields[name][idx] = arr
    names = target[0] if target is not None and valid.any() else ()
    return Stream(
        topic, msgtype, stamp, np.asarray(recv, dtype=np.int64), fields, names, frame, valid, bad
    )


def _python_value(value: Any) -> Any:
    """A rcl_interfaces/ParameterValue (rosbags message) as a Python value."""
    attr = {
        1: "bool_value",
        2: "integer_value",
        3: "double_value",
        4: "string_value",
        5: "byte_array_value",
        6: "bool_array_value",
        7: "integer_array_value",
        8: "double_array_value",
        9: "string_array_value",
    }.get(int(value.type))
    if attr is None:
        return None
    v = getattr(value, attr)
    return (
        v.tolist()
        if isinstance(v, np.ndarray)
        else (list(v) if attr.endswith("array_value") else v)
    )


# ------------------------------------------------------------------ the bag


def open_reader(path: Path):
    """An opened rosbags Reader for a bag folder or a single .mcap/.db3 file."""
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise BagError(f"{path}: no such bag")
    target = path
    if path.is_file():
        if path.suffix not in (".mcap", ".db3"):
            raise BagError(f"{path}: not a rosbag2 bag (expected a bag folder, .mcap or .db3)")
        if not (path.parent / "metadata.yaml").is_file():
            raise BagError(
                f"{path}: no metadata.yaml beside it; pass the bag folder "
                "(ros2 bag reindex can recreate a lost metadata.yaml)"
            )
        target = path.parent
    elif not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: not a rosbag2 bag folder (no metadata.yaml)")
    try:
        reader = Reader(target)
        reader.open()
    except Exception as exc:  # rosbags raises several types for unreadable bags
        msg = " ".join(str(exc).split()) or type(exc).__name__
        if any(w in msg.lower() for w in ("magic", "truncat", "unexpected end", "too short")):
            raise BagError(
                f"{path}: truncated or corrupt ({msg}; an interrupted MCAP recording "
                "can be repaired with `mcap recover`)"
            ) from exc
        raise BagError(f"{path}: not a readable rosbag2 bag ({msg})") from exc
    return reader


def load_bag(
    path: str | Path,
    required: Iterable[str] = (Topics.JOINT_STATES,),
    optional: Iterable[str] = (Topics.WRENCH, Topics.VE_WRENCH, Topics.COMMAND),
    progress: Callable[[float], None] | None = None,
    namespace: str | None = None,
) -> BagArrays:
    """Read the ``required`` and ``optional`` stream topics, ``/diagnostics``, the study's trial
    marks and ``/parameter_events`` of a bag: of the graph in ``namespace`` (None: the one graph
    the bag holds, :func:`bam_msgs_py.names.bag_topic_keys`); the statuses and parameter events
    of other namespaces' nodes are left out.

    A required topic that is missing, has a foreign type or no messages raises BagError; an
    optional topic with a foreign type is ignored (absent from ``streams``). A message that
    cannot be deserialized, or of another shape than its stream's (:attr:`Stream.valid`), is
    skipped and counted, never fatal."""
    path = Path(path)
    required = tuple(required)
    wanted_topics = set(required) | set(optional)
    extra = {
        Topics.DIAGNOSTICS: TOPIC_TYPES[Topics.DIAGNOSTICS],
        Topics.STUDY_TRIAL: TOPIC_TYPES[Topics.STUDY_TRIAL],
        Topics.PARAMETER_EVENTS: PARAMETER_EVENT_TYPE,
    }
    reader = open_reader(path)
    try:
        all_conns = list(reader.connections)
        try:
            ns, keys = bag_topic_keys({c.topic for c in all_conns}, namespace)
        except ContractError as exc:
            raise BagError(f"{path}: {exc}") from exc
        conns = [c for c in all_conns if c.topic in keys]
        types = {keys[c.topic]: c.msgtype for c in conns}
        counts = {c.topic: 0 for c in all_conns}  # the bag's names, as `ros2 bag info` shows
        for c in all_conns:
            counts[c.topic] += int(getattr(c, "msgcount", 0) or 0)
        for topic in required:
            if topic not in types:
                raise BagError(
                    f"{path}: topic {resolve(topic, ns)} is missing (bag has: "
                    f"{', '.join(sorted(c.topic for c in all_conns)) or 'no topics'})"
                )
            if types[topic] != TOPIC_TYPES[topic]:
                raise BagError(
                    f"{path}: {topic} has type {types[topic]}, expected {TOPIC_TYPES[topic]}"
                )
        use = [
            c
            for c in conns
            if (keys[c.topic] in wanted_topics and c.msgtype == TOPIC_TYPES.get(keys[c.topic]))
            or extra.get(keys[c.topic]) == c.msgtype
        ]
        raws: dict[str, list[bytes]] = {keys[c.topic]: [] for c in use}
        recv: dict[str, list[int]] = {keys[c.topic]: [] for c in use}
        total = max(1, sum(int(getattr(c, "msgcount", 0) or 0) for c in use))
        tick = max(1, total // 50)
        k = 0
        try:
            for conn, ts, raw in reader.messages(connections=use):
                raws[keys[conn.topic]].append(raw)
                recv[keys[conn.topic]].append(ts)
                k += 1
                if progress is not None and k % tick == 0:
                    progress(min(0.8, 0.8 * k / total))
        except BagError:
            raise
        except Exception as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise BagError(f"{path}: truncated or corrupt ({msg})") from exc
    finally:
        reader.close()
    for topic in required:
        if not raws.get(topic):
            raise BagError(f"{path}: topic {topic} has no messages")
    streams: dict[str, Stream] = {}
    for i, (topic, rs) in enumerate(raws.items()):
        if topic in extra or not rs:
            continue
        streams[topic] = _decode_stream(
            topic, types[topic], rs, recv[topic], EXPECTED_LAYOUTS.get(topic)
        )
        if progress is not None:
            progress(0.8 + 0.15 * (i + 1) / len(raws))
    undecodable: dict[str, int] = {}

    def arrays(topic: str, mine: bool = False) -> list[tuple[int, dict[str, dict[str, str]]]]:
        """Each message's statuses; ``mine``: only those of this namespace's nodes (named
        without it; a message with none of them is left out)."""
        out = []
        for raw in raws.get(topic, []):
            try:
                m = deserialize(raw, TOPIC_TYPES[topic])
            except BagError:
                undecodable[topic] = undecodable.get(topic, 0) + 1
                continue
            st = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
            named = [(label_in(s.name, ns) if mine else s.name, s) for s in m.status]
            statuses = {n: {kv.key: kv.value for kv in s.values} for n, s in named if n is not None}
            if statuses or not mine:
                out.append((st, statuses))
        return out

    diags = arrays(Topics.DIAGNOSTICS, mine=True)
    marks = [
        (st, statuses[TRIAL_STATUS])
        for st, statuses in arrays(Topics.STUDY_TRIAL)
        if TRIAL_STATUS in statuses
    ]
    events = []
    for raw, ts in zip(
        raws.get(Topics.PARAMETER_EVENTS, []), recv.get(Topics.PARAMETER_EVENTS, []), strict=True
    ):
        try:
            m = deserialize(raw, PARAMETER_EVENT_TYPE, any_tail=True)
        except BagError:
            undecodable[Topics.PARAMETER_EVENTS] = undecodable.get(Topics.PARAMETER_EVENTS, 0) + 1
            continue
        node = label_in(str(m.node), ns)
        if node is None:  # a node of another namespace's graph
            continue
        events.append(
            ParameterChange(
                int(m.stamp.sec) * 1_000_000_000 + int(m.stamp.nanosec),
                int(ts),
                node,
                {p.name: _python_value(p.value) for p in m.new_parameters},
                {p.name: _python_value(p.value) for p in m.changed_parameters},
                tuple(p.name for p in m.deleted_parameters),
            )
        )
    if progress is not None:
        progress(1.0)
    return BagArrays(
        str(path),
        streams,
        diags,
        _custom_data(path),
        counts,
        types,
        marks,
        events,
        undecodable,
        ns,
    )


def stream_or_none(bag: BagArrays, topic: str) -> Stream | None:
    """The stream of ``topic`` if the bag has it with messages."""
    s = bag.streams.get(topic)
    return s if s is not None and s.stamp_ns.size else None


def custom_json(bag: BagArrays, key: str) -> Mapping[str, object]:
    """A JSON mapping stored in the bag metadata (``{}`` when absent or malformed)."""
    import json

    try:
        value = json.loads(bag.custom_data.get(key, "{}"))
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}
