"""QoS profiles of the bam topics (imports rclpy; cores never import it)."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""1 kHz streams (joint states, wrench, VE wrench, command): newest sample only, never queued.
A late sample is worth less than the next one; the watchdogs handle loss."""

STREAM_HISTORY_DEPTH = 5000
"""Samples a stream writer keeps for repair (5 s at 1 kHz). It must outlast Fast DDS's default
writer heartbeat period (3 s), which paces the repair of a sample lost in transport (seen here:
with 1000, a loaded machine lost scattered single samples for good — the repair request came
after the sample had left the history)."""

STREAM_PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_HISTORY_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Publishers of the 1 kHz streams. A reliable writer matches both kinds of reader: the control
subscribers (SENSOR_QOS, best effort, depth 1) only ever see the newest sample and never cause a
retransmission, while a reliable recorder (RECORDER_QOS) gets lost samples resent from the last
:data:`STREAM_HISTORY_DEPTH`, so a recorder that is late for a few seconds (a VM stall) still
records every sample. KEEP_LAST never blocks the 1 kHz loop."""

STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Lower-rate state (actuator state, target, markers, diagnostics)."""

LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Once-published facts a late joiner must still get (e.g. the parameters of a session)."""

SWITCH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Scheduled changes (the dot's trajectory from a device-time instant): reliable, and latched
for the last ten, so a follower that joins late still learns what holds."""

RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_HISTORY_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""A recorder's subscription to the 1 kHz streams: reliable (lost samples are resent from the
publishers' STREAM_PUB_QOS history) with up to 5 s of samples queued. It does not match a
best-effort publisher: the contract (README) asks every stream publisher for STREAM_PUB_QOS."""
