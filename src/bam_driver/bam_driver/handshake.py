"""Requests handed from a service thread to the driver's loop thread, answered between two
cycles (no ROS import).

The driver node's ``~/tare`` and ``~/reset`` services run on their own thread; DriverCore must
only be touched by the loop thread, between two cycles. A :class:`Handshake` numbers the
requests (generations): the service side :meth:`~Handshake.request`\\ s one and waits for its
outcome, the loop side :meth:`~Handshake.take`\\ s the newest request and
:meth:`~Handshake.finish`\\ es it. :class:`CoreRequests` does this for DriverCore's tare and
fault reset:

- **tare**: the loop starts ``DriverCore.request_tare()`` and reports ``tare_result`` every
  cycle; the answer comes once it is no longer "collecting" (success with the bias, or refused).
- **reset**: the loop clears the latched faults (``DriverCore.reset_faults()``, also the
  backend's latch) and reports the fault text one cycle later, so a persisting condition that
  latches again is said (``""`` = clear).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from bam_driver.driver_core import DriverCore

__all__ = ["CoreRequests", "Handshake"]


class Handshake:
    """Generation-numbered requests from one thread, done by another (module docstring)."""

    def __init__(self) -> None:
        self._asked = 0
        self._taken = 0
        self._done: tuple[int, Any] = (0, None)

    def request(self) -> int:
        """A new request (service thread); its generation."""
        self._asked += 1
        return self._asked

    def take(self) -> int:
        """The newest request not taken yet (loop thread); 0 if there is none. Requests made
        while an earlier one was not taken yet are served by this one."""
        asked = self._asked
        if asked == self._taken:
            return 0
        self._taken = asked
        return asked

    @property
    def taken(self) -> int:
        """The generation taken last (0 = none yet)."""
        return self._taken

    def finish(self, generation: int, outcome: Any) -> None:
        """Report the outcome of request ``generation`` (loop thread; may be reported again)."""
        self._done = (generation, outcome)

    def outcome(self, generation: int) -> Any:
        """The outcome reported for ``generation`` or a later request; None before."""
        done, outcome = self._done
        return outcome if done >= generation else None

    def wait(
        self,
        generation: int,
        timeout_s: float,
        ready: Callable[[Any], bool],
        give_up: Callable[[], bool],
        *,
        poll_s: float = 0.005,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], object] = time.sleep,
    ) -> Any:
        """Poll (service thread) until the outcome of ``generation`` satisfies ``ready``, at
        most ``timeout_s`` (``clock`` s) or until ``give_up()``; that outcome, or None."""
        deadline = clock() + timeout_s
        while clock() < deadline and not give_up():
            sleep(poll_s)
            outcome = self.outcome(generation)
            if outcome is not None and ready(outcome):
                return outcome
        return None


class CoreRequests:
    """``~/tare`` and ``~/reset`` of a DriverCore across threads (module docstring)."""

    RESET_TIMEOUT_S = 5.0
    """Longest wait for a reset's outcome (s)."""

    def __init__(self, core: DriverCore) -> None:
        self.core = core
        self.tare = Handshake()
        self.reset = Handshake()
        self._reset_due = 0  # a reset done in the last cycle: report its outcome next

    @property
    def tare_timeout_s(self) -> float:
        """Longest wait for a tare: its samples at the control rate, plus 10 s."""
        p = self.core.params
        return p.tare_samples / p.rate_hz + 10.0

    def between_cycles(self) -> None:
        """Loop thread, before each cycle: serve the reset, then the tare."""
        core = self.core
        if self._reset_due:
            self.reset.finish(self._reset_due, core.fault)
            self._reset_due = 0
        else:
            generation = self.reset.take()
            if generation:
                core.reset_faults()  # DriverCore and the backend's latch (CanBackend)
                self._reset_due = generation
        if self.tare.take():
            core.request_tare()
        if self.tare.taken:
            self.tare.finish(self.tare.taken, core.tare_result)

    def answer_tare(self, give_up: Callable[[], bool], **wait: Any) -> tuple[bool, str]:
        """Service thread: request a tare and wait for it; (success, message)."""
        result = self.tare.wait(
            self.tare.request(),
            self.tare_timeout_s,
            lambda r: r.status != "collecting",
            give_up,
            **wait,
        )
        if result is None:
            return False, "tare did not complete (driver loop not running?)"
        if result.status == "success":
            f = ", ".join(f"{v:.3f}" for v in result.bias_force)
            return True, f"tare done: force bias [{f}] N"
        return False, f"tare refused: {result.message}"

    def answer_reset(self, give_up: Callable[[], bool], **wait: Any) -> tuple[bool, str]:
        """Service thread: request a fault reset and wait for its outcome; (success, message)."""
        fault = self.reset.wait(
            self.reset.request(), self.RESET_TIMEOUT_S, lambda _f: True, give_up, **wait
        )
        if fault is None:
            return False, "reset did not complete (driver loop not running?)"
        if fault:
            return False, f"reset done, but the fault latched again: {fault}"
        return True, "faults cleared"
