"""The ROS-free cores of the other nodes of the graph (kept here next to the driver's: the test
folders of their packages are being reorganised): the VE renderer (bam_virtual_env), the
recorder's bookkeeping (bam_session), the task state and the container's composition
(bam_bringup), and the execution-time statistic of every status (bam_msgs_py.health)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_bringup.composition import compose, split_argv
from bam_bringup.task import TaskState
from bam_msgs_py.health import OK, WARN, ExecStats
from bam_msgs_py.names import FUTURE_STAMP_TOLERANCE_NS, STREAM_TOPICS, Topics
from bam_session.recording import (
    DriverMissed,
    ParameterLedger,
    SessionCut,
    recorded_node,
)
from bam_sim import TargetTrajectory, load_sim_params
from bam_virtual_env.registry import make_ve, ve_defaults
from bam_virtual_env.renderer import VeRenderer

MS = 1_000_000


class Log:
    def __init__(self) -> None:
        self.warnings: list[str] = []

    def info(self, message: str, **kwargs: object) -> None:
        pass

    def warning(self, message: str, **kwargs: object) -> None:
        self.warnings.append(message)


# --------------------------------------------------------------------------- VeRenderer
def renderer(kind: str = "viscous") -> tuple[VeRenderer, Log]:
    log = Log()
    return VeRenderer(kind, make_ve(kind, {"damping_ns_per_m": [0.0, 0.0, 44.0]}), log), log


def test_renderer_gives_the_ve_force_at_the_ve_time():
    r, _ = renderer()
    ve = make_ve("viscous", {"damping_ns_per_m": [0.0, 0.0, 44.0]})
    q, qd = [0.0, 0.0, 0.7], [0.0, 0.0, 0.1]
    f = r.render(5 * MS, q, qd, 5 * MS)
    np.testing.assert_array_equal(f, ve.force(0.0, q, qd))  # VE time 0 at the first sample
    assert r.counts["samples"] == 1 and r.health().level == OK


def test_renderer_time_origin_is_the_first_accepted_sample():
    class Clockwork:
        def force(self, t, q, qd):
            return [t, 0.0, 0.0]

    r = VeRenderer("free", Clockwork(), Log())
    assert r.render(FUTURE_STAMP_TOLERANCE_NS + 2 * MS, [0.0] * 3, [0.0] * 3, MS) is None
    assert r.render(10 * MS, [0.0] * 3, [0.0] * 3, 10 * MS) == [0.0, 0.0, 0.0]
    assert r.render(35 * MS, [0.0] * 3, [0.0] * 3, 35 * MS)[0] == pytest.approx(0.025)


def test_renderer_rejects_future_and_replayed_samples():
    r, log = renderer()
    assert r.render(10 * MS + FUTURE_STAMP_TOLERANCE_NS + 1, [0.0] * 3, [0.0] * 3, 10 * MS) is None
    assert "in the future" in log.warnings[-1]
    r.render(10 * MS, [0.0] * 3, [0.0] * 3, 10 * MS)
    assert r.render(9 * MS, [0.0] * 3, [0.0] * 3, 10 * MS) is None
    assert "older than the newest" in log.warnings[-1]
    h = r.health()
    assert r.counts["rejected_stamp"] == 2 and r.counts["rejected"] == 2
    assert (h.level, h.message) == (WARN, "2 rejected samples")


def test_renderer_counts_ve_errors_malformed_samples_and_swaps():
    class Broken:
        def force(self, t, q, qd):
            raise ValueError("q must be finite")

    r, _ = renderer()
    r.malformed("joint state: need 3 names")
    assert r.counts["samples"] == 1 and r.last_error == "joint state: need 3 names"
    r.set_ve(Broken())
    assert r.render(MS, [math.nan] * 3, [0.0] * 3, MS) is None
    assert r.last_error == "VE viscous: q must be finite" and r.counts["param_changes"] == 1
    r.published(0)
    assert r.counts["published"] == 1


def test_ve_defaults_come_from_the_config_and_unknown_kinds_are_refused():
    assert ve_defaults("viscous").damping_ns_per_m is not None
    with pytest.raises(ValueError, match="unknown virtual environment kind"):
        ve_defaults("jelly")


# --------------------------------------------------------------------------- recording
def test_session_cut_keeps_what_was_sent_before_the_cut():
    t = [0.0]
    cut = SessionCut(clock=lambda: t[0], sleep=lambda s: t.__setitem__(0, t[0] + s))
    js, wr = STREAM_TOPICS[0], STREAM_TOPICS[1]
    assert cut.arrived(js, 5) and cut.arrived(wr, 5)  # no cut yet: the session's
    cut.cut_ns = 100
    assert cut.arrived(js, 99)  # sent before the cut: still the session's
    assert not cut.arrived(js, 101)  # sent after: drained
    assert cut.pending(0.0, idle_s=1.0) == [wr]
    t[0] = 1.5  # the wrench publisher fell silent for longer than idle_s
    assert cut.pending(0.0, idle_s=1.0) == []


def test_session_cut_drain_waits_for_the_streams_or_the_timeout():
    t = [10.0]
    cut = SessionCut(clock=lambda: t[0], sleep=lambda s: t.__setitem__(0, t[0] + s))
    cut.arrived(Topics.JOINT_STATES, 1)
    took = cut.drain(50, timeout_s=20.0, idle_s=1.0)  # silent after the cut: idle_s
    assert cut.cut_ns == 50 and took == pytest.approx(1.0, abs=0.03)
    # a stream that keeps arriving with old samples holds the drain up to the timeout
    t2 = [0.0]
    cut2 = SessionCut(clock=lambda: t2[0])

    def sleep(s: float) -> None:
        t2[0] += s
        cut2.arrived(Topics.COMMAND, 10)  # sent before the cut, still queued

    cut2._sleep = sleep
    cut2.arrived(Topics.COMMAND, 10)
    assert cut2.drain(50, timeout_s=2.0, idle_s=1.0) == pytest.approx(2.0, abs=0.03)


def test_parameter_ledger_folds_events_and_keeps_the_recorded_nodes():
    led = ParameterLedger()
    led.event("/bam_controller", [("kp", [1.0]), ("mode", "on")], [])
    led.event("/bam_controller", [("mode", "off")], ["kp"])
    led.event("/bam_ve_viscous", [("damping_ns_per_m", [0, 44, 0])], [])
    led.event("/someone_else", [("x", 1)], [])
    assert led.from_events() == {
        "bam_controller": {"mode": "off"},
        "bam_ve_viscous": {"damping_ns_per_m": [0, 44, 0]},
    }
    merged = led.in_force({"bam_controller": {"mode": "on", "kis": [2.0]}, "bam_driver": {"a": 1}})
    assert merged["bam_controller"] == {"mode": "on", "kis": [2.0]}
    assert merged["bam_driver"] == {"a": 1}
    assert recorded_node("bam_task") and not recorded_node("bam_recorder")


def test_driver_missed_counts_from_the_first_status_seen():
    m = DriverMissed()
    assert m.status("bam_controller: state", {"missed": "3"}) is None
    assert m.status(DriverMissed.STATUS, {"missed": "n/a"}) is None
    assert m.status(DriverMissed.STATUS, {"missed": "12"}) == 0
    assert m.status(DriverMissed.STATUS, {"missed": "15"}) == 3


# --------------------------------------------------------------------------- task, container
def test_task_time_starts_at_the_first_tick_and_the_grip_follows_the_joints():
    traj = TargetTrajectory(load_sim_params().trajectory)
    task = TaskState(traj)
    assert task.grip is None
    first = task.tick(7 * 10**9)
    np.testing.assert_allclose(first, traj.position(0.0))
    np.testing.assert_allclose(task.tick(7 * 10**9 + 250 * MS), traj.position(0.25))
    task.joint_state(np.array([0.0, 0.0, 0.5]))
    assert task.grip == pytest.approx((0.5, 0.0, 0.0))
    task.rejected()
    h = task.health()
    assert h.values["ticks"] == 2 and h.values["joint_states"] == 1 and h.values["rejected"] == 1


def test_container_composition_from_its_flags():
    opts, ros = split_argv(["container", "--lockstep", "--seed", "3", "--ve", "none", "--no-task"])
    assert ros == ["container"]
    c = compose(opts)
    assert c.ve is None and not c.task
    assert c.driver == [("lockstep", True), ("seed", 3)] and c.others == [("use_sim_time", True)]
    opts, ros = split_argv(
        ["container", "--no-operator", "--params-file", "a.yaml", "--ros-args", "-p", "x:=1"]
    )
    assert ros == ["container", "--ros-args", "-p", "x:=1", "--ros-args", "--params-file", "a.yaml"]
    c = compose(opts)
    assert c.ve == "viscous" and c.task
    assert c.driver == [("operator_enabled", False)] and c.others == []


def test_exec_stats_percentiles_in_microseconds():
    s = ExecStats(window=4)
    assert s.snapshot("x") == {"x_p50_us": 0.0, "x_p99_us": 0.0, "x_max_us": 0.0, "x_mean_us": 0.0}
    for ns in (1000, 2000, 3000, 4000, 100_000):  # the ring keeps the last 4
        s.record(ns)
    snap = s.snapshot()
    assert snap["exec_max_us"] == 100.0 and snap["exec_mean_us"] == pytest.approx(27.25)
