"""Write a batch-simulated trial (:class:`~bam_experiments.closed_loop.Trace`) as a session bag.

Each control period becomes the four 1 kHz messages the ROS graph publishes (``/bam/joint_states``
with the encoder position and velocity estimate, ``/bam/wrench`` the tared F/T reading,
``/bam/ve/wrench`` f_ve when there is a VE, ``/bam/command`` the actuator command), serialized
by rclpy exactly as a live node would, plus 1 Hz ``/diagnostics`` (driver loop statistics,
controller mode/enabled) and the parameters in force in the metadata. Used by the tests and
``bench/analyze_bag.py``. rclpy is imported only when writing (this module is importable without
it).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.closed_loop import Trace
from bam_msgs_py.names import BASE_FRAME, FT_FRAME, NodeNames, Topics
from bam_session.session_bag import RecordingSummary, SessionWriter

__all__ = ["write_trace_bag"]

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


Part = tuple[Trace, str | None] | tuple[Trace, str | None, bool]
"""A part of a bag: (trace, controller mode[, enabled (default True)])."""


def write_trace_bag(
    trace: Trace | list[Part],
    path: str | Path,
    mode: str | None = None,
    parameters: Mapping[str, Mapping[str, Any]] | None = None,
    t0_ns: int = T0_NS,
    with_diagnostics: bool = True,
    progress: Callable[[float], None] | None = None,
) -> RecordingSummary:
    """Write ``trace`` to a new MCAP bag at ``path``; header stamps = t0_ns + trace.t.

    ``trace`` may be a list of (trace, mode[, enabled]) parts, written one after the other (part
    k's stamps continue one period after part k−1's last). ``mode`` ("on"/"off"/None) and
    ``enabled`` (default True) are what the controller reports in ``/diagnostics`` (None: no
    controller status), with ``mode_since_ns`` the part's first stamp as the controller node says
    it; a part's first sample comes with a status, then one every second. ``parameters`` (node →
    {name: value}) go into the metadata as ``bam.parameters`` like the recorder's."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_command, fill_joint_state, fill_wrench
    from bam_msgs_py.diagnostics import dict_status

    parts = [
        (p[0], p[1], bool(p[2]) if len(p) > 2 else True)  # type: ignore[misc]
        for p in (trace if isinstance(trace, list) else [(trace, mode)])
    ]
    custom = {
        "bam.parameters": json.dumps(dict(parameters or {}), default=str),
        "bam.source": "bam_experiments.sim_bag (batch closed loop)",
    }
    writer = SessionWriter(path, custom_data=custom)
    js, wr, ve, cmd, diag = (
        JointState(),
        WrenchStamped(),
        WrenchStamped(),
        JointState(),
        DiagnosticArray(),
    )
    total = sum(p.t.size for p, _, _ in parts)
    tick = max(1, total // 100)
    done = 0
    offset_ns = t0_ns
    for part, part_mode, enabled in parts:
        stamps = offset_ns + np.round(part.t * 1e9).astype(np.int64)
        q, qd, fu, fve, act = (
            x.tolist() for x in (part.q_meas, part.qd_meas, part.f_u, part.f_ve, part.actuator)
        )
        brake = np.maximum(part.actuator[:, :3], 0.0).tolist()
        next_diag = float(part.t[0])
        for k in range(part.t.size):
            s = int(stamps[k])
            recv = s + 150_000  # 0.15 ms transport latency
            writer.write(
                Topics.JOINT_STATES, recv, serialize_message(fill_joint_state(js, s, q[k], qd[k]))
            )
            writer.write(
                Topics.WRENCH, recv, serialize_message(fill_wrench(wr, s, FT_FRAME, fu[k]))
            )
            if part.has_ve:
                writer.write(
                    Topics.VE_WRENCH,
                    recv + 50_000,
                    serialize_message(fill_wrench(ve, s, BASE_FRAME, fve[k])),
                )
            writer.write(
                Topics.COMMAND,
                recv + 100_000,
                serialize_message(fill_command(cmd, s, [*brake[k], act[k][3]])),
            )
            if with_diagnostics and part.t[k] >= next_diag:
                seconds = int((s - t0_ns) // 1_000_000_000)
                status = [dict_status(f"{NodeNames.DRIVER}: loop", _loop_values(seconds, 1000.0))]
                if part_mode is not None:
                    values = {"mode": part_mode, "enabled": enabled, "mode_since_ns": stamps[0]}
                    status.append(dict_status(f"{NodeNames.CONTROLLER}: state", values))
                diag.header.stamp.sec, diag.header.stamp.nanosec = divmod(s, 1_000_000_000)
                diag.status = status
                writer.write(Topics.DIAGNOSTICS, recv + 200_000, serialize_message(diag))
                next_diag += 1.0
            done += 1
            if progress is not None and done % tick == 0:
                progress(done / total)
        offset_ns = int(stamps[-1])
    if progress is not None:
        progress(1.0)
    return writer.close()
