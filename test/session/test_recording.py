"""The recorder's ROS-free bookkeeping (bam_session.recording): the session cut, the parameter
ledger, the driver's missed cycles."""

from __future__ import annotations

import pytest

from bam_msgs_py.names import STREAM_TOPICS, Topics
from bam_session.recording import (
    DriverMissed,
    FirstProgress,
    ParameterLedger,
    SessionCut,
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
