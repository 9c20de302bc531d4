"""The recorder's ROS-free bookkeeping (bam_session.recording): the session cut, the parameter
ledger, the driver's missed cycles."""

from __future__ import annotations

import pytest

from bam_msgs_py.names import STREAM_TOPICS, Topics
from bam_session.recording import (
    REPAIR_S,
    STALL_S,
    DriverMissed,
    FirstProgress,
    ParameterLedger,
    SessionCut,
    StallWatch,
    recorded_node,
    recorded_through,
)

MS = 1_000_000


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


def test_after_a_stall_the_drain_waits_for_the_repair_and_stops_at_the_first_new_sample():
    """repair_s: a stream silent after the cut is waited for REPAIR_S instead of idle_s; one
    whose samples from after the cut arrive (the backlog came) is drained at once."""
    t = [0.0]
    cut = SessionCut(clock=lambda: t[0], sleep=lambda s: t.__setitem__(0, t[0] + s))
    cut.arrived(Topics.JOINT_STATES, 1)
    took = cut.drain(50, timeout_s=20.0, idle_s=1.0, repair_s=REPAIR_S)
    assert took == pytest.approx(REPAIR_S, abs=0.03)
    t2 = [0.0]
    cut2 = SessionCut(clock=lambda: t2[0])
    backlog = iter([20, 30, 40, 60])  # source stamps (ns): the last is after the cut at 50

    def sleep(s: float) -> None:
        t2[0] += s
        if t2[0] > 2.5:  # the repair delivers after 2.5 s, past the 1 s of idle
            cut2.arrived(Topics.JOINT_STATES, next(backlog, 70))

    cut2._sleep = sleep
    cut2.arrived(Topics.JOINT_STATES, 10)
    took = cut2.drain(50, timeout_s=20.0, idle_s=1.0, repair_s=REPAIR_S)
    assert 2.5 < took < 2.7 and Topics.JOINT_STATES in cut2.caught_up


def test_stall_watch_reports_a_recent_gap_of_its_ticks():
    w = StallWatch(window_s=10.0)
    assert w.longest(0.0) == 0.0  # no tick yet
    for k in range(20):
        w.tick(0.05 * k)  # a 20 Hz timer: no stall
    assert w.longest(1.0) == 0.0
    w.tick(3.0)  # frozen from 0.95 s to 3.0 s
    assert w.longest(3.01) == pytest.approx(2.05)
    assert w.longest(12.9) == pytest.approx(9.9)  # still open: no tick since 3.0 s
    for k in range(1, 300):
        w.tick(3.0 + 0.05 * k)
    assert w.longest(3.0 + 0.05 * 299) == 0.0  # the gap left the 10 s window
    w.tick(30.0)  # a gap still open when asked counts too (the stop came before the tick)
    assert w.longest(30.0 + STALL_S) > STALL_S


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


def test_recorded_through_is_the_slowest_live_stream():
    stamps = {"/a": 5_000, "/b": 3_000, "/c": None, "/gone": 1_000}
    arrival = {"/a": 10.0, "/b": 9.8, "/gone": 7.0}
    # /c never arrived, /gone stopped arriving 3 s ago: the slowest live stream is /b
    assert recorded_through(stamps, arrival, now_s=10.0, live_s=1.0) == 3_000
    assert recorded_through(stamps, arrival, now_s=10.0, live_s=5.0) == 1_000
    assert recorded_through(stamps, arrival, now_s=20.0, live_s=1.0) is None
    assert recorded_through({}, {}, now_s=0.0) is None


def test_until_the_first_progress_every_expected_stream_must_have_its_first_sample():
    """A reader that matched late (/c has a publisher, no message yet): nothing is recorded
    through, so a lockstep driver keeps re-sending its first sample until /c has it too."""
    stamps = {"/a": 1_000, "/b": 1_000, "/c": None}
    arrival = {"/a": 10.0, "/b": 10.0}
    assert recorded_through(stamps, arrival, now_s=10.0, expected=["/a", "/c"]) is None
    assert recorded_through(stamps, arrival, now_s=10.0, expected=["/a", "/b"]) == 1_000
    stamps["/c"], arrival["/c"] = 1_000, 10.0
    assert recorded_through(stamps, arrival, now_s=10.0, expected=["/a", "/c"]) == 1_000


def test_the_first_progress_waits_until_every_first_sample_has_been_in_for_settle_s():
    first = FirstProgress(settle_s=0.5)
    assert not first.ready(True, 10.0)  # complete now: wait settle_s
    assert not first.ready(True, 10.4)
    assert not first.ready(False, 10.45)  # a publisher discovered late, its sample missing
    assert not first.ready(True, 10.6)  # complete again: the settle starts over
    assert first.ready(True, 11.1)
