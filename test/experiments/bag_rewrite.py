"""Rewrite a bag as another recorder could have left it (rosbags only): another storage, no
bam metadata, messages dropped or added."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore

from bam_msgs_py.names import bag_topic_keys, resolve
from bam_session.session_bag import header_stamp_ns

STORE = get_typestore(Stores.ROS2_JAZZY)


def _stamp(raw: bytes) -> int | None:
    try:
        return header_stamp_ns(raw)
    except Exception:
        return None


def rewrite_bag(
    src: Path,
    dst: Path,
    *,
    storage: str = "sqlite3",
    drop: Callable[[str, int | None], bool] | None = None,
    add: Iterable[tuple[str, str, int, bytes]] = (),
) -> Path:
    """``src`` rewritten to ``dst`` (``storage`` "sqlite3", rosbag2 version 8, as ``ros2 bag
    record`` leaves it, or "mcap"), without bam's metadata (no custom data); messages for which
    ``drop(topic, header stamp or None)`` is true left out, ``add`` (topic, type, bag time,
    serialized message) put in, in time order. Topics are the contract's names
    (:class:`~bam_msgs_py.names.Topics`), resolved in the bag's one graph's namespace."""
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    with (
        Reader(src) as reader,
        Writer(dst, version=8 if storage == "sqlite3" else 9, storage_plugin=plugin) as writer,
    ):
        ns, keys = bag_topic_keys({c.topic for c in reader.connections})
        extra = sorted(((resolve(t, ns), *rest) for t, *rest in add), key=lambda x: x[2])
        conns = {}
        for c in reader.connections:
            conns[c.topic] = writer.add_connection(c.topic, c.msgtype, typestore=STORE)
        for topic, msgtype, _t, _raw in extra:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=STORE)
        k = 0
        for conn, ts, raw in reader.messages():
            while k < len(extra) and extra[k][2] <= ts:
                writer.write(conns[extra[k][0]], extra[k][2], extra[k][3])
                k += 1
            if drop is not None and drop(keys.get(conn.topic, conn.topic), _stamp(raw)):
                continue
            writer.write(conns[conn.topic], ts, raw)
        for topic, _type, t, raw in extra[k:]:
            writer.write(conns[topic], t, raw)
    return dst
