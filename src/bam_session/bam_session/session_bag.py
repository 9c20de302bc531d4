"""Session bags: rosbag2 (MCAP, metadata version 9) written and read with ``rosbags`` (no ROS).

:class:`SessionWriter` stores serialized messages as they arrive and checks the 1 kHz streams
for completeness from their header stamps (every stream message carries the stamp of the driver
cycle it belongs to), so a recording that lost samples says so. :func:`read_session` turns a bag
written by us or by ``ros2 bag record`` into plain arrays for the metrics.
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

from bam_msgs_py.names import ACTUATOR_NAMES, JOINT_NAMES, STREAM_TOPICS, TOPIC_TYPES, Topics

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_STAMP = struct.Struct("<iI")


class BagError(RuntimeError):
    """A bag that cannot be read as a bam session (missing, foreign, truncated, empty)."""


def deserialize(raw: bytes | memoryview, msgtype: str) -> Any:
    """Deserialize CDR like rclpy does: a rosbags message dataclass of ``msgtype``.

    Fast-CDR (and so rclpy and ``ros2 bag record``) aligns an empty trailing sequence of doubles,
    leaving up to 7 padding bytes that ``rosbags``' strict size check rejects; we decode with the
    same generated deserializer and accept trailing padding.
    """
    if len(raw) < 4 or bytes(raw[:2]) not in {b"\x00\x00", b"\x00\x01"}:
        raise BagError(f"{msgtype}: invalid or unsupported CDR encapsulation")
    msgdef = _TYPESTORE.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
    try:
        message, pos = func(raw[4:], 0, msgdef.cls, _TYPESTORE)
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise BagError(f"{msgtype}: cannot deserialize ({exc})") from exc
    if 4 + pos + 8 < len(raw):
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
    """Completeness of one 1 kHz stream, judged from its header stamps."""

    received: int = 0
    missing: int = 0
    duplicates: int = 0
    reordered: int = 0
    resent: int = 0
    """Exact re-sends of the previous message (same stamp, same bytes), not stored: the lockstep
    driver sends sample 0 again until the graph answers it."""
    last_stamp_ns: int | None = None
    last_data: bytes | None = field(default=None, repr=False)

    def add(self, stamp_ns: int, period_ns: int, data: bytes | None = None) -> bool:
        """Account for one message with header stamp ``stamp_ns`` (and serialized ``data``, if
        given); False for an exact re-send of the previous message (counted in :attr:`resent`
        only: the bag needs it once)."""
        last = self.last_stamp_ns
        if data is not None:
            if stamp_ns == last and data == self.last_data:
                self.resent += 1
                return False
            self.last_data = data
        self.received += 1
        if last is not None:
            if stamp_ns == last:
                self.duplicates += 1
                return True
            if stamp_ns < last:
                self.reordered += 1
                return True
            self.missing += max(0, round((stamp_ns - last) / period_ns) - 1)
        self.last_stamp_ns = stamp_ns
        return True


@dataclass
class RecordingSummary:
    """What a recording holds, and whether any 1 kHz stream lost samples."""

    path: str
    counts: dict[str, int] = field(default_factory=dict)
    streams: dict[str, StreamCheck] = field(default_factory=dict)
    driver_skipped: int | None = None
    """Cycles the driver itself skipped (missed deadlines, from its /diagnostics) while recording:
    stamps that were never published, so not lost by the recording. None when unknown."""

    @property
    def complete(self) -> bool:
        """True when no stream lost, repeated or reordered a sample."""
        return all(
            s.missing == 0 and s.duplicates == 0 and s.reordered == 0 for s in self.streams.values()
        )

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "path": self.path,
            "complete": self.complete,
            "driver_skipped": self.driver_skipped,
            "counts": dict(self.counts),
            "streams": {
                k: {
                    "received": s.received,
                    "missing": s.missing,
                    "duplicates": s.duplicates,
                    "reordered": s.reordered,
                    "resent": s.resent,
                }
                for k, s in self.streams.items()
            },
        }

    def describe(self) -> str:
        """One human line per stream."""
        lines = [f"bag {self.path}: {'complete' if self.complete else 'INCOMPLETE'}"]
        if self.driver_skipped:
            lines.append(
                f"  (the driver skipped {self.driver_skipped} cycles itself: missed "
                "deadlines, never published; the rest of 'missing' was lost in transport)"
            )
        for topic, s in self.streams.items():
            lines.append(
                f"  {topic}: {s.received} received, {s.missing} missing, "
                f"{s.duplicates} duplicate, {s.reordered} reordered"
                + (f" ({s.resent} exact re-sends not stored)" if s.resent else "")
            )
        for topic, n in self.counts.items():
            if topic not in self.streams:
                lines.append(f"  {topic}: {n} messages")
        return "\n".join(lines)


COMPRESSIONS = ("zstd", "none")
"""The bag compressions :class:`SessionWriter` writes (MCAP chunk compression)."""


class SessionWriter:
    """Write serialized messages of the bam topics to an MCAP rosbag2 folder.

    ``custom_data`` (str → str) lands in the bag's metadata: the parameters in force, the seed.
    ``compression``: :data:`COMPRESSIONS` — ``"zstd"`` (default) compresses each MCAP chunk
    (1 MiB) with zstd, the MCAP format's own chunk compression, which every MCAP reader (``ros2
    bag``, rosbags, the ``mcap`` library, Foxglove) opens; ``"none"`` writes chunks as they are.
    ``bench/recorder_compression.py`` measures what it costs.
    """

    def __init__(
        self,
        path: str | Path,
        topics: Mapping[str, str] = TOPIC_TYPES,
        period_ns: int = 1_000_000,
        custom_data: Mapping[str, str] | None = None,
        compression: str = "zstd",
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
            topic: self._writer.add_connection(topic, msgtype, typestore=_TYPESTORE)
            for topic, msgtype in topics.items()
        }
        self.summary = RecordingSummary(
            str(self.path),
            {t: 0 for t in topics},
            {t: StreamCheck() for t in topics if t in STREAM_TOPICS},
        )
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._closed = False

    def set_custom_data(self, key: str, value: str) -> None:
        """Add one metadata entry (before :meth:`close`)."""
        self._writer.set_custom_data(key, value)

    def write(self, topic: str, receive_ns: int, data: bytes | memoryview) -> None:
        """Store one serialized message received at ``receive_ns`` (bag time); an exact re-send
        of a stream's previous message is counted (:attr:`StreamCheck.resent`), not stored."""
        check = self.summary.streams.get(topic)
        if check is not None and not check.add(header_stamp_ns(data), self._period_ns, bytes(data)):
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


def read_session(path: str | Path, required: Iterable[str] = (Topics.JOINT_STATES,)) -> Session:
    """Read a bam bag (ours or ``ros2 bag record``'s, MCAP or sqlite3) into a :class:`Session`.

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
        by_topic = {c.topic: c for c in reader.connections}
        for topic in required:
            if topic not in by_topic:
                raise BagError(f"{path}: topic {topic} is missing (has: {sorted(by_topic)})")
            if by_topic[topic].msgtype != TOPIC_TYPES[topic]:
                raise BagError(
                    f"{path}: {topic} has type {by_topic[topic].msgtype}, "
                    f"expected {TOPIC_TYPES[topic]}"
                )
        rows: dict[str, list] = {t: [] for t in TOPIC_TYPES}
        wanted = [
            c
            for c in reader.connections
            if c.topic in TOPIC_TYPES and c.msgtype == TOPIC_TYPES[c.topic]
        ]
        try:
            for conn, ts, raw in reader.messages(connections=wanted):
                rows[conn.topic].append((ts, deserialize(raw, conn.msgtype)))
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
        diags.append(
            ((ts - t0) * 1e-9, {s.name: {kv.key: kv.value for kv in s.values} for s in m.status})
        )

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
