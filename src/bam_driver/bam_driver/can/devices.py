"""Shared pieces of the host-side device models (no ROS import): fault reporting, sequence and
age checks. The devices themselves: :mod:`.encoders`, :mod:`.ati`, :mod:`.brake_board`,
:mod:`.faulhaber`."""

from __future__ import annotations

from collections.abc import Callable

from bam_driver.can.faults import FaultCode

__all__ = ["AgeCheck", "Report", "SequenceCheck"]

Report = Callable[[FaultCode, str, str], None]
"""``report(code, source, detail)``: the backend latches it with the present cycle."""


class SequenceCheck:
    """A modulo-``modulus`` sequence counter per frame: +1 is nominal, +k (k ≤ modulus/2) means
    k − 1 frames were lost (counted in ``lost``; sustained loss ends as a stale fault), 0 in
    the same host cycle is a duplicate, 0 in a later cycle a frozen counter, a step backwards a
    reordered frame. :meth:`update` returns the fault code or None (frame accepted)."""

    def __init__(self, modulus: int = 256) -> None:
        self.modulus = modulus
        self.last: int | None = None
        self.last_cycle = -1
        self.lost = 0

    def reset(self) -> None:
        """Accept the next value as a new start (after a fault reset)."""
        self.last = None

    def update(self, seq: int, cycle: int) -> FaultCode | None:
        last = self.last
        if last is None:
            self.last, self.last_cycle = seq, cycle
            return None
        d = (seq - last) % self.modulus
        if d == 0:
            return FaultCode.DUPLICATE if cycle == self.last_cycle else FaultCode.FROZEN
        if d > self.modulus // 2:
            return FaultCode.REORDERED
        self.lost += d - 1
        self.last, self.last_cycle = seq, cycle
        return None


class AgeCheck:
    """Age of the newest accepted frame in host cycles; stale beyond ``max_age_cycles``
    (0 disables). Before the first frame the age counts from the backend's start."""

    def __init__(self, max_age_cycles: int) -> None:
        self.max_age = max_age_cycles
        self.last_cycle = 0

    def fresh(self, cycle: int) -> None:
        self.last_cycle = cycle

    def stale(self, cycle: int) -> bool:
        return self.max_age > 0 and cycle - self.last_cycle > self.max_age
