"""Session bags: rosbag2 (MCAP, metadata version 9) written and read with ``rosbags`` (no ROS).

:class:`SessionWriter` stores serialized messages as they arrive and checks the 1 kHz streams
for completeness from their header stamps (every stream message carries the stamp of the driver
cycle it belongs to), so a recording that lost samples says so. :func:`read_session` turns a bag
written by us or by ``ros2 bag record`` into plain arrays for the metrics.

Over 500 lines because the writer's per-stream checks and the summary they feed are one
record of a recording, read back by the same module's reader.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_typestore

from bam_msgs_py.names import (
    ACTUATOR_NAMES,
    JOINT_NAMES,
    STREAM_TOPICS,
    TOPIC_TYPES,
    ContractError,
    Topics,
    bag_topic_keys,
    label_in,
    namespace_of,
    resolve,
)
from bam_session.stream_gaps import CAUSES, Gap, GapCounter, SequenceLanes, StreamGaps, classify

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_STAMP = struct.Struct("<iI")


class BagError(RuntimeError):
    """A bag that cannot be read as a bam session (missing, foreign, truncated, empty)."""


def deserialize(raw: bytes | memoryview, msgtype: str, any_tail: bool = False) -> Any:
    """Deserialize CDR like rclpy does: a rosbags message dataclass of ``msgtype``.

    Fast-CDR (and so rclpy and ``ros2 bag record``) aligns an empty trailing sequence of doubles,
    leaving up to 7 padding bytes that ``rosbags``' strict size check rejects; we decode with the
    same generated deserializer and accept trailing padding. ``any_tail``: accept any number of
    bytes after the message (a ParameterEvent: each empty sequence inside its parameters' values
    is aligned the same way, which rosbags' size count leaves out, so they add up).
    """
    if len(raw) < 4 or bytes(raw[:2]) not in {b"\x00\x00", b"\x00\x01"}:
        raise BagError(f"{msgtype}: invalid or unsupported CDR encapsulation")
    msgdef = _TYPESTORE.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
    try:
        message, pos = func(raw[4:], 0, msgdef.cls, _TYPESTORE)
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise BagError(f"{msgtype}: cannot deserialize ({exc})") from exc
    if not any_tail and 4 + pos + 8 < len(raw):
        raise BagError(f"{msgtype}: {len(raw) - 4 - pos} bytes left over after the message")
    return message


def header_stamp_ns(cdr: bytes | memoryview) -> int:
    """The header stamp (ns) of a serialized message that starts with std_msgs/Header (CDR LE)."""
    if len(cdr) < 12 or cdr[1] != 0x01:
        raise BagError("message is not little-endian CDR with a header")
    sec, nanosec = _STAMP.unpack_from(cdr, 4)
    return sec * 1_000_000_000 + nanosec


@dataclass
class StreamCheck:
    """Completeness of one 1 kHz stream: its gaps by header stamps
    (:class:`~bam_session.stream_gaps.GapCounter`: every stream message carries the stamp of the
    driver cycle it belongs to) and what its publishers lost by their publication sequence
    numbers (:class:`~bam_session.stream_gaps.SequenceLanes`), when the middleware gives them."""

    received: int = 0
    duplicates: int = 0
    """Messages with the stamp of the one before, other contents (a second publisher, a re-send
    that changed)."""
    reordered: int = 0
    """Messages older than the newest (each fills the gap that holds it, if any)."""
    resent: int = 0
    """Exact re-sends of the previous message (same stamp, same bytes), not stored: the lockstep
    driver sends sample 0 again until the graph answers it."""
    last_stamp_ns: int | None = None
    first_stamp_ns: int | None = None
    last_data: bytes | None = field(default=None, repr=False)
    counter: GapCounter | None = field(default=None, repr=False)
    writers: SequenceLanes = field(default_factory=SequenceLanes, repr=False)
    sequenced: int = 0
    """Messages that came with a publication sequence number."""
    others: int = 0
    """Messages of a second publisher while the stream's main one was publishing (a foreign
    commander): stored, but kept out of the gap count, duplicates and reordering."""
    _lane_counts: dict[int, int] = field(default_factory=dict, repr=False)
    _lane_seen: dict[int, int] = field(default_factory=dict, repr=False)
    _main: int = field(default=-1, repr=False)

    ALIVE_NS = 500_000_000
    """The stream's main publisher counts as publishing until this long (receive time) after
    its last message."""

    @property
    def missing(self) -> int:
        """Samples missing between the first and the newest stamp (jitter-robust)."""
        return 0 if self.counter is None else self.counter.missing

    def add(
        self,
        stamp_ns: int,
        period_ns: int,
        data: bytes | None = None,
        seq: int | None = None,
        recv_ns: int | None = None,
    ) -> bool:
        """Account for one message with header stamp ``stamp_ns`` (and serialized ``data``, its
        publication sequence number ``seq``, if given, received at ``recv_ns``); False for an
        exact re-send of the previous message (counted in :attr:`resent` only: the bag needs it
        once). With ``recv_ns``, a second publisher's message while the main one publishes
        counts in :attr:`others` only."""
        if self.counter is None:
            self.counter = GapCounter(period_ns)
        if seq is not None:
            self.sequenced += 1
            self.writers.add(int(seq), stamp_ns)
            if recv_ns is not None and self._other(self.writers.lane, recv_ns):
                self.others += 1
                return True
        last = self.last_stamp_ns
        if data is not None:
            if stamp_ns == last and data == self.last_data:
                self.resent += 1
                return False
            self.last_data = data
        self.received += 1
        if self.first_stamp_ns is None or stamp_ns < self.first_stamp_ns:
            self.first_stamp_ns = stamp_ns
        if last is not None:
            if stamp_ns == last:
                self.duplicates += 1
                return True
            if stamp_ns < last:
                self.reordered += 1
                self.counter.fill(stamp_ns)
                return True
        self.counter.add(stamp_ns)
        self.last_stamp_ns = stamp_ns
        return True

    def _other(self, lane: int, recv_ns: int) -> bool:
        """Count a message of ``lane`` received at ``recv_ns``; True if it is a second
        publisher's while the main one (the lane with the most messages) publishes: concurrent
        writers are not one stream (one after the other, as in a VE swap, they are)."""
        counts = self._lane_counts
        counts[lane] = counts.get(lane, 0) + 1
        main = self._main
        if main < 0 or counts[lane] > counts[main]:
            main = self._main = lane
        seen = self._lane_seen.get(main)
        self._lane_seen[lane] = recv_ns
        return lane != main and seen is not None and recv_ns - seen <= self.ALIVE_NS

    def stream_gaps(self, absent: list[tuple[int, int]] | None = None) -> StreamGaps:
        """The evidence for :func:`~bam_session.stream_gaps.classify` (not yet classified)."""
        gaps = [] if self.counter is None else self.counter.gaps()
        return StreamGaps(gaps, list(self.writers.lost_at), absent or [], list(self.writers.starts))


def _twin_lost(gaps: list[Gap], twin: list[Gap], span: tuple[int, int]) -> list[tuple[int, int]]:
    """Without sequence numbers: the samples of a driver stream's gaps that its twin stream has
    (the twin, recorded over ``span`` (first, last stamp, ns), has no gap of the same cycles
    there), as ``lost_at``."""
    out = []
    for g in gaps:
        if not span[0] <= g.after_ns < g.before_ns <= span[1]:
            continue
        both = sum(
            t.missing for t in twin if t.after_ns >= g.after_ns and t.before_ns <= g.before_ns
        )
        if g.missing > both:
            out.append((g.before_ns, g.missing - both))
    return out


@dataclass
class RecordingSummary:
    """What a recording holds, and what each 1 kHz stream misses and why
    (:mod:`bam_session.stream_gaps`): only samples that were published and are not in the bag
    (``lost``) make it incomplete; cycles the driver skipped, a planned gap (no VE publisher
    during a swap) and samples a node did not answer are reported, not failures."""

    path: str
    counts: dict[str, int] = field(default_factory=dict)
    streams: dict[str, StreamCheck] = field(default_factory=dict)
    driver_skipped: int | None = None
    """Cycles the driver itself reported skipped (missed deadlines, its loop status) while
    recording: a cross-check of the gaps the stamps attribute to it. None when unknown."""
    absent: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    """Per stream, intervals (ns, the recorder's clock) in which it had no publisher."""
    namespace: str = "/"
    """The graph's namespace (the streams are keyed by their :class:`~bam_msgs_py.names.Topics`
    names; :meth:`describe` names them resolved)."""

    @property
    def sequence_numbers(self) -> bool:
        """Whether the middleware numbered the stream messages (then ``lost`` is exact)."""
        return any(s.sequenced for s in self.streams.values())

    def gaps(self) -> dict[str, StreamGaps]:
        """Every stream's gaps with their causes (:func:`~bam_session.stream_gaps.classify`).
        Without sequence numbers a driver stream's gap is lost where its twin has the samples."""
        out = {t: s.stream_gaps(self.absent.get(t)) for t, s in self.streams.items()}
        if not self.sequence_numbers:
            pair = [self.streams.get(t) for t in (Topics.JOINT_STATES, Topics.WRENCH)]
            spans = [
                (c.first_stamp_ns, c.last_stamp_ns)
                for c in pair
                if c is not None and c.first_stamp_ns is not None and c.last_stamp_ns is not None
            ]
            if len(spans) == 2:
                js, wr = out[Topics.JOINT_STATES], out[Topics.WRENCH]
                js.lost_at = _twin_lost(js.gaps, wr.gaps, spans[1])
                wr.lost_at = _twin_lost(wr.gaps, js.gaps, spans[0])
        classify(out)
        return out

    def totals(self) -> dict[str, dict[str, int]]:
        """Per stream: missing samples in all and per cause."""
        return {t: g.totals() for t, g in self.gaps().items()}

    @property
    def lost(self) -> int:
        """Samples published but missing from the bag, over every stream."""
        return sum(t["lost"] for t in self.totals().values())

    @property
    def complete(self) -> bool:
        """True when nothing published is missing from the bag (module docstring)."""
        return self.lost == 0

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (the bag's ``bam.recording`` metadata): per stream its counts, its
        missing samples per cause, its largest gaps (at most 20), its losses (``lost_at``: stamp
        after the loss, count; at most 1000) and the intervals without a publisher that cover a
        gap (``absent``, ns; at most 1000): the evidence the bag analysis weighs again."""
        gaps = self.gaps()
        totals = {k: g.totals() for k, g in gaps.items()}
        lost = sum(t["lost"] for t in totals.values())
        streams: dict[str, object] = {}
        for k, s in self.streams.items():
            g = gaps[k]
            biggest = sorted(g.gaps, key=lambda x: -x.missing)[:20]
            streams[k] = {
                "received": s.received,
                **totals[k],
                "duplicates": s.duplicates,
                "reordered": s.reordered,
                "resent": s.resent,
                "writers": s.writers.writers,
                "others": s.others,
                "largest_gaps": [x.as_dict() for x in sorted(biggest, key=lambda x: x.after_ns)],
                "lost_at": [list(x) for x in s.writers.lost_at[:1000]],
                "absent": [
                    list(x)
                    for x in g.absent
                    if any(x[0] < gap.before_ns and x[1] > gap.after_ns for gap in g.gaps)
                ][:1000],
            }
        return {
            "path": self.path,
            "namespace": self.namespace,
            "complete": lost == 0,
            "lost": lost,
            "sequence_numbers": self.sequence_numbers,
            "driver_skipped": self.driver_skipped,
            "counts": dict(self.counts),
            "streams": streams,
        }

    def describe(self) -> str:
        """One human line per stream: what it misses, and why."""
        totals = self.totals()
        lost = sum(t["lost"] for t in totals.values())
        head = (
            "complete (nothing published is missing)"
            if lost == 0
            else f"INCOMPLETE ({lost} published samples are not in the bag)"
        )
        lines = [f"bag {self.path}: {head}"]
        if not self.sequence_numbers:
            lines.append(
                "  (no publication sequence numbers from the middleware: losses judged from the "
                "driver's two streams only)"
            )
        if self.driver_skipped:
            lines.append(
                f"  (the driver reports {self.driver_skipped} cycles it skipped itself while "
                "recording: missed deadlines, never published)"
            )
        for topic, s in self.streams.items():
            t = totals[topic]
            why = ", ".join(f"{t[c]} {CAUSE_TEXT[c]}" for c in CAUSES if t[c])
            lines.append(
                f"  {resolve(topic, self.namespace)}: {s.received} received, "
                f"{t['missing']} missing"
                + (f" ({why})" if why else "")
                + (f", {s.duplicates} duplicate" if s.duplicates else "")
                + (f", {s.reordered} reordered" if s.reordered else "")
                + (f", {s.writers.writers} publishers" if s.writers.writers > 1 else "")
                + (f" ({s.others} from a second one at the same time)" if s.others else "")
                + (f" ({s.resent} exact re-sends not stored)" if s.resent else "")
            )
            if t["lost"]:
                t0 = min(
                    (c.first_stamp_ns for c in self.streams.values() if c.first_stamp_ns),
                    default=0,
                )
                where = ", ".join(
                    f"{(stamp - t0) * 1e-9:.3f} s ({n})" for stamp, n in s.writers.lost_at[:5]
                )
                more = len(s.writers.lost_at) - 5
                lines.append(
                    f"    lost at {where}"
                    + (f" and {more} more places" if more > 0 else "")
                    + " (after the first sample)"
                )
        for topic, n in self.counts.items():
            if topic not in self.streams:
                lines.append(f"  {resolve(topic, self.namespace)}: {n} messages")
        return "\n".join(lines)


CAUSE_TEXT = {
    "lost": "lost in transport or recording",
    "driver_skipped": "skipped by the driver (never published)",
    "planned": "planned (no publisher)",
    "not_answered": "not answered by their publisher",
}
"""How the summaries name each cause of :data:`bam_session.stream_gaps.CAUSES`."""


COMPRESSIONS = ("zstd", "none")
"""The bag compressions :class:`SessionWriter` writes (MCAP chunk compression)."""


class SessionWriter:
    """Write serialized messages of the bam topics to an MCAP rosbag2 folder.

    ``custom_data`` (str → str) lands in the bag's metadata: the parameters in force, the seed.
    ``compression``: :data:`COMPRESSIONS` — ``"zstd"`` (default) compresses each MCAP chunk
    (1 MiB) with zstd, the MCAP format's own chunk compression, which every MCAP reader (``ros2
    bag``, rosbags, the ``mcap`` library, Foxglove) opens; ``"none"`` writes chunks as they are.
    ``bench/recorder_compression.py`` measures what it costs. ``namespace``: the graph's; the bag
    holds the topics' resolved names (``/left/bam/joint_states``, as ``ros2 bag record`` writes
    them), while :meth:`write` takes the :class:`~bam_msgs_py.names.Topics` names.
    """

    def __init__(
        self,
        path: str | Path,
        topics: Mapping[str, str] = TOPIC_TYPES,
        period_ns: int = 1_000_000,
        custom_data: Mapping[str, str] | None = None,
        compression: str = "zstd",
        namespace: str = "/",
    ) -> None:
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagError(
                f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}"
            )
        if self.path.exists():
            raise BagError(f"{self.path} exists already; bags are never overwritten")
        self._period_ns = period_ns
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == "zstd":
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._connections = {
            topic: self._writer.add_connection(
                resolve(topic, namespace), msgtype, typestore=_TYPESTORE
            )
            for topic, msgtype in topics.items()
        }
        self.summary = RecordingSummary(
            str(self.path),
            {t: 0 for t in topics},
            {t: StreamCheck() for t in topics if t in STREAM_TOPICS},
            namespace=namespace_of(namespace),
        )
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._closed = False

    def set_custom_data(self, key: str, value: str) -> None:
        """Add one metadata entry (before :meth:`close`)."""
        self._writer.set_custom_data(key, value)

    def write(
        self, topic: str, receive_ns: int, data: bytes | memoryview, seq: int | None = None
    ) -> None:
        """Store one serialized message received at ``receive_ns`` (bag time), ``seq`` its
        publication sequence number if known; an exact re-send of a stream's previous message is
        counted (:attr:`StreamCheck.resent`), not stored."""
        check = self.summary.streams.get(topic)
        if check is not None and not check.add(
            header_stamp_ns(data), self._period_ns, bytes(data), seq, receive_ns
        ):
            return
        self._writer.write(self._connections[topic], receive_ns, data)
        self.summary.counts[topic] += 1

    def close(self) -> RecordingSummary:
        """Finish the bag (idempotent) and return its summary; the summary goes into metadata."""
        if not self._closed:
            self._writer.set_custom_data("bam.recording", json.dumps(self.summary.as_dict()))
            self._writer.close()
            self._closed = True
        return self.summary


@dataclass
class Session:
    """A bag's bam topics as arrays (stamps in s from the first joint-state stamp)."""

    t0_ns: int
    joint_t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    wrench_t: np.ndarray
    f_u: np.ndarray
    ve_t: np.ndarray
    f_ve: np.ndarray
    command_t: np.ndarray
    command: np.ndarray
    diagnostics: list[tuple[float, dict[str, dict[str, str]]]]
    custom_data: dict[str, str]


def _stamp(msg: object) -> int:
    st = msg.header.stamp  # type: ignore[attr-defined]
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _custom_data(path: Path) -> dict[str, str]:
    meta = path / "metadata.yaml" if path.is_dir() else path.parent / "metadata.yaml"
    if not meta.is_file():
        return {}
    doc = yaml.safe_load(meta.read_text()) or {}
    info = doc.get("rosbag2_bagfile_information", {})
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}


def read_session(
    path: str | Path,
    required: Iterable[str] = (Topics.JOINT_STATES,),
    namespace: str | None = None,
) -> Session:
    """Read a bam bag (ours or ``ros2 bag record``'s, MCAP or sqlite3) into a :class:`Session`:
    the graph in ``namespace`` (None: the one graph it holds; :func:`bam_msgs_py.names.
    bag_topic_keys`), with the statuses of that graph's nodes only.

    Raises :class:`BagError` with one clear sentence for a missing, foreign, empty or truncated bag.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for unreadable bags
        raise BagError(f"{path}: not a readable rosbag2 bag ({exc})") from exc
    try:
        try:
            ns, keys = bag_topic_keys({c.topic for c in reader.connections}, namespace)
        except ContractError as exc:
            raise BagError(f"{path}: {exc}") from exc
        by_topic = {keys[c.topic]: c for c in reader.connections if c.topic in keys}
        for topic in required:
            if topic not in by_topic:
                raise BagError(
                    f"{path}: topic {resolve(topic, ns)} is missing "
                    f"(has: {sorted(c.topic for c in reader.connections)})"
                )
            if by_topic[topic].msgtype != TOPIC_TYPES[topic]:
                raise BagError(
                    f"{path}: {topic} has type {by_topic[topic].msgtype}, "
                    f"expected {TOPIC_TYPES[topic]}"
                )
        rows: dict[str, list] = {t: [] for t in TOPIC_TYPES}
        wanted = [
            c
            for c in reader.connections
            if keys.get(c.topic) in TOPIC_TYPES and c.msgtype == TOPIC_TYPES[keys[c.topic]]
        ]
        try:
            for conn, ts, raw in reader.messages(connections=wanted):
                rows[keys[conn.topic]].append((ts, deserialize(raw, conn.msgtype)))
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{path}: truncated or corrupt ({exc})") from exc
    finally:
        reader.close()
    custom = _custom_data(path)
    if not rows[Topics.JOINT_STATES]:
        raise BagError(f"{path}: no joint states recorded")

    js = [m for _, m in rows[Topics.JOINT_STATES] if tuple(m.name) == JOINT_NAMES]
    t0 = _stamp(js[0])

    def ts_of(ms: list) -> np.ndarray:
        return np.array([(_stamp(m) - t0) * 1e-9 for m in ms])

    wr = [m for _, m in rows[Topics.WRENCH]]
    ve = [m for _, m in rows[Topics.VE_WRENCH]]
    cmd = [m for _, m in rows[Topics.COMMAND] if tuple(m.name) == ACTUATOR_NAMES]
    diags = []
    for ts, m in rows[Topics.DIAGNOSTICS]:
        named = [(label_in(s.name, ns), s) for s in m.status]
        statuses = {n: {kv.key: kv.value for kv in s.values} for n, s in named if n is not None}
        if statuses:
            diags.append(((ts - t0) * 1e-9, statuses))

    def vec(ms: list) -> np.ndarray:
        if not ms:
            return np.zeros((0, 3))
        return np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in ms])

    return Session(
        t0_ns=t0,
        joint_t=ts_of(js),
        q=np.array([list(m.position) for m in js]),
        qd=np.array([list(m.velocity) for m in js]),
        wrench_t=ts_of(wr),
        f_u=vec(wr),
        ve_t=ts_of(ve),
        f_ve=vec(ve),
        command_t=ts_of(cmd),
        command=np.array([list(m.effort) for m in cmd]) if cmd else np.zeros((0, 4)),
        diagnostics=diags,
        custom_data=custom,
    )
