"""Session recorder: every bam topic and /diagnostics to an MCAP rosbag2 bag, no silent drops.

Subscriptions are ``raw`` (no deserialization: about half the CPU of a deserializing recorder at
4 k messages/s) and write straight into :class:`~bam_session.session_bag.SessionWriter`, which
checks the 1 kHz streams for missing, repeated and reordered samples by their header stamps and
for lost ones by each publisher's publication sequence numbers (rclpy's message info); the
recorder also notes when a stream had no publisher (a VE swap). Every missing sample gets its
cause (:mod:`bam_session.stream_gaps`): lost in transport or recording, skipped by the driver,
planned (no publisher), not answered. At the end the recorder stores the parameters in force of
every bam node it can reach in the bag's metadata (``custom_data``); a bag that lost published
samples says INCOMPLETE. The process around it (``recorder``, ``bam record``):
:mod:`bam_session.record_command`.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.subscription import Subscription

from bam_msgs_py.convert import ns_to_stamp
from bam_msgs_py.names import (
    PARAMETER_EVENT_TYPE,
    RECORDING_DONE_STAMP_NS,
    STREAM_TOPICS,
    TOPIC_TYPES,
    NodeNames,
    Topics,
    label_in,
    namespace_of,
)
from bam_msgs_py.qos import RECORDER_QOS, STATE_QOS
from bam_session.parameter_client import ParameterCollector
from bam_session.recorder_core import RecordingSink
from bam_session.recording import REPAIR_S, StallWatch, recorded_node
from bam_session.session_bag import RecordingSummary, SessionWriter


def get_message(msgtype: str) -> type:
    """The message class of ``pkg/msg/Type``."""
    pkg, _msg, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


PARAMETER_EVENTS = Topics.PARAMETER_EVENTS


class RecorderNode(Node):
    """Record the bam topics to ``out`` (an MCAP rosbag2 folder that must not exist yet)."""

    def __init__(self, out: Path, compression: str = "zstd", **kwargs: object) -> None:
        super().__init__(NodeNames.RECORDER, **kwargs)
        writer = SessionWriter(
            out,
            topics={**TOPIC_TYPES, PARAMETER_EVENTS: PARAMETER_EVENT_TYPE},
            compression=compression,
            namespace=self.get_namespace(),
        )
        self._sink = RecordingSink(writer, STREAM_TOPICS)
        self.ledger = self._sink.ledger
        self._handlers = {topic: self._callback(topic) for topic in TOPIC_TYPES}
        self._subs = {
            topic: self._subscribe(topic, RECORDER_QOS if topic in STREAM_TOPICS else STATE_QOS)
            for topic in TOPIC_TYPES
        }
        # /parameter_events: recorded as it is, and folded into the parameters in force (so a
        # session carries them even when the graph is gone before the recorder stops).
        self._subs[PARAMETER_EVENTS] = self.create_subscription(
            ParameterEvent, PARAMETER_EVENTS, self._on_parameter_event, qos_profile_parameter_events
        )
        self._best_effort: set[str] = set()
        self._params = ParameterCollector(f"{NodeNames.RECORDER}_params", self.context)
        self._progress = Time()
        self.taken_unwoken = 0
        self.stalls = StallWatch()
        """Gaps in this recorder's own progress ticks (:meth:`drain` waits longer after one)."""
        """Stream messages the progress timer found in their readers with no callback pending
        (:meth:`_take_pending`)."""
        self._pub_progress = self.create_publisher(Time, Topics.RECORDER_PROGRESS, STATE_QOS)
        # Steady clock: on sim time a lockstep driver that holds (for this recorder, or its
        # first sample until this recorder has it) stops the clock, and a progress timer on it
        # would never say the progress that releases the driver.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.5, self._adapt_qos, clock=steady)
        self.create_timer(0.05, self._report_progress, clock=steady)
        self.get_logger().info(f"recording {len(self._subs)} topics to {out}")

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if not self._sink.write(PARAMETER_EVENTS, now_ns, serialize_message(event)):
            return
        node = label_in(event.node, self.get_namespace())
        if node is None:  # another namespace's graph: in the bag, not in this session's ledger
            return
        self.ledger.event(
            node,
            [
                (p.name, parameter_value_to_python(p.value))
                for p in (*event.new_parameters, *event.changed_parameters)
            ],
            [p.name for p in event.deleted_parameters],
        )

    def _subscribe(self, topic: str, qos: QoSProfile) -> Subscription:
        on_message = self._handlers[topic]

        def on_stream(data: bytes, info: dict) -> None:
            on_message(data, info)
            self._take_pending(topic)

        callback = on_stream if topic in STREAM_TOPICS else on_message
        return self.create_subscription(
            get_message(TOPIC_TYPES[topic]), topic, callback, qos, raw=True
        )

    def _take_pending(self, topic: str) -> int:
        """Take every message of the 1 kHz stream ``topic`` that is already in its reader, and
        write it (the executor's own take, done here; the same thread, so in order).

        rclpy's wait set over rmw_fastrtps misses wake-ups of a busy subscription: measured in
        the lockstep demo, the recorder sat idle in ``rmw_wait`` for 10 s while samples it had
        not been woken for were in its readers, and the driver waited for its progress (296
        messages in one run were only found this way). Called after each stream message and
        on the progress timer (which counts what it finds in :attr:`taken_unwoken`); the number
        of messages taken."""
        sub = self._subs[topic]
        on_message = self._handlers[topic]
        taken = 0
        while True:
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, sub.raw)
            if got is None:
                break
            on_message(*got)
            taken += 1
        return taken

    def _adapt_qos(self) -> None:
        """Like ``ros2 bag record``: a reliable subscription does not match a best-effort
        publisher, so a topic with one gets a best-effort subscription instead (said once; its
        losses then show in the stream check). Also notes which streams have no publisher now
        (:class:`~bam_session.recording.PublisherPresence`: a VE swap's gap is planned)."""
        now = self.get_clock().now().nanoseconds
        for topic in STREAM_TOPICS:
            self._sink.presence.seen(topic, now, self._subs[topic].get_publisher_count())
        for topic in TOPIC_TYPES:
            if topic in self._best_effort:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
                old = self._subs[topic]
                qos = QoSProfile(
                    depth=old.qos_profile.depth, reliability=ReliabilityPolicy.BEST_EFFORT
                )
                self._subs[topic] = self._subscribe(topic, qos)
                self.destroy_subscription(old)
                self._best_effort.add(topic)
                self.get_logger().warning(
                    f"{self.resolve_topic_name(topic)} has a best-effort publisher: recording "
                    "it best effort "
                    "(samples lost in transport are counted as missing)"
                )

    def _callback(self, topic: str):
        clock = self.get_clock()
        message = self._sink.message
        track_driver = topic == Topics.DIAGNOSTICS

        def on_message(data: bytes, info: dict) -> None:
            if not message(topic, clock.now().nanoseconds, data, info):
                return  # sent after the stop request (not this session's), or stopped
            if track_driver:
                self._track_driver_missed(data)

        return on_message

    def drain(self, timeout_s: float = 20.0, idle_s: float = 1.0) -> float:
        """End the session at *now* (wall clock: DDS source timestamps are system time) and keep
        recording what was sent before it until every stream is drained
        (:class:`~bam_session.recording.SessionCut`), at most ``timeout_s``; then write no more.
        Returns the seconds it took. If this process was stalled lately (say SIGSTOP, or a
        machine that froze it), the streams get :data:`~bam_session.recording.REPAIR_S` to
        deliver the samples its transport dropped meanwhile, and the recorder says so."""
        now_ns = time.time_ns()
        stalled_s = self.stalls.longest(time.monotonic())
        repair_s = REPAIR_S if stalled_s else 0.0
        if stalled_s:
            self.get_logger().warning(
                f"stalled for {stalled_s:.1f} s before the stop: waiting up to {REPAIR_S:g} s "
                "for the samples queued meanwhile (the writers' reliable repair)"
            )
        took = self._sink.drain(now_ns, timeout_s, idle_s, repair_s=repair_s)
        self.stop_recording()
        return took

    def _track_driver_missed(self, data: bytes) -> None:
        """Follow the driver's missed-deadline count (:class:`~bam_session.recording.
        DriverMissed`)."""
        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # a foreign or broken status is simply not used
            return
        for status in msg.status:
            self._sink.driver_status(status.name, {kv.key: kv.value for kv in status.values})

    def message_count(self) -> int:
        """Messages written so far."""
        return self._sink.message_count()

    def collect_parameters(self, timeout_s: float = 2.0) -> dict[str, dict[str, object]]:
        """Parameters in force of the bam nodes in the graph (node name → {name: value})."""
        mine = namespace_of(self.get_namespace())
        names = {n for n, ns in self.get_node_names_and_namespaces() if namespace_of(ns) == mine}
        return self._params.collect([n for n in names if recorded_node(n)], timeout_s, mine)

    def destroy_node(self) -> None:
        """Also stop the parameter helper."""
        self._params.close()
        super().destroy_node()

    def stop_recording(self) -> None:
        """Write no more messages (the bag stays open for its metadata); a lockstep driver
        no longer waits for this recorder."""
        self._sink.stop()
        self._pub_progress.publish(ns_to_stamp(RECORDING_DONE_STAMP_NS))

    def _report_progress(self) -> None:
        """Publish the newest sample written on every live stream (lockstep backpressure)."""
        self.stalls.tick(time.monotonic())
        if self._sink.closed:
            return
        for topic in STREAM_TOPICS:
            self.taken_unwoken += self._take_pending(topic)
        # Until the first progress, every stream with a matched publisher must have its first
        # sample written (ProgressRule): a lockstep driver holds its first sample until then (it
        # re-sends it, and the graph answers it again), so a reader that matched late, or a
        # publisher matched a moment later, still records it.
        expected = (
            [t for t in STREAM_TOPICS if self._subs[t].get_publisher_count() > 0]
            if self._sink.progress.awaiting_first
            else []
        )
        through = self._sink.progress_now(time.monotonic(), expected)
        if through is not None:
            self._pub_progress.publish(ns_to_stamp(through, self._progress))

    def close(self, parameters: dict[str, dict[str, object]] | None = None) -> RecordingSummary:
        """Stop writing, store the parameters in the metadata, and finish the bag."""
        return self._sink.close(parameters)
