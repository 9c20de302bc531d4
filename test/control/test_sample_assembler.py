"""SampleAssembler and SensorWatchdog: which sample the controller steps, with what, and why not.

No ROS: the inputs are fed as the controller node's subscriptions would, with the node clock's
now as a plain number (a fake clock)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.params import ControllerParams
from bam_control.sample_assembler import (
    ASSEMBLY_POLICIES,
    DT_FIRST_S,
    DT_MAX_S,
    SampleAssembler,
    SensorWatchdog,
    assembly_mode,
)
from bam_msgs_py.names import FUTURE_STAMP_TOLERANCE_NS

MS = 1_000_000
Q = [0.0, 0.1, 0.7]
QD = [0.0, 0.2, 0.0]
FU = [1.0, 2.0, 3.0]
FVE = [0.0, -4.0, 0.0]


def assembler(ve: bool = True, mode: str = "same_sample") -> SampleAssembler:
    a = SampleAssembler(0.02, 0.05, mode=mode)  # the controller's default timeouts
    a.ve_expected = ve
    return a


def feed(a: SampleAssembler, stamp: int, *, ve: bool = True, now: int | None = None):
    """One driver sample in the driver's publish order (wrench, joint state), then the VE's
    answer: every step handed out."""
    now = stamp if now is None else now
    steps = [*a.wrench(stamp, FU, now).steps, *a.joint_state(stamp, Q, QD, now).steps]
    if ve:
        steps += a.ve_force(stamp, FVE, now).steps
    return steps


def test_a_complete_set_is_stepped_once_with_its_own_inputs():
    a = assembler()
    assert a.wrench(5 * MS, FU, 5 * MS).steps == ()
    assert a.joint_state(5 * MS, Q, QD, 5 * MS).steps == ()  # f_ve still missing
    (s,) = a.ve_force(5 * MS, FVE, 5 * MS).steps
    assert (s.stamp_ns, s.position, s.velocity, s.force, s.ve_force) == (5 * MS, Q, QD, FU, FVE)
    assert s.complete and s.dt_s == DT_FIRST_S
    assert a.last_step_ns == 5 * MS
    # a second f_ve of the same stamp does not step it again
    assert a.ve_force(5 * MS, FVE, 5 * MS).steps == ()


def test_without_a_ve_the_joint_state_and_wrench_complete_the_set():
    a = assembler(ve=False)
    a.wrench(MS, FU, MS)
    (s,) = a.joint_state(MS, Q, QD, MS).steps
    assert s.complete and s.ve_force is None
    assert a.counts["ve_absent_steps"] == 1


def test_any_arrival_order_completes_the_set():
    a = assembler()
    assert a.ve_force(MS, FVE, MS).steps == ()
    assert a.joint_state(MS, Q, QD, MS).steps == ()
    (s,) = a.wrench(MS, FU, MS).steps
    assert s.complete and s.ve_force == FVE


def test_dt_from_the_stamps_clamped_after_a_long_gap():
    a = assembler(ve=False)
    assert [s.dt_s for s in feed(a, MS, ve=False)] == [DT_FIRST_S]
    assert [s.dt_s for s in feed(a, 3 * MS, ve=False)] == [pytest.approx(0.002)]
    a = SampleAssembler(10.0, 0.05)  # a gap below sensor_timeout_s: no reset, dt clamped
    feed(a, MS, ve=False)
    (s,) = feed(a, 2000 * MS, ve=False)
    assert s.dt_s == DT_MAX_S


def test_first_dt_is_configurable():
    a = SampleAssembler(0.02, 0.05, first_dt_s=0.002)
    assert [s.dt_s for s in feed(a, MS, ve=False)] == [0.002]


def test_use_what_is_there_when_the_next_sample_arrives():
    """f_ve of sample 1 never comes: sample 2 forces a partial step of 1 with the newest f_ve
    (if young enough) or none."""
    a = assembler()
    feed(a, 10 * MS)  # complete, f_ve stamped 10 ms
    a.wrench(11 * MS, FU, 11 * MS)
    assert a.joint_state(11 * MS, Q, QD, 11 * MS).steps == ()
    a.wrench(12 * MS, FU, 12 * MS)
    (s,) = a.joint_state(12 * MS, Q, QD, 12 * MS).steps
    assert (s.stamp_ns, s.complete) == (11 * MS, False)
    assert s.ve_force == FVE  # 1 ms old <= ve_timeout_s
    # much later, an f_ve older than ve_timeout_s is not used: free motion
    b = assembler()
    feed(b, 10 * MS)
    b.wrench(70 * MS, FU, 70 * MS)
    b.joint_state(70 * MS, Q, QD, 70 * MS)
    b.wrench(71 * MS, FU, 71 * MS)
    (s,) = b.joint_state(71 * MS, Q, QD, 71 * MS).steps
    assert s.stamp_ns == 70 * MS and s.ve_force is None and not s.complete


def test_an_f_ve_newer_than_the_sample_is_not_used():
    a = assembler()
    feed(a, 10 * MS)
    a.wrench(11 * MS, FU, 11 * MS)
    a.joint_state(11 * MS, Q, QD, 11 * MS)
    a.ve_force(12 * MS, FVE, 12 * MS)  # answers a sample not seen here yet
    (s,) = a.joint_state(12 * MS, Q, QD, 12 * MS).steps
    assert s.stamp_ns == 11 * MS and s.ve_force is None


def test_no_wrench_near_the_sample_gives_no_step():
    a = assembler(ve=False)
    a.joint_state(MS, Q, QD, MS)  # no wrench at all yet
    a.wrench(40 * MS, FU, 40 * MS)
    assert a.joint_state(40 * MS, Q, QD, 40 * MS).steps[0].stamp_ns == 40 * MS
    # sample 1 was forced by sample 40 with no wrench within sensor_timeout_s of it
    assert a.counts["no_wrench"] == 1


def test_future_and_too_old_inputs_are_rejected_and_counted():
    a = assembler()
    now = 100 * MS
    r = a.joint_state(now + FUTURE_STAMP_TOLERANCE_NS + 1, Q, QD, now)
    assert r.rejected == "rejected_stamp_future" and "future" in r.why
    r = a.wrench(now + FUTURE_STAMP_TOLERANCE_NS + 1, FU, now)
    assert r.rejected == "rejected_stamp_future" and r.why.startswith("wrench")
    feed(a, now)
    r = a.ve_force(now - 21 * MS, FVE, now)  # older than sensor_timeout_s before the newest
    assert r.rejected == "rejected_stamp_past" and "before the newest sample" in r.why
    assert a.counts["rejected_stamp_future"] == 2 and a.counts["rejected_stamp_past"] == 1
    # a stamp within the tolerance is fine
    assert not a.wrench(now + FUTURE_STAMP_TOLERANCE_NS, FU, now).rejected


def test_reordered_or_replayed_joint_states_never_displace_the_pending_one():
    a = assembler()
    feed(a, 10 * MS)
    r = a.joint_state(9 * MS, Q, QD, 10 * MS)  # older than the last step
    assert r.rejected == "rejected_stamp_past" and "older than the newest" in r.why
    a.wrench(12 * MS, FU, 12 * MS)
    a.joint_state(12 * MS, Q, QD, 12 * MS)
    r = a.joint_state(11 * MS, [9.0] * 3, QD, 12 * MS)  # older than the pending one
    assert r.rejected == "rejected_stamp_past"
    (s,) = a.ve_force(12 * MS, FVE, 12 * MS).steps
    assert s.stamp_ns == 12 * MS and s.position == Q
    assert a.counts["samples"] == 2


def test_a_stamp_is_stepped_at_most_once():
    a = assembler(ve=False)
    feed(a, 10 * MS, ve=False)
    a.wrench(10 * MS, FU, 10 * MS)
    # the same joint sample again (re-sent): not stepped again, its answer asked for again
    r = a.joint_state(10 * MS, Q, QD, 10 * MS)
    assert r.steps == () and r.repeat and not r.rejected
    assert a.counts["duplicates"] == 1 and a.counts["samples"] == 1
    assert not a.wrench(10 * MS, FU, 10 * MS).steps
    a.wrench(11 * MS, FU, 11 * MS)
    (s,) = a.joint_state(11 * MS, Q, QD, 11 * MS).steps
    assert s.stamp_ns == 11 * MS and a.counts["duplicates"] == 1


def test_a_gap_in_sample_time_asks_for_a_reset_before_the_steps():
    a = assembler(ve=False)
    feed(a, 10 * MS, ve=False)
    a.wrench(40 * MS, FU, 40 * MS)
    r = a.joint_state(40 * MS, Q, QD, 40 * MS)
    assert r.reset and [s.stamp_ns for s in r.steps] == [40 * MS]
    assert a.counts["gap_resets"] == 1
    # a reset is said even when nothing is stepped yet (the set is not complete)
    b = assembler()
    feed(b, 10 * MS)
    r = b.joint_state(40 * MS, Q, QD, 40 * MS)
    assert r.reset and r.steps == ()


def test_dropping_the_pending_sample():
    a = assembler()
    a.wrench(MS, FU, MS)
    a.joint_state(MS, Q, QD, MS)
    a.drop_pending()
    assert a.ve_force(MS, FVE, MS).steps == ()


def test_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="assembly mode"):
        SampleAssembler(0.02, 0.05, mode="whatever")


# ------------------------------------------------------------------ the real-time policy


def test_auto_policy_is_same_sample_on_sim_time_and_newest_ve_in_real_time():
    assert assembly_mode("auto", sim_time=True) == "same_sample"
    assert assembly_mode("auto", sim_time=False) == "newest_ve"
    for mode in ("same_sample", "newest_ve"):
        assert assembly_mode(mode, sim_time=True) == assembly_mode(mode, sim_time=False) == mode
    with pytest.raises(ValueError, match="assembly policy"):
        assembly_mode("fastest", sim_time=False)
    # the controller parameter offers exactly these policies, default auto
    assert ControllerParams().assembly == "auto"
    for policy in ASSEMBLY_POLICIES:
        assert ControllerParams().with_changes(assembly=policy).assembly == policy
    with pytest.raises(ValueError, match="assembly"):
        ControllerParams().with_changes(assembly="fastest")


def test_newest_ve_steps_on_joint_state_and_wrench_with_the_previous_f_ve():
    a = assembler(mode="newest_ve")
    # the very first sample: no f_ve yet, stepped at once in free motion
    (s,) = feed(a, 10 * MS, ve=False)
    assert s.complete and s.ve_force is None
    assert a.ve_force(10 * MS, FVE, 10 * MS).steps == ()  # its f_ve comes too late: no 2nd step
    # sample 11 gets f_ve of 10 (1 ms old) and does not wait for its own
    a.wrench(11 * MS, FU, 11 * MS)
    (s,) = a.joint_state(11 * MS, Q, QD, 11 * MS).steps
    assert (s.stamp_ns, s.complete, s.ve_force) == (11 * MS, True, FVE)
    assert a.counts["ve_absent_steps"] == 1
    # either arrival order of joint state and wrench
    a.ve_force(11 * MS, [1.0, 1.0, 1.0], 11 * MS)
    assert a.joint_state(12 * MS, Q, QD, 12 * MS).steps == ()
    (s,) = a.wrench(12 * MS, FU, 12 * MS).steps
    assert s.stamp_ns == 12 * MS and s.ve_force == [1.0, 1.0, 1.0]
    snap = a.ve_age.snapshot("ve_age")
    assert snap["ve_age_p50_us"] == 1000.0 and snap["ve_age_max_us"] == 1000.0


def test_newest_ve_uses_an_f_ve_of_the_same_sample_when_it_is_already_in():
    a = assembler(mode="newest_ve")
    a.ve_force(5 * MS, FVE, 5 * MS)
    a.joint_state(5 * MS, Q, QD, 5 * MS)
    (s,) = a.wrench(5 * MS, FU, 5 * MS).steps
    assert s.ve_force == FVE and a.ve_age.snapshot("age")["age_max_us"] == 0.0


def test_newest_ve_treats_an_f_ve_older_than_ve_timeout_as_absent():
    a = assembler(mode="newest_ve")
    a.ve_force(10 * MS, FVE, 10 * MS)
    feed(a, 10 * MS, ve=False)
    (s,) = feed(a, 60 * MS, ve=False)  # exactly ve_timeout_s: still used
    assert s.ve_force == FVE
    (s,) = feed(a, 61 * MS, ve=False)
    assert s.ve_force is None and a.counts["ve_absent_steps"] == 1
    # newer than the sample (it answers one not seen here): not used either
    b = assembler(mode="newest_ve")
    b.ve_force(20 * MS, FVE, 20 * MS)
    (s,) = feed(b, 19 * MS, ve=False)
    assert s.ve_force is None


def test_same_sample_steps_only_with_the_f_ve_of_its_own_stamp():
    a = assembler()
    feed(a, 10 * MS)
    a.wrench(11 * MS, FU, 11 * MS)
    assert a.joint_state(11 * MS, Q, QD, 11 * MS).steps == ()  # waits for f_ve of 11
    (s,) = a.ve_force(11 * MS, FVE, 11 * MS).steps
    assert s.stamp_ns == 11 * MS and s.complete
    assert a.ve_age.snapshot("age")["age_max_us"] == 0.0


def test_the_mode_can_change_between_inputs():
    a = assembler()
    feed(a, 10 * MS)
    a.set_mode("newest_ve")
    (s,) = feed(a, 11 * MS, ve=False)
    assert s.stamp_ns == 11 * MS and s.ve_force == FVE
    a.set_mode("same_sample")
    a.wrench(12 * MS, FU, 12 * MS)
    assert a.joint_state(12 * MS, Q, QD, 12 * MS).steps == ()
    with pytest.raises(ValueError, match="assembly mode"):
        a.set_mode("auto")  # a policy, not a mode
    assert a.mode == "same_sample"


@pytest.mark.parametrize("mode", ["same_sample", "newest_ve"])
@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(("js", "wrench", "ve")),
            st.integers(0, 60),  # stamp in ms
            st.integers(-5, 5),  # arrival delay of the node clock (ms)
        ),
        max_size=60,
    )
)
def test_invariants_under_any_input_sequence(mode, events):
    """Whatever arrives, in either mode: steps have strictly increasing stamps, a positive dt at
    most DT_MAX_S, their wrench within sensor_timeout_s, and an f_ve never newer than the
    sample nor older than ve_timeout_s."""
    a = assembler(mode=mode)
    stepped: list[int] = []
    inputs: dict[str, dict[int, list[float]]] = {"wrench": {}, "ve": {}}
    for kind, stamp_ms, delay in events:
        stamp, now = stamp_ms * MS, (stamp_ms + delay) * MS
        value = [float(stamp_ms), 0.0, 0.0]
        if kind == "js":
            r = a.joint_state(stamp, Q, QD, now)
        elif kind == "wrench":
            inputs["wrench"][stamp] = value
            r = a.wrench(stamp, value, now)
        else:
            inputs["ve"][stamp] = value
            r = a.ve_force(stamp, value, now)
        for s in r.steps:
            assert 0.0 < s.dt_s <= DT_MAX_S
            assert not stepped or s.stamp_ns > stepped[-1]
            assert abs(s.force[0] * MS - s.stamp_ns) <= 20 * MS
            if s.ve_force is not None:
                assert 0 <= s.stamp_ns - s.ve_force[0] * MS <= 50 * MS
            stepped.append(s.stamp_ns)


def test_sensor_watchdog_edges_on_a_fake_steady_clock():
    w = SensorWatchdog(0.02)
    assert w.check(100.0) is None  # not armed before the first sample
    assert not w.arrived(1.0)
    assert w.check(1.015) is None
    age = w.check(1.03)
    assert age == pytest.approx(0.03) and w.stale and w.stale_events == 1
    assert w.check(2.0) is None and w.stale_events == 1  # one event per stale period
    assert w.arrived(2.1) and not w.stale  # the sample that ends it
    w.timeout_s = 1.0  # a parameter change applies at the next check
    assert w.check(2.5) is None
