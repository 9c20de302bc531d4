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

STREAM_PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Publishers of the 1 kHz streams. A reliable writer matches both kinds of reader: the control
subscribers (SENSOR_QOS, best effort, depth 1) only ever see the newest sample and never cause a
retransmission, while a reliable recorder (RECORDER_QOS) gets lost samples resent from the last
1000 (a second at 1 kHz), so a recorder that is briefly late (a VM stall) still records every
sample. KEEP_LAST never blocks the 1 kHz loop."""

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

RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""A recorder's subscription to the 1 kHz streams: reliable (lost samples are resent from the
publishers' STREAM_PUB_QOS history) with up to a second of samples queued. It does not match a
best-effort publisher: the contract (README) asks every stream publisher for STREAM_PUB_QOS."""
