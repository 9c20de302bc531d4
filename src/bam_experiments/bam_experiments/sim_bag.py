"""Write a batch-simulated trial (:class:`~bam_experiments.closed_loop.Trace`) as a session bag.

Each control period becomes the four 1 kHz messages the ROS graph publishes (``/bam/joint_states``
with the encoder position and velocity estimate, ``/bam/wrench`` the tared F/T reading,
``/bam/ve/wrench`` f_ve when there is a VE, ``/bam/command`` the actuator command), serialized
by rclpy exactly as a live node would, plus 1 Hz ``/diagnostics`` (driver loop statistics,
controller mode/enabled, the VE node's status), ``/parameter_events`` of the VE node and the
controller, a study's trial marks on ``/bam/study/trial``, and the parameters in force in the
metadata. Used by the tests and
``bench/analyze_bag.py``. rclpy is imported only when writing (this module is importable without
it).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.closed_loop import Trace
from bam_msgs_py.names import (
    BASE_FRAME,
    FT_FRAME,
    PARAMETER_EVENT_TYPE,
    TOPIC_TYPES,
    NodeNames,
    Topics,
)
from bam_msgs_py.study_marks import STATUS_NAME as TRIAL_STATUS
from bam_msgs_py.study_marks import TrialMark
from bam_session.session_bag import RecordingSummary, SessionWriter

__all__ = ["TracePart", "part_stamps", "write_trace_bag"]

T0_NS = 1_700_000_000_000_000_000
"""Bag time of t = 0 (an arbitrary wall-clock epoch, as a live session would have)."""


def _loop_values(seconds: int, period_us: float) -> dict[str, Any]:
    return {
        "running": True,
        "realtime_sched_fifo": False,
        "period_target_us": period_us,
        "cycles": seconds * 1000,
        "missed": 0,
        "overruns": 0,
        "window_cycles": 1000,
        "window_missed": 0,
        "missed_rate": 0.0,
        "period_p50_us": period_us,
        "period_p99_us": period_us + 40.0,
        "period_max_us": period_us + 90.0,
        "jitter_p50_us": 12.0,
        "jitter_p99_us": 45.0,
        "jitter_max_us": 95.0,
        "exec_p50_us": 80.0,
        "exec_p99_us": 140.0,
        "exec_max_us": 300.0,
    }


@dataclass(frozen=True)
class TracePart:
    """A part of a bag: a trace, what the controller reports (``mode`` "on"/"off"/None: no
    controller status; ``enabled``), and which VE node publishes its f_ve (``ve_kind``: its
    ``bam_ve_<kind>: state`` statuses and its parameters ``ve_params`` on ``/parameter_events``,
    declared when the node appears, changed when they change; None: no VE node, nor a VE
    stream). ``controller_changes`` (name → value) are set on the controller just before the
    part's first sample (a ``/parameter_events`` change of ``bam_controller``)."""

    trace: Trace
    mode: str | None = None
    enabled: bool = True
    ve_kind: str | None = None
    ve_params: Mapping[str, Any] | None = None
    controller_changes: Mapping[str, Any] | None = None
    ve_stream: bool | None = None
    """Write ``/bam/ve/wrench`` (default: the trace has a VE)."""


Part = TracePart | tuple[Trace, str | None] | tuple[Trace, str | None, bool]
"""A part of a bag: a :class:`TracePart`, or (trace, controller mode[, enabled (default True)])
(no VE node statuses: the VE is known from the force or the metadata only)."""


def _part(p: Part) -> TracePart:
    if isinstance(p, TracePart):
        return p
    return TracePart(p[0], p[1], bool(p[2]) if len(p) > 2 else True)  # type: ignore[misc]


def _event(node: str, stamp_ns: int, new: Mapping[str, Any], changed: Mapping[str, Any]) -> Any:
    """A rcl_interfaces/ParameterEvent of ``node`` at ``stamp_ns``."""
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.parameter import Parameter

    ev = ParameterEvent()
    ev.stamp.sec, ev.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    ev.node = "/" + node
    ev.new_parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in new.items()]
    ev.changed_parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in changed.items()]
    return ev


def part_stamps(parts: Sequence[Part], t0_ns: int = T0_NS) -> list[tuple[int, int]]:
    """(first, last) header stamp (ns) of every part as :func:`write_trace_bag` writes them."""
    out, offset = [], t0_ns
    for p in parts:
        t = _part(p).trace.t
        first, last = (offset + round(float(x) * 1e9) for x in (t[0], t[-1]))
        out.append((first, last))
        offset = last
    return out


def write_trace_bag(
    trace: Trace | list[Part],
    path: str | Path,
    mode: str | None = None,
    parameters: Mapping[str, Mapping[str, Any]] | None = None,
    t0_ns: int = T0_NS,
    with_diagnostics: bool = True,
    progress: Callable[[float], None] | None = None,
    marks: Sequence[TrialMark] = (),
) -> RecordingSummary:
    """Write ``trace`` to a new MCAP bag at ``path``; header stamps = t0_ns + trace.t.

    ``trace`` may be a list of parts (:class:`TracePart`, or (trace, mode[, enabled])), written
    one after the other (part k's stamps continue one period after part k−1's last). ``mode``
    ("on"/"off"/None) and ``enabled`` (default True) are what the controller reports in
    ``/diagnostics`` (None: no controller status), with ``mode_since_ns`` the part's first stamp
    as the controller node says it and ``ve_publishers`` 1 while a VE stream is written; a
    part's first sample comes with a status, then one every second. ``parameters`` (node →
    {name: value}) go into the metadata as ``bam.parameters`` like the recorder's. ``marks``
    (a study's :class:`~bam_msgs_py.study_marks.TrialMark`) go on ``/bam/study/trial`` as a
    study runner publishes them, each stamped with its device time (``t0_ns`` + trace time)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_command, fill_joint_state, fill_wrench
    from bam_msgs_py.diagnostics import dict_status

    parts = [_part(p) for p in (trace if isinstance(trace, list) else [(trace, mode)])]
    custom = {
        "bam.parameters": json.dumps(dict(parameters or {}), default=str),
        "bam.source": "bam_experiments.sim_bag (batch closed loop)",
    }
    writer = SessionWriter(
        path,
        topics={**TOPIC_TYPES, Topics.PARAMETER_EVENTS: PARAMETER_EVENT_TYPE},
        custom_data=custom,
    )
    js, wr, ve, cmd, diag = (
        JointState(),
        WrenchStamped(),
        WrenchStamped(),
        JointState(),
        DiagnosticArray(),
    )
    pending = sorted(marks, key=lambda m: m.stamp_ns)
    total = sum(p.trace.t.size for p in parts)
    tick = max(1, total // 100)
    done = 0
    offset_ns = t0_ns
    ve_node: str | None = None
    ve_values: dict[str, Any] = {}
    counts = {"samples": 0, "published": 0}
    for p in parts:
        part = p.trace
        stamps = offset_ns + np.round(part.t * 1e9).astype(np.int64)
        ve_out = part.has_ve if p.ve_stream is None else p.ve_stream
        before = int(stamps[0]) - 500_000  # just before the part's first sample
        if p.ve_kind is not None:
            node = NodeNames.virtual_env(p.ve_kind)
            values = dict(p.ve_params or {})
            if node != ve_node:
                ev = _event(node, before, values, {})
                counts = {"samples": 0, "published": 0}
            else:
                ev = _event(
                    node, before, {}, {k: v for k, v in values.items() if ve_values.get(k) != v}
                )
            if node != ve_node or ev.changed_parameters:
                writer.write(Topics.PARAMETER_EVENTS, before, serialize_message(ev))
            ve_node, ve_values = node, values
        else:
            ve_node, ve_values = None, {}
        if p.controller_changes:
            ev = _event(NodeNames.CONTROLLER, before, {}, dict(p.controller_changes))
            writer.write(Topics.PARAMETER_EVENTS, before, serialize_message(ev))
        q, qd, fu, fve, act = (
            x.tolist() for x in (part.q_meas, part.qd_meas, part.f_u, part.f_ve, part.actuator)
        )
        brake = np.maximum(part.actuator[:, :3], 0.0).tolist()
        next_diag = float(part.t[0])
        for k in range(part.t.size):
            s = int(stamps[k])
            recv = s + 150_000  # 0.15 ms transport latency
            while pending and pending[0].stamp_ns <= s:
                mark = pending.pop(0)
                diag.header.stamp.sec, diag.header.stamp.nanosec = divmod(
                    mark.stamp_ns, 1_000_000_000
                )
                diag.status = [dict_status(TRIAL_STATUS, mark.to_values())]
                writer.write(Topics.STUDY_TRIAL, recv + 10_000, serialize_message(diag))
            writer.write(
                Topics.JOINT_STATES, recv, serialize_message(fill_joint_state(js, s, q[k], qd[k]))
            )
            writer.write(
                Topics.WRENCH, recv, serialize_message(fill_wrench(wr, s, FT_FRAME, fu[k]))
            )
            if ve_out:
                writer.write(
                    Topics.VE_WRENCH,
                    recv + 50_000,
                    serialize_message(fill_wrench(ve, s, BASE_FRAME, fve[k])),
                )
                counts["samples"] += 1
                counts["published"] += 1
            writer.write(
                Topics.COMMAND,
                recv + 100_000,
                serialize_message(fill_command(cmd, s, [*brake[k], act[k][3]])),
            )
            if with_diagnostics and part.t[k] >= next_diag:
                seconds = int((s - t0_ns) // 1_000_000_000)
                status = [dict_status(f"{NodeNames.DRIVER}: loop", _loop_values(seconds, 1000.0))]
                if p.mode is not None:
                    values = {
                        "mode": p.mode,
                        "enabled": p.enabled,
                        "mode_since_ns": stamps[0],
                        "ve_publishers": int(bool(ve_out)),
                    }
                    status.append(dict_status(f"{NodeNames.CONTROLLER}: state", values))
                if ve_node is not None:
                    status.append(dict_status(f"{ve_node}: state", {"kind": p.ve_kind, **counts}))
                diag.header.stamp.sec, diag.header.stamp.nanosec = divmod(s, 1_000_000_000)
                diag.status = status
                writer.write(Topics.DIAGNOSTICS, recv + 200_000, serialize_message(diag))
                next_diag += 1.0
            done += 1
            if progress is not None and done % tick == 0:
                progress(done / total)
        offset_ns = int(stamps[-1])
    for mark in pending:  # marks after the last sample (an end mark at the last stamp is not)
        diag.header.stamp.sec, diag.header.stamp.nanosec = divmod(mark.stamp_ns, 1_000_000_000)
        diag.status = [dict_status(TRIAL_STATUS, mark.to_values())]
        writer.write(Topics.STUDY_TRIAL, mark.stamp_ns + 160_000, serialize_message(diag))
    if progress is not None:
        progress(1.0)
    return writer.close()
