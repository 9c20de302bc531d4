"""A periodic loop runner for one dedicated thread (no ROS import).

The driver's 1 kHz cycle runs here, not in an rclpy timer: the body is called at absolute
deadlines ``start + k·period`` (``time.monotonic_ns``), so the schedule never drifts. When a cycle
overruns (the body, or a stall of the machine, carries the loop past one or more deadlines) the
loop skips to the next deadline that is still in the future and counts the skipped ones as
*missed*; it never bursts to catch up. The body receives the deadline index ``k`` so it can see
a gap (``k - k_previous > 1``) and, e.g., step a simulation by the real elapsed time.

Statistics (actual period, wake-up jitter against the deadline, execution time of the body) go
into preallocated numpy ring buffers; percentiles are computed only when :meth:`RtLoop.stats` is
called (e.g. by the 1 Hz diagnostics), so a cycle costs a few array writes.

Usage (in a node)::

    loop = RtLoop(1_000_000, self._cycle, realtime_priority=80, name="bam_driver")
    loop.start()                   # own thread; SCHED_FIFO if permitted (loop.realtime says)
    ...
    s = loop.stats()               # LoopStats: s.missed, s.period.p99, s.exec.max, ...
    loop.stop()                    # returns once the thread has ended

    def _cycle(self, k: int, deadline_ns: int) -> None: ...

Tests pass ``clock_ns`` and ``sleep`` (a fake clock) and call :meth:`RtLoop.run` directly, with
``max_cycles`` or a body that calls :meth:`RtLoop.stop`.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_NS = 1_000_000_000
_MAX_SLEEP_S = 0.05
"""Longest single sleep, so stop() is seen within 50 ms even for slow loops."""


@dataclass(frozen=True, slots=True)
class Distribution:
    """One statistic over the rolling window, in seconds (all 0.0 when there is no sample)."""

    p50: float
    p99: float
    max: float
    mean: float
    count: int


@dataclass(frozen=True, slots=True)
class LoopStats:
    """A snapshot of an :class:`RtLoop`'s counters and its rolling-window statistics.

    ``cycles``: bodies run since start; ``missed``: deadlines skipped since start; ``overruns``:
    cycles after which at least one deadline was skipped. ``window_cycles``/``window_missed``:
    the same over the rolling window (the last ``window`` cycles). ``period``: time between
    consecutive wake-ups; ``jitter``: wake-up time minus deadline (≥ 0); ``exec``: body duration.
    """

    name: str
    period_s: float
    cycles: int
    missed: int
    overruns: int
    window_cycles: int
    window_missed: int
    period: Distribution
    jitter: Distribution
    exec: Distribution
    realtime: bool
    running: bool

    @property
    def missed_rate(self) -> float:
        """Missed deadlines per scheduled deadline over the rolling window (0..1)."""
        total = self.window_cycles + self.window_missed
        return self.window_missed / total if total else 0.0

    @property
    def total_missed_rate(self) -> float:
        """Missed deadlines per scheduled deadline since start (0..1)."""
        total = self.cycles + self.missed
        return self.missed / total if total else 0.0


def _distribution(values_ns: np.ndarray) -> Distribution:
    if values_ns.size == 0:
        return Distribution(0.0, 0.0, 0.0, 0.0, 0)
    p50, p99 = np.percentile(values_ns, (50.0, 99.0))
    return Distribution(
        float(p50) / _NS,
        float(p99) / _NS,
        float(values_ns.max()) / _NS,
        float(values_ns.mean()) / _NS,
        int(values_ns.size),
    )


def try_realtime(priority: int) -> bool:
    """Put the calling thread under SCHED_FIFO at ``priority``; False if not permitted/available."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, AttributeError, OSError):
        return False
    return True


class RtLoop:
    """Calls ``body(k, deadline_ns)`` at ``start + k·period_ns`` until :meth:`stop`.

    ``k`` counts deadlines, not calls: after missed deadlines it jumps. ``deadline_ns`` is on the
    ``clock_ns`` time base. An exception in the body ends the loop; :meth:`run` re-raises it and a
    thread started by :meth:`start` keeps it in :attr:`error`.
    """

    def __init__(
        self,
        period_ns: int,
        body: Callable[[int, int], object],
        *,
        window: int = 4096,
        realtime_priority: int | None = None,
        name: str = "rt_loop",
        clock_ns: Callable[[], int] = time.monotonic_ns,
        sleep: Callable[[float], object] = time.sleep,
    ) -> None:
        if int(period_ns) <= 0:
            raise ValueError(f"period_ns must be > 0, got {period_ns}")
        if int(window) < 2:
            raise ValueError(f"window must be >= 2, got {window}")
        self.period_ns = int(period_ns)
        self.name = name
        self._body = body
        self._clock = clock_ns
        self._sleep = sleep
        self._priority = realtime_priority
        self._window = int(window)
        self._period_buf = np.zeros(self._window, dtype=np.int64)
        self._jitter_buf = np.zeros(self._window, dtype=np.int64)
        self._exec_buf = np.zeros(self._window, dtype=np.int64)
        self._missed_buf = np.zeros(self._window, dtype=np.int64)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._running = False
        self.realtime = False
        self.error: BaseException | None = None
        self._reset_counters()

    def _reset_counters(self) -> None:
        self.cycles = 0
        self.missed = 0
        self.overruns = 0
        self._n = 0  # samples written to the ring buffers
        self._n_period = 0

    # ---------------------------------------------------------------- control

    @property
    def running(self) -> bool:
        return self._running

    def start(self) -> threading.Thread:
        """Run the loop in a new daemon thread named after the loop; returns the thread."""
        if self._thread is not None and self._thread.is_alive():
            raise RuntimeError(f"{self.name}: already running")
        self._stop.clear()
        self.error = None

        def target() -> None:
            # The error is kept in self.error for the owner to report; the thread ends quietly.
            with contextlib.suppress(BaseException):
                self.run()

        self._thread = threading.Thread(target=target, name=self.name, daemon=True)
        self._thread.start()
        return self._thread

    def stop(self, timeout: float | None = 5.0) -> bool:
        """Ask the loop to end after the current cycle; join its thread. True if it has ended."""
        self._stop.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
            return not thread.is_alive()
        return True

    # ---------------------------------------------------------------- the loop

    def run(self, max_cycles: int | None = None) -> None:
        """Run the loop in the calling thread until :meth:`stop` (or ``max_cycles`` bodies)."""
        if self._priority is not None:
            self.realtime = try_realtime(self._priority)
        clock, sleep, body, stop = self._clock, self._sleep, self._body, self._stop
        period, window = self.period_ns, self._window
        period_buf, jitter_buf = self._period_buf, self._jitter_buf
        exec_buf, missed_buf = self._exec_buf, self._missed_buf
        self._running = True
        try:
            start = clock()
            k = 0
            last_wake: int | None = None
            while not stop.is_set():
                deadline = start + k * period
                now = clock()
                while now < deadline:
                    sleep(min((deadline - now) / _NS, _MAX_SLEEP_S))
                    if stop.is_set():
                        return
                    now = clock()
                body(k, deadline)
                end = clock()
                i = self._n % window
                jitter_buf[i] = now - deadline
                exec_buf[i] = end - now
                if last_wake is not None:
                    period_buf[self._n_period % window] = now - last_wake
                    self._n_period += 1
                last_wake = now
                # Next deadline: k + 1 unless the cycle ended past it; then the first future one.
                k_next = k + 1
                skipped = 0
                if end > start + k_next * period:
                    k_future = (end - start) // period + 1
                    skipped = k_future - k_next
                    k_next = k_future
                    self.missed += skipped
                    self.overruns += 1
                missed_buf[i] = skipped
                self._n += 1
                self.cycles += 1
                k = k_next
                if max_cycles is not None and self.cycles >= max_cycles:
                    return
        except BaseException as exc:
            self.error = exc
            raise
        finally:
            self._running = False

    # ---------------------------------------------------------------- statistics

    def stats(self) -> LoopStats:
        """Counters and p50/p99/max/mean of period, jitter and execution time over the window."""
        n = min(self._n, self._window)
        n_period = min(self._n_period, self._window)
        return LoopStats(
            name=self.name,
            period_s=self.period_ns / _NS,
            cycles=self.cycles,
            missed=self.missed,
            overruns=self.overruns,
            window_cycles=n,
            window_missed=int(self._missed_buf[:n].sum()),
            period=_distribution(self._period_buf[:n_period].copy()),
            jitter=_distribution(self._jitter_buf[:n].copy()),
            exec=_distribution(self._exec_buf[:n].copy()),
            realtime=self.realtime,
            running=self._running,
        )

    def reset_stats(self) -> None:
        """Zero the counters and empty the windows (e.g. after start-up transients)."""
        self._reset_counters()
