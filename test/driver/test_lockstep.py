"""LockstepScheduler and CommandSlot: which stamp each step waits for, timeouts, the start-up
hold and the pacing, on a fake clock (no threads except where the slot's waiting is the test)."""

from __future__ import annotations

import threading

import pytest

from bam_driver.lockstep import CommandSlot, LockstepScheduler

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
    assert w.republished == pytest.approx(1.0 / 0.1e-3, rel=0.01)  # 0.1 ms per answered wait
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
