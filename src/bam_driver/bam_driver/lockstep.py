"""The driver's lockstep schedule: simulated time that advances as fast as the graph answers
(no ROS import).

Step k has the stamp ``(k + 1) · period`` (sim time, > 0). Before step k + 1 the scheduler waits
for the command answering sample k (its stamp) for at most ``timeout_s``; a timeout is counted
and the step runs anyway (DriverCore then gets the newest command there is, and its watchdog
decides between it and the safe command). Start-up: sample 0 is re-published until it is
answered (the controller answers a re-sent sample again, so a first answer the one-commander
rule refused is not the end of it: :mod:`bam_control.sample_assembler`) and
``wait_subscribers`` subscriptions of ``/bam/joint_states`` are matched and ``ready(stamp)``
says so (the driver node: a recorder, if one reports progress, has written sample 0 on every
stream it expects, so a recording holds the run's first sample however late the recorder's
readers matched), for at most ``startup_timeout_s``, so a run starts only once the graph (and
e.g. a recorder) is up. With ``end_ns`` > 0 the run ends at a device-time instant: the first
sample stamped at or after it is the last; once it is answered (or timed out) the scheduler
calls ``on_end()`` and holds until ``stop`` (the device's time stands still), so two runs of a
seed hold the same samples whenever they are stopped. With
``max_speed`` > 0 the steps are paced to at most that many times real time from step 1 on; a run
that fell behind that pace by more than :data:`PACE_SLACK_STEPS` steps (a hold for the recorder,
a slow answer, a machine stall) goes on at the pace from where it is instead of catching up in a
burst (a burst of thousands of samples at full speed is what overran a recorder). The run does
not depend on machine stalls: the same seed gives the same joint-state sequence.

A recorder in another process is never outrun (:class:`RecorderGate`): once it reports
the newest sample it has written on every stream (``/bam/recorder/progress``), step k waits while
that is more than ``window`` behind it. The streams' writers keep 5 s of samples for a reliable
reader (``bam_msgs_py.qos.STREAM_HISTORY_DEPTH``), so with a window inside that a lockstep
recording loses no sample however slow the recorder gets (a loaded machine, a stall). A recorder
that reports no progress for ``stall_s`` is no longer waited for (counted); one that stops
recording says so (progress :data:`RecorderGate.DONE`). Real time never waits: the gate is a
lockstep part only.

The waiting and the clock are injected (``wait_answer``, ``subscribers``, ``stop``, ``clock_ns``),
so a test drives :meth:`LockstepScheduler.run` deterministically on a fake clock. In the driver
node ``wait_answer`` is :meth:`CommandSlot.wait_for`, the slot the command subscription fills.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from bam_msgs_py.health import ERROR, OK, Health
from bam_msgs_py.names import RECORDING_DONE_STAMP_NS

__all__ = ["PACE_SLACK_STEPS", "CommandSlot", "LockstepScheduler", "RecorderGate", "StopEvent"]

PACE_SLACK_STEPS = 20
"""Steps a paced run (``max_speed`` > 0) may fall behind its pace and still catch up (20 ms at
1x: the VM's short stalls); further behind, the pace restarts from the present step."""


class StopEvent(Protocol):
    """What the scheduler needs of a ``threading.Event``."""

    def is_set(self) -> bool: ...

    def wait(self, timeout: float | None = None) -> bool: ...


class CommandSlot:
    """The newest admitted command ``(stamp_ns, effort)`` (None: none), handed from the command
    subscription to the loop thread by one attribute assignment (:attr:`command`). With
    ``notify`` (lockstep) a condition also wakes :meth:`wait_for`; without, :meth:`put` takes no
    lock (real time: the loop only reads the newest)."""

    def __init__(self, stop: StopEvent, notify: bool) -> None:
        self.command: tuple[int, Any] | None = None
        self._stop = stop
        self._cond = threading.Condition() if notify else None

    def put(self, command: tuple[int, Any] | None) -> None:
        """Replace the command (None drops it: the core's watchdog then applies the safe one)."""
        cond = self._cond
        if cond is None:
            self.command = command
            return
        with cond:
            self.command = command
            cond.notify_all()

    def wait_for(self, stamp_ns: int, timeout_s: float) -> bool:
        """Wait (``notify`` only) until the command is stamped ``stamp_ns``, at most
        ``timeout_s``; False on a timeout or once ``stop`` is set."""
        cond = self._cond
        if cond is None:
            raise RuntimeError("CommandSlot.wait_for needs notify=True")
        stop = self._stop
        with cond:

            def answered() -> bool:
                cmd = self.command
                return stop.is_set() or (cmd is not None and cmd[0] == stamp_ns)

            return cond.wait_for(answered, timeout_s) and not stop.is_set()

    def wake(self) -> None:
        """Wake every waiter (after ``stop`` was set)."""
        if self._cond is not None:
            with self._cond:
                self._cond.notify_all()


class RecorderGate:
    """Lockstep backpressure from a recorder (module docstring).

    :meth:`progress` is called with the recorder's newest sample stamp written on every stream
    (ns; :data:`DONE` once it records no more); :meth:`hold` (the loop thread, before a step)
    returns at once while the recorder is at most ``window_s`` behind the step's stamp, else
    waits for it. A recorder that reports no progress for ``stall_s`` while the gate holds is
    let go (``stalls`` + 1) until it reports again. ``window_s`` 0 turns the gate off."""

    DONE = RECORDING_DONE_STAMP_NS
    """Progress of a recorder that records no more (no step is held for it)."""

    def __init__(
        self,
        window_s: float,
        stall_s: float,
        stop: StopEvent,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        poll_s: float = 0.05,
    ) -> None:
        self.window_ns = round(window_s * 1e9)
        self.stall_ns = round(stall_s * 1e9)
        self._stop = stop
        self._clock = clock_ns
        self._poll_s = poll_s
        self._cond = threading.Condition()
        self.recorded_ns: int | None = None
        """The recorder's progress (None: no recorder has reported, or it was let go)."""
        self.holds = 0
        """Steps that waited (or wait now) for the recorder."""
        self.held_ns = 0
        """Time spent waiting (ns, ``clock_ns``)."""
        self.stalls = 0
        """Times a recorder was let go after ``stall_s`` without progress."""

    def progress(self, recorded_ns: int) -> None:
        """The recorder has written every stream up to the sample stamped ``recorded_ns``."""
        with self._cond:
            self.recorded_ns = int(recorded_ns)
            self._cond.notify_all()

    def lag_ns(self, stamp_ns: int) -> int:
        """How far the recorder is behind ``stamp_ns`` (0 when none reports or it is ahead)."""
        rec = self.recorded_ns
        return 0 if rec is None or rec == self.DONE else max(0, stamp_ns - rec)

    def hold(self, stamp_ns: int) -> None:
        """Before the step stamped ``stamp_ns``: wait while the recorder is more than the window
        behind it (or until ``stop``, or a stall)."""
        rec = self.recorded_ns
        if self.window_ns <= 0 or rec is None or stamp_ns - rec <= self.window_ns:
            return
        self.holds += 1
        clock = self._clock
        t0 = clock()
        last_progress = t0
        stop = self._stop
        with self._cond:
            while not stop.is_set():
                rec = self.recorded_ns
                if rec is None or stamp_ns - rec <= self.window_ns:
                    break
                before = rec
                self._cond.wait(self._poll_s)
                now = clock()
                if self.recorded_ns != before:
                    last_progress = now
                elif now - last_progress >= self.stall_ns:
                    self.stalls += 1
                    self.recorded_ns = None  # let go until it reports again
                    break
        self.held_ns += clock() - t0

    def wake(self) -> None:
        """Wake a waiting :meth:`hold` (after ``stop`` was set)."""
        with self._cond:
            self._cond.notify_all()

    def health(self, stamp_ns: int) -> dict[str, object]:
        """Values for the loop status: whether a recorder paces the run, and the waits."""
        rec = self.recorded_ns
        return {
            "recorder_paced": rec is not None and rec != self.DONE,
            "recorder_lag_s": self.lag_ns(stamp_ns) * 1e-9,
            "recorder_holds": self.holds,
            "recorder_held_s": self.held_ns * 1e-9,
            "recorder_stalls": self.stalls,
        }


class LockstepScheduler:
    """Runs the lockstep steps (module docstring). ``wait_answer(stamp_ns, timeout_s)`` returns
    True once the command answering ``stamp_ns`` is in (False on a timeout or a stop);
    ``subscribers()`` is the number of matched ``/bam/joint_states`` subscriptions; ``gate``
    (:meth:`RecorderGate.hold`) is asked before each step whether a recorder holds it."""

    RESEND_S = 0.02
    """Start-up hold: the pause (s) between re-sends of an answered sample 0 while the graph or
    a recorder is not there yet."""

    def __init__(
        self,
        period_ns: int,
        *,
        timeout_s: float,
        startup_timeout_s: float,
        wait_subscribers: int,
        max_speed: float,
        wait_answer: Callable[[int, float], bool],
        subscribers: Callable[[], int],
        stop: StopEvent,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        gate: RecorderGate | None = None,
        ready: Callable[[int], bool] | None = None,
        end_ns: int = 0,
        on_end: Callable[[], None] | None = None,
    ) -> None:
        self.period_ns = int(period_ns)
        self.timeout_s = float(timeout_s)
        self.startup_timeout_ns = round(startup_timeout_s * 1e9)
        self.wait_subscribers = int(wait_subscribers)
        self.max_speed = float(max_speed)
        self._wait_answer = wait_answer
        self._subscribers = subscribers
        self._stop = stop
        self._clock = clock_ns
        self.gate = gate
        self._ready = ready
        self.end_ns = int(end_ns)
        """The run's last sample is the first stamped at or after this (ns; 0: no end)."""
        self._on_end = on_end
        self.ended = False
        """The last sample (``end_ns``) was stepped and answered: the run holds."""
        self.steps = 0
        self.timeouts = 0
        self.pace_restarts = 0
        """Times a paced run fell behind by more than PACE_SLACK_STEPS and restarted its pace."""
        self.running = False
        self.started_ns: int | None = None

    def stamp(self, k: int) -> int:
        """The sim-time stamp of step ``k`` (ns)."""
        return (k + 1) * self.period_ns

    def run(self, step: Callable[[int, int], None], republish: Callable[[], None]) -> None:
        """Run until ``stop`` is set: ``step(k, stamp_ns)`` does step k (cycle, publish);
        ``republish()`` sends sample 0 again during the start-up hold."""
        stop = self._stop
        clock = self._clock
        hold = None if self.gate is None else self.gate.hold
        self.started_ns = clock()
        self.running = True
        try:
            k = 0
            t0 = k0 = 0
            paced_ns = self.period_ns / self.max_speed if self.max_speed > 0.0 else 0.0
            prev: int | None = None
            while not stop.is_set():
                now = self.stamp(k)
                if prev is not None and not self._wait_answer(prev, self.timeout_s):
                    if stop.is_set():
                        return
                    self.timeouts += 1
                if self.end_ns and prev is not None and prev >= self.end_ns:
                    self._hold_end()
                    return
                if hold is not None:
                    hold(now)
                    if stop.is_set():
                        return
                step(k, now)
                if k == 0:
                    self._hold_start(now, republish)
                prev = now
                k += 1
                self.steps = k
                if paced_ns:  # wall ns per step (max_speed > 0)
                    if k == 1:
                        t0, k0 = clock(), 1
                    ahead = t0 + int((k - k0) * paced_ns) - clock()
                    if ahead > 0:
                        stop.wait(ahead * 1e-9)
                    elif ahead < -PACE_SLACK_STEPS * paced_ns:
                        t0, k0 = clock(), k  # behind the pace: go on from here, no burst
                        self.pace_restarts += 1
        finally:
            self.running = False

    def _hold_start(self, stamp: int, republish: Callable[[], None]) -> None:
        """Re-publish sample 0 until it is answered, enough subscribers are matched and
        ``ready`` (module docstring)."""
        deadline = self._clock() + self.startup_timeout_ns
        ready = self._ready
        stop = self._stop
        while not stop.is_set() and self._clock() < deadline:
            if not self._wait_answer(stamp, 0.1):
                republish()
                continue
            if self._subscribers() >= self.wait_subscribers and (ready is None or ready(stamp)):
                return
            # answered; the graph or a recorder is not there yet: re-send at a polite rate (a
            # busy loop of re-sends starves the executors that are to tell us they are there)
            stop.wait(self.RESEND_S)
            republish()

    def _hold_end(self) -> None:
        """The last sample is stepped and answered: say so, then hold until ``stop``."""
        self.ended = True
        if self._on_end is not None:
            self._on_end()
        while not self._stop.wait(0.5):
            pass

    def health(self) -> Health:
        """The ``<driver>: loop`` status in lockstep: steps, timeouts, steps per second (wall
        clock since the start) and the sim time reached."""
        elapsed = 0 if self.started_ns is None else self._clock() - self.started_ns
        values: dict[str, object] = {
            "running": self.running,
            "lockstep": True,
            "cycles": self.steps,
            "timeouts": self.timeouts,
            "pace_restarts": self.pace_restarts,
            "steps_per_s": self.steps / max(elapsed * 1e-9, 1e-9),
            "sim_time_s": self.steps * self.period_ns * 1e-9,
            "ended": self.ended,
        }
        if self.gate is not None:
            values.update(self.gate.health(self.stamp(self.steps)))
        return Health(values, OK if self.running else ERROR, "ended: holding" if self.ended else "")
