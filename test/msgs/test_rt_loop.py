"""RtLoop stepped by a fake clock: deadlines, missed cycles, no catch-up burst, stats, stop."""

from __future__ import annotations

import os
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ros_helpers import wait_for

from bam_msgs_py import rt_loop
from bam_msgs_py.rt_loop import RtLoop

P = 1_000_000  # 1 ms period, ns
T0 = 5_000_000_000


class FakeClock:
    """Monotonic ns clock that only moves when the loop sleeps or the body 'works'."""

    def __init__(self, t0: int = T0, oversleep: dict[int, int] | None = None):
        self.t = t0
        self.sleeps: list[float] = []
        self.oversleep = oversleep or {}  # sleep call index -> extra ns (a VM stall)

    def now(self) -> int:
        return self.t

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        extra = self.oversleep.get(len(self.sleeps), 0)
        self.sleeps.append(seconds)
        self.t += round(seconds * 1e9) + extra


def make_loop(exec_ns, clock: FakeClock | None = None, n: int = 10, **kwargs):
    """A loop whose body 'takes' exec_ns(call_index) ns; returns (loop, calls, clock)."""
    clock = clock or FakeClock()
    calls: list[tuple[int, int, int, int]] = []  # (k, deadline, start, end)

    def body(k: int, deadline: int) -> None:
        start = clock.t
        clock.t += exec_ns(len(calls))
        calls.append((k, deadline, start, clock.t))

    loop = RtLoop(P, body, clock_ns=clock.now, sleep=clock.sleep, **kwargs)
    loop.run(max_cycles=n)
    return loop, calls, clock


def test_steady_loop_hits_every_deadline():
    loop, calls, _ = make_loop(lambda i: 100_000, n=10)
    assert [c[0] for c in calls] == list(range(10))
    assert [c[1] for c in calls] == [T0 + k * P for k in range(10)]
    assert all(start == deadline for _, deadline, start, _ in calls)
    s = loop.stats()
    assert (s.cycles, s.missed, s.overruns, s.window_missed) == (10, 0, 0, 0)
    assert s.period.count == 9 and s.period.p50 == pytest.approx(1e-3) and s.period.max == 1e-3
    assert s.exec.p50 == pytest.approx(1e-4) and s.exec.max == pytest.approx(1e-4)
    assert s.jitter.max == 0.0
    assert s.missed_rate == 0.0 and not s.running


def test_overrun_skips_to_next_future_deadline_and_counts_missed():
    # Cycle 3 takes 3.5 periods: it starts at 3P, ends at 6.5P; deadlines 4, 5, 6 are missed.
    loop, calls, _ = make_loop(lambda i: 3_500_000 if i == 3 else 100_000, n=6)
    assert [c[0] for c in calls] == [0, 1, 2, 3, 7, 8]
    assert calls[4][2] == T0 + 7 * P  # waits for deadline 7, no burst right after the overrun
    s = loop.stats()
    assert (s.missed, s.overruns, s.window_missed) == (3, 1, 3)
    assert s.missed_rate == pytest.approx(3 / 9)
    assert s.exec.max == pytest.approx(3.5e-3)
    assert s.period.max == pytest.approx(4e-3)


def test_ending_exactly_on_the_next_deadline_is_not_a_miss():
    loop, calls, _ = make_loop(lambda i: P, n=5)
    assert [c[0] for c in calls] == list(range(5))
    assert loop.missed == 0 and loop.stats().jitter.max == 0.0


def test_late_wakeup_runs_once_then_skips():
    # The sleep before deadline 2 oversleeps by 2.5 periods (a VM stall).
    clock = FakeClock(oversleep={1: 2_500_000})
    loop, calls, _ = make_loop(lambda i: 100_000, clock=clock, n=5)
    assert [c[0] for c in calls] == [0, 1, 2, 5, 6]
    assert calls[2][2] - calls[2][1] == 2_500_000  # ran late once for deadline 2 ...
    assert loop.missed == 2  # ... then 3 and 4 were skipped, not run back to back
    assert loop.stats().jitter.max == pytest.approx(2.5e-3)


def test_rolling_window_forgets_old_misses():
    loop, _, _ = make_loop(lambda i: 2_500_000 if i == 1 else 10_000, n=20, window=8)
    s = loop.stats()
    assert s.missed == 2 and s.window_missed == 0 and s.window_cycles == 8
    assert s.exec.count == 8 and s.exec.max == pytest.approx(1e-5)
    assert s.total_missed_rate == pytest.approx(2 / 22)
    loop.reset_stats()
    s = loop.stats()
    assert (s.cycles, s.missed, s.window_cycles, s.exec.count) == (0, 0, 0, 0)


def test_percentiles_over_window():
    # 99 cycles of 100 us and one of 900 us: p50 is 100 us, max is 900 us.
    loop, _, _ = make_loop(lambda i: 900_000 if i == 50 else 100_000, n=100, window=128)
    s = loop.stats()
    assert s.exec.p50 == pytest.approx(1e-4)
    assert s.exec.max == pytest.approx(9e-4)
    assert 1e-4 <= s.exec.p99 <= 9e-4
    assert s.exec.mean == pytest.approx((99 * 1e-4 + 9e-4) / 100)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=5 * P), min_size=1, max_size=60))
def test_schedule_invariants(exec_times):
    loop, calls, _ = make_loop(lambda i: exec_times[i], n=len(exec_times))
    assert len(calls) == len(exec_times)
    skipped = 0
    for i, (k, deadline, start, _end) in enumerate(calls):
        assert deadline == T0 + k * P
        assert start >= deadline  # never early
        if i:
            k_prev, _, _, end_prev = calls[i - 1]
            # The deadline run is k_prev + 1 if it was not yet past, else the first future one.
            expected = k_prev + 1 if end_prev <= T0 + (k_prev + 1) * P else (end_prev - T0) // P + 1
            assert k == expected
            assert start == max(deadline, end_prev)  # no burst: waits for its deadline
            skipped += k - k_prev - 1
    k_last, _, _, end_last = calls[-1]
    if end_last > T0 + (k_last + 1) * P:  # the last cycle's overrun is counted too
        skipped += (end_last - T0) // P - k_last
    assert loop.missed == skipped
    assert loop.stats().window_missed == skipped  # all cycles fit in the default window


def test_body_can_stop_the_loop():
    holder: list[RtLoop] = []
    clock = FakeClock()

    def body(k: int, deadline: int) -> None:
        clock.t += 1000
        if k == 5:
            holder[0].stop()

    loop = RtLoop(P, body, clock_ns=clock.now, sleep=clock.sleep)
    holder.append(loop)
    loop.run()
    assert loop.cycles == 6 and not loop.running


def test_body_exception_ends_run_and_is_kept():
    clock = FakeClock()

    def body(k: int, deadline: int) -> None:
        clock.t += 1000
        if k == 2:
            raise RuntimeError("boom")

    loop = RtLoop(P, body, clock_ns=clock.now, sleep=clock.sleep)
    with pytest.raises(RuntimeError, match="boom"):
        loop.run()
    assert isinstance(loop.error, RuntimeError) and loop.cycles == 2 and not loop.running


def test_thread_start_and_stop_with_real_clock():
    seen = threading.Event()
    loop = RtLoop(P, lambda k, d: seen.set(), name="test_rt")
    thread = loop.start()
    assert thread.name == "test_rt"
    wait_for(lambda: loop.cycles >= 3, what="3 cycles")
    assert loop.running
    with pytest.raises(RuntimeError):
        loop.start()
    assert loop.stop() is True
    assert not thread.is_alive() and not loop.running and loop.error is None
    n = loop.cycles
    assert loop.stats().cycles == n >= 3


def test_stop_interrupts_a_long_sleep():
    loop = RtLoop(60 * 1_000_000_000, lambda k, d: None)  # one cycle a minute
    loop.start()
    wait_for(lambda: loop.cycles >= 1, what="first cycle")
    assert loop.stop(timeout=10.0) is True
    assert loop.cycles == 1


def test_thread_body_error_is_reported_not_raised():
    def body(k: int, deadline: int) -> None:
        raise ValueError("bad sample")

    loop = RtLoop(P, body)
    thread = loop.start()
    thread.join(30)
    assert not thread.is_alive()
    assert isinstance(loop.error, ValueError) and loop.stop() is True


def test_realtime_request(monkeypatch):
    def denied(*_a):
        raise PermissionError("not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", denied)
    loop, _, _ = make_loop(lambda i: 10, n=2, realtime_priority=80)
    assert loop.realtime is False and loop.stats().realtime is False

    granted: list[tuple] = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda *a: granted.append(a))
    loop, _, _ = make_loop(lambda i: 10, n=2, realtime_priority=80)
    assert loop.realtime is True and granted[0][1] == os.SCHED_FIFO

    loop, _, _ = make_loop(lambda i: 10, n=2)  # not asked: not attempted
    assert loop.realtime is False and len(granted) == 1


def test_try_realtime_returns_bool_on_this_machine():
    # Whatever the permissions here, it reports instead of raising; restore the policy after.
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        assert rt_loop.try_realtime(1) in (True, False)
    finally:
        os.sched_setscheduler(0, before[0], before[1])


@pytest.mark.parametrize("kwargs", [{"period_ns": 0}, {"period_ns": P, "window": 1}])
def test_bad_arguments(kwargs):
    with pytest.raises(ValueError):
        RtLoop(body=lambda k, d: None, **kwargs)
