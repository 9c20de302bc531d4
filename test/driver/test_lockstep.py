"""LockstepScheduler and CommandSlot: which stamp each step waits for, timeouts, the start-up
hold and the pacing, on a fake clock (no threads except where the slot's waiting is the test)."""

from __future__ import annotations

import threading
from itertools import pairwise

import pytest

from bam_driver.lockstep import CommandSlot, LockstepScheduler, RecorderGate

MS = 1_000_000


class World:
    """A fake steady clock, stop event and graph: ``answers`` says which stamps get an answer,
    waiting advances the clock by what was waited."""

    def __init__(self, answers=lambda stamp: True, subscribers: int = 1, stop_after: int = 5):
        self.t = 1_000 * MS
        self.answers = answers
        self.n_subscribers = subscribers
        self.stop_after = stop_after
        self.waits: list[tuple[int, float]] = []
        self.steps: list[tuple[int, int]] = []
        self.republished = 0
        self.slept: list[float] = []
        self._stop = False

    # StopEvent
    def is_set(self) -> bool:
        return self._stop

    def wait(self, timeout: float | None = None) -> bool:
        self.slept.append(timeout or 0.0)
        self.t += round((timeout or 0.0) * 1e9)
        return self._stop

    def clock(self) -> int:
        return self.t

    def wait_answer(self, stamp: int, timeout_s: float) -> bool:
        self.waits.append((stamp, timeout_s))
        if self.answers(stamp):
            self.t += 100_000  # the graph answers in 0.1 ms
            return True
        self.t += round(timeout_s * 1e9)
        return False

    def step(self, k: int, stamp: int) -> None:
        self.steps.append((k, stamp))
        self.t += 200_000  # a cycle takes 0.2 ms
        if len(self.steps) >= self.stop_after:
            self._stop = True

    def republish(self) -> None:
        self.republished += 1

    def scheduler(self, **kw) -> LockstepScheduler:
        args = dict(timeout_s=0.5, startup_timeout_s=60.0, wait_subscribers=1, max_speed=0.0)
        args.update(kw)
        return LockstepScheduler(
            MS,
            **args,
            wait_answer=self.wait_answer,
            subscribers=lambda: self.n_subscribers,
            stop=self,
            clock_ns=self.clock,
        )


def test_step_k_is_stamped_k_plus_one_periods_and_waits_for_the_answer_to_k_minus_one():
    w = World()
    s = w.scheduler()
    s.run(w.step, w.republish)
    assert w.steps == [(k, (k + 1) * MS) for k in range(5)]
    # the start-up hold asks once for sample 0, then each step waits for the previous stamp
    assert [stamp for stamp, _ in w.waits] == [MS, MS, 2 * MS, 3 * MS, 4 * MS]
    assert s.steps == 5 and s.timeouts == 0 and not s.running


def test_a_missing_answer_is_a_counted_timeout_and_the_step_runs_anyway():
    w = World(answers=lambda stamp: stamp != 3 * MS)
    s = w.scheduler()
    s.run(w.step, w.republish)
    assert s.timeouts == 1 and len(w.steps) == 5
    assert (3 * MS, 0.5) in w.waits


def test_start_up_holds_sample_0_until_answered_and_subscribed():
    answered_after = {"n": 0}

    def answers(stamp: int) -> bool:
        answered_after["n"] += 1
        return answered_after["n"] > 3  # the graph comes up after three tries

    w = World(answers=answers, subscribers=2)
    s = w.scheduler(wait_subscribers=2)
    s.run(w.step, w.republish)
    assert w.republished == 3 and s.timeouts == 0
    # with too few subscribers the hold lasts until the start-up timeout, then the run goes on
    w = World(subscribers=1)
    s = w.scheduler(wait_subscribers=2, startup_timeout_s=1.0)
    s.run(w.step, w.republish)
    # re-sent every RESEND_S once answered (+ 0.1 ms per answered wait), not in a busy loop
    assert w.republished == pytest.approx(1.0 / (s.RESEND_S + 0.1e-3), rel=0.02)
    assert len(w.steps) == 5


def test_no_answer_at_start_up_ends_at_the_start_up_timeout():
    w = World(answers=lambda stamp: False)
    s = w.scheduler(startup_timeout_s=2.0)
    s.run(w.step, w.republish)
    assert w.republished == 20  # 2 s of 0.1 s waits
    assert s.timeouts == 4  # every later step timed out too


def test_max_speed_paces_from_step_1_on():
    w = World(stop_after=6)
    s = w.scheduler(max_speed=0.5)  # half real time: 2 ms per 1 ms step
    t_first = None

    def step(k: int, stamp: int) -> None:
        nonlocal t_first
        if k == 1:
            t_first = w.t
        w.step(k, stamp)

    s.run(step, w.republish)
    assert w.slept and all(x > 0 for x in w.slept)
    # step 5 starts no earlier than 4 paced periods (2 ms each) after step 1's start
    assert w.t - t_first >= 4 * 2 * MS


def test_a_paced_run_that_fell_behind_goes_on_at_the_pace_without_a_burst():
    """After a long hold (here: step 3 takes 1 s, like a wait for the recorder) a run paced at 1x
    does not catch up at full speed: it restarts its pace, and the steps after the hold are
    again one period apart (a burst of catch-up steps is what overran the recorder)."""
    w = World(stop_after=12)
    s = w.scheduler(max_speed=1.0)
    starts: list[int] = []

    def step(k: int, stamp: int) -> None:
        starts.append(w.t)
        w.step(k, stamp)
        if k == 3:
            w.t += 1_000_000_000

    s.run(step, w.republish)
    assert s.pace_restarts == 1
    gaps = [b - a for a, b in pairwise(starts[4:])]
    assert all(g >= MS for g in gaps), gaps  # paced again: no step sooner than 1 ms after the last
    # a short lag (below PACE_SLACK_STEPS steps) is caught up as before: no restart
    w = World(stop_after=12)
    s = w.scheduler(max_speed=1.0)

    def short_lag(k: int, stamp: int) -> None:
        w.step(k, stamp)
        if k == 3:
            w.t += 5 * MS

    s.run(short_lag, w.republish)
    assert s.pace_restarts == 0


def test_a_stop_during_the_wait_ends_the_run_without_a_timeout():
    w = World(stop_after=100)

    def answers(stamp: int) -> bool:
        if stamp == 2 * MS:
            w._stop = True
            return False
        return True

    w.answers = answers
    s = w.scheduler()
    s.run(w.step, w.republish)
    assert s.timeouts == 0 and len(w.steps) == 2


def test_start_up_holds_sample_0_until_ready():
    """``ready``: e.g. a recorder that has not written sample 0 on every stream yet; the hold
    re-sends sample 0 until it has."""
    asked: list[int] = []

    def ready(stamp: int) -> bool:
        asked.append(stamp)
        return len(asked) > 4

    w = World()
    w.scheduler(ready=ready).run(w.step, w.republish)
    assert w.republished == 4 and set(asked) == {MS}
    assert len(w.steps) == 5


def test_a_run_with_an_end_holds_its_last_sample_once_answered():
    """``end_ns``: the first sample stamped at or after it is the last; its answer is waited
    for, ``on_end`` is called once, and the run holds until stopped (no further step)."""
    w = World(stop_after=10_000)
    ended: list[int] = []

    def on_end() -> None:
        ended.append(len(w.steps))
        w._stop = True  # the demo stops the graph once the run ended

    s = w.scheduler(end_ns=round(4.5 * MS), on_end=on_end)
    s.run(w.step, w.republish)
    assert [stamp for _, stamp in w.steps] == [MS, 2 * MS, 3 * MS, 4 * MS, 5 * MS]
    assert ended == [5] and s.ended and w.waits[-1] == (5 * MS, 0.5)
    assert s.health().values["ended"] is True


def test_health():
    w = World()
    s = w.scheduler()
    assert s.health().level == 2  # not running yet: ERROR
    s.run(w.step, w.republish)
    v = s.health().values
    assert v["cycles"] == 5 and v["lockstep"] is True and v["sim_time_s"] == pytest.approx(0.005)
    assert v["steps_per_s"] > 0


def test_command_slot_wakes_a_waiter_on_the_matching_stamp():
    stop = threading.Event()
    slot = CommandSlot(stop, notify=True)
    assert not slot.wait_for(5, 0.01)  # timeout
    got: list[bool] = []
    waiter = threading.Thread(target=lambda: got.append(slot.wait_for(5, 30.0)))
    waiter.start()
    slot.put((4, [0.0] * 4))  # not the one waited for
    slot.put((5, [0.0] * 4))
    waiter.join(30.0)
    assert got == [True] and slot.command[0] == 5
    slot.put(None)
    assert slot.command is None


def test_command_slot_stop_ends_a_wait_as_not_answered():
    stop = threading.Event()
    slot = CommandSlot(stop, notify=True)
    got: list[bool] = []
    waiter = threading.Thread(target=lambda: got.append(slot.wait_for(5, 30.0)))
    waiter.start()
    stop.set()
    slot.wake()
    waiter.join(30.0)
    assert got == [False]
    slot.put((5, None))
    assert not slot.wait_for(5, 0.01)  # stopped: never answered


def test_a_real_time_slot_takes_no_lock_and_cannot_be_waited_on():
    slot = CommandSlot(threading.Event(), notify=False)
    slot.put((1, None))
    assert slot.command == (1, None)
    slot.wake()
    with pytest.raises(RuntimeError):
        slot.wait_for(1, 0.01)


# ---------------------------------------------------------------- RecorderGate (backpressure)
class GateClock:
    """A fake steady clock that advances ``tick_ns`` per reading and may call ``on_tick`` (the
    recorder catching up, in the same thread: the gate's condition lock is reentrant)."""

    def __init__(self, tick_ns: int = 10 * MS, on_tick=None) -> None:
        self.t = 0
        self.tick_ns = tick_ns
        self.on_tick = on_tick

    def __call__(self) -> int:
        self.t += self.tick_ns
        if self.on_tick is not None:
            self.on_tick(self.t)
        return self.t


def _gate(window_s=1.0, stall_s=5.0, clock=None, stop=None):
    return RecorderGate(
        window_s, stall_s, stop or threading.Event(), clock_ns=clock or GateClock(), poll_s=1e-4
    )


def test_the_gate_holds_nothing_without_a_recorder_or_inside_the_window():
    gate = _gate()
    gate.hold(10_000 * MS)  # no recorder has reported
    gate.progress(9_000 * MS)
    gate.hold(10_000 * MS)  # exactly the window behind: goes
    assert gate.holds == 0 and gate.lag_ns(10_000 * MS) == 1_000 * MS
    off = _gate(window_s=0.0)
    off.progress(0)
    off.hold(10_000 * MS)
    assert off.holds == 0


def test_a_step_too_far_ahead_waits_until_the_recorder_catches_up():
    progress = {"ns": 1_000 * MS}

    def recorder_writes(t: int) -> None:  # 100 ms of samples written per 10 ms of wall time
        progress["ns"] += 100 * MS
        gate.progress(progress["ns"])

    gate = _gate(clock=GateClock(on_tick=recorder_writes))
    gate.progress(1_000 * MS)
    gate.hold(3_000 * MS)  # 2 s ahead: held until the recorder is within 1 s
    assert gate.holds == 1 and gate.stalls == 0
    assert 3_000 * MS - gate.recorded_ns <= 1_000 * MS
    assert gate.recorded_ns >= 2_000 * MS
    v = gate.health(3_000 * MS)
    assert v["recorder_paced"] is True and v["recorder_holds"] == 1 and v["recorder_held_s"] > 0


def test_a_stalled_recorder_is_let_go_after_stall_s_and_paces_again_once_it_reports():
    clock = GateClock(tick_ns=1_000 * MS)  # 1 s per reading, the recorder never advances
    gate = _gate(stall_s=5.0, clock=clock)
    gate.progress(0)
    t0 = clock.t
    gate.hold(3_000 * MS)
    assert gate.stalls == 1 and gate.recorded_ns is None
    assert clock.t - t0 >= 5_000 * MS
    gate.hold(4_000 * MS)  # let go: no more waiting
    assert gate.holds == 1
    gate.progress(4_000 * MS)  # it reports again: it paces again
    assert gate.health(4_500 * MS)["recorder_paced"] is True


def test_a_recorder_that_stopped_recording_holds_nothing():
    gate = _gate()
    gate.progress(0)
    gate.progress(RecorderGate.DONE)
    gate.hold(10**12)
    assert gate.holds == 0 and gate.lag_ns(10**12) == 0
    assert gate.health(10**12)["recorder_paced"] is False


def test_a_stop_ends_a_hold():
    stop = threading.Event()
    gate = _gate(clock=GateClock(on_tick=lambda t: stop.set() if t > 50 * MS else None), stop=stop)
    gate.progress(0)
    gate.hold(5_000 * MS)
    assert stop.is_set() and gate.stalls == 0 and gate.holds == 1


def test_a_real_recorder_thread_releases_the_hold():
    gate = RecorderGate(1.0, 30.0, threading.Event(), poll_s=0.01)
    gate.progress(0)

    def recorder() -> None:
        for ns in range(0, 2_001 * MS, 100 * MS):
            gate.progress(ns)

    t = threading.Thread(target=recorder)
    t.start()
    gate.hold(3_000 * MS)
    t.join()
    assert gate.recorded_ns >= 2_000 * MS and gate.stalls == 0


def test_the_scheduler_never_steps_more_than_the_window_ahead_of_a_recorder():
    w = World(stop_after=400)
    recorded = {"ns": 0}
    ahead: list[int] = []

    def slow_recorder(t: int) -> None:  # writes 1 ms of samples per 2 ms of wall time
        recorded["ns"] = min(recorded["ns"] + MS // 2, (len(w.steps)) * MS)
        gate.progress(recorded["ns"])

    gate = RecorderGate(0.05, 5.0, w, clock_ns=GateClock(tick_ns=MS, on_tick=slow_recorder))
    gate.progress(0)
    s = w.scheduler(gate=gate)

    def step(k: int, stamp: int) -> None:
        ahead.append(stamp - gate.recorded_ns)
        w.step(k, stamp)

    s.run(step, w.republish)
    assert len(w.steps) == 400 and gate.holds > 0
    assert max(ahead) <= 50 * MS
    assert s.health().values["recorder_holds"] == gate.holds


def test_a_refused_first_answer_is_answered_again_and_the_run_starts():
    """CI once held a lockstep run at sample 0 for its whole start-up timeout: the controller's
    first answer came before discovery had named its node, the one-commander rule refused it, and
    the controller did not answer the re-sent sample 0 (stepped already). The cores of the three
    parties (scheduler, commander rule, controller stage), on the fake clock: the re-sent sample
    gets the same command again, which is admitted once the graph names the commander."""
    from recording_log import RecordingLog

    from bam_control.command_stage import CommandStage
    from bam_control.params import ControllerParams
    from bam_driver.commander_policy import UNKNOWN_NODE_NAME, CommanderPolicy

    controller = CommandStage(ControllerParams(), RecordingLog(), sim_time=True)
    controller.set_ve_publishers(0)
    policy = CommanderPolicy("bam_controller")
    policy.check([("/", UNKNOWN_NODE_NAME)])  # discovery has the endpoint, not its node yet
    slot: list[tuple[int, object]] = []
    published: list[int] = []

    def publish(stamp: int) -> None:  # the driver's samples → the controller → its commands
        published.append(stamp)
        q, qd = [0.0, 0.2, 0.7], [0.0, 0.0, 0.0]
        out = controller.wrench(stamp, [1.0, 0.0, 0.0], stamp)
        out += controller.joint_state(stamp, q, qd, stamp, stamp * 1e-9)
        for command in out:
            controller.sent(command, 0)
            if policy.admits():
                slot[:] = [(command[0], command[1])]
        policy.check([("/", "bam_controller")])  # the next graph check names it

    w = World(answers=lambda stamp: bool(slot) and slot[0][0] == stamp, stop_after=5)
    s = w.scheduler()
    s.run(lambda k, stamp: (w.step(k, stamp), publish(stamp)), lambda: publish(MS))
    assert [stamp for _, stamp in w.steps] == [k * MS for k in range(1, 6)]
    assert s.timeouts == 0 and w.t - 1_000 * MS < 1_000 * MS  # started at once, not at 60 s
    assert published[:2] == [MS, MS]  # sample 0 once more
    assert policy.counts["commands_refused"] == 1
    assert controller.counts["answers_resent"] == 1 and controller.counts["steps"] == 5
