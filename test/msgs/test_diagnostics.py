"""DiagnosticStatus builders (levels from thresholds) and the /diagnostics publisher."""

from __future__ import annotations

import dataclasses
import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from test_rt_loop import make_loop

from bam_msgs_py import diagnostics as diag
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import STATE_QOS

pytestmark = pytest.mark.ros  # the module imports rclpy


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_levels_from_thresholds():
    assert diag.level_for(0.0, 1.0, 2.0) == diag.OK
    assert diag.level_for(1.0, 1.0, 2.0) == diag.WARN
    assert diag.level_for(5.0, 1.0, 2.0) == diag.ERROR
    assert diag.level_for(5.0, None, None) == diag.OK
    assert diag.level_for(math.nan, 1.0, 2.0) == diag.ERROR
    assert diag.worst([diag.OK, diag.ERROR, diag.WARN]) == diag.ERROR
    assert diag.worst([]) == diag.OK
    assert diag.level_name(diag.WARN) == "WARN"


def test_dict_status():
    s = diag.dict_status("bam_driver: state", {"mode": "sim", "t": 0.1234567891, "on": True})
    assert s.hardware_id == "bam" and s.level == DiagnosticStatus.OK and s.message == "OK"
    assert values(s) == {"mode": "sim", "t": "0.123457", "on": "true"}


def test_checked_status_names_the_problem():
    s = diag.checked_status(
        "x", {"temp": 80.0, "load": 0.1}, {"temp": (70.0, 90.0), "load": (0.5, 0.9)}
    )
    assert s.level == DiagnosticStatus.WARN
    assert "temp=80" in s.message and "load" not in s.message


def test_loop_status_levels_from_missed_rate():
    loop, _, _ = make_loop(lambda i: 100_000, n=50)
    stats = dataclasses.replace(loop.stats(), running=True)
    ok = diag.loop_status("bam_driver: loop", stats)
    assert ok.level == DiagnosticStatus.OK and ok.hardware_id == "bam"
    v = values(ok)
    assert v["cycles"] == "50" and v["missed"] == "0" and v["exec_p50_us"] == "100"
    assert float(v["period_p99_us"]) == pytest.approx(1000.0)
    for key in (
        "jitter_p99_us",
        "jitter_max_us",
        "exec_max_us",
        "period_max_us",
        "missed_rate",
        "realtime_sched_fifo",
        "overruns",
        "window_cycles",
    ):
        assert key in v

    warn = dataclasses.replace(stats, window_cycles=1000, window_missed=2)
    assert diag.loop_status("l", warn).level == DiagnosticStatus.WARN
    err = dataclasses.replace(stats, window_cycles=1000, window_missed=20)
    s = diag.loop_status("l", err)
    assert s.level == DiagnosticStatus.ERROR and "missed_rate" in s.message

    slow = diag.loop_status("l", stats, warn_exec_p99_s=50e-6, error_exec_p99_s=500e-6)
    assert slow.level == DiagnosticStatus.WARN and "exec_p99_us" in slow.message


def test_loop_status_of_stopped_loop_is_error():
    loop, _, _ = make_loop(lambda i: 100_000, n=5)
    s = diag.loop_status("l", loop.stats())  # run() has returned: not running
    assert s.level == DiagnosticStatus.ERROR and "not running" in s.message


def test_publisher_publishes_registered_sources(ros_context):
    node = ros_context.node
    got = ros_context.subscribe(DiagnosticArray, Topics.DIAGNOSTICS, STATE_QOS)
    pub = diag.DiagnosticsPublisher(node, period_s=0.2)
    pub.add(lambda: diag.dict_status("test: a", {"x": 1}))
    pub.add(lambda: [diag.dict_status("test: b", {}, diag.WARN), diag.dict_status("test: c", {})])
    pub.add(lambda: None)

    def broken() -> DiagnosticStatus:
        raise RuntimeError("sensor gone")

    pub.add(broken, name="ft_sensor")
    arrays = got.wait_for_count(2)
    pub.destroy()
    names = [s.name for s in arrays[-1].status]
    assert names == ["test: a", "test: b", "test: c", f"{node.get_name()}: ft_sensor"]
    assert arrays[-1].status[3].level == DiagnosticStatus.ERROR
    assert "sensor gone" in arrays[-1].status[3].message
    assert arrays[-1].status[1].level == DiagnosticStatus.WARN
