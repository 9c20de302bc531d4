"""Compensation of the MR brakes' magnetic hysteresis on the brake command (no ROS import).

Paper Sec. 3: "MR brakes do not have a pure linear relationship between input current and output
torque. They exhibit hysteresis". The driver's torque → current table is measured on a rising
current sweep (docs/REAL_DEVICE.md "Brake table"), so it is right while the command rises; once
the command turns and falls, the brake's magnetization lags the current by the hysteresis and the
torque stays up — a backlash of a few N·m at the joint that the force loop must wind through with
its integrator before the torque follows again.

The backlash (play) operator of half-width w, y ← clip(y, x − w, x + w), is inverted exactly by
x = y_d + w·d with d = +1 while the desired output y_d rises and −1 while it falls. Here y_d is
the brake torque b (N·m at the brake shaft, table units) the controller wants, and the command
sent to the table is::

    c = clip(b + w·d, 0, limit)   for b > 0;   c = 0 for b = 0 (a released brake stays released)

d turns only when b has moved by more than ε = ``TURN_FRACTION``·w from its last extreme (the
largest b since d turned to +1, or the smallest since it turned to −1), so noise on b cannot
toggle it (each toggle would step c by 2w). A brake's torque is a capacity: whatever c is, it only
resists the motion, so the compensation cannot make the device active.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bam_control.kernel import law

__all__ = ["TURN_FRACTION", "InversePlay", "inverse_play"]

TURN_FRACTION = 0.25
"""ε / w: how far b must move back from its last extreme before the direction d turns."""


@dataclass(slots=True)
class InversePlay:
    """Inverse play of half-width ``width_nm`` (N·m at the brake shaft, ≥ 0; 0 = no
    compensation) with the command clamped to [0, ``limit_nm``] (module docstring). Starts rising
    (d = +1)."""

    width_nm: float
    limit_nm: float = math.inf
    direction: float = field(default=1.0, init=False)
    """d: +1 while the desired torque rises, −1 while it falls."""
    extreme_nm: float = field(default=0.0, init=False)
    """The largest desired torque since d turned to +1, or the smallest since it turned to −1."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.width_nm) and self.width_nm >= 0.0):
            raise ValueError(f"inverse play: width_nm must be finite and >= 0, got {self.width_nm}")
        if not self.limit_nm > 0.0:
            raise ValueError(f"inverse play: limit_nm must be > 0, got {self.limit_nm}")

    def __call__(self, desired_nm: float) -> float:
        """The command (N·m, in [0, limit]) for the desired brake torque ``desired_nm`` (≥ 0)."""
        self.direction, self.extreme_nm, c = inverse_play(
            self.width_nm, self.limit_nm, self.direction, self.extreme_nm, desired_nm
        )
        return c


@law
def inverse_play(
    width_nm: float, limit_nm: float, direction: float, extreme_nm: float, desired_nm: float
) -> tuple[float, float, float]:
    """One call of :class:`InversePlay` on its state (d, extreme N·m): (d, extreme, command N·m
    in [0, limit]) for the desired brake torque ``desired_nm`` (≥ 0, N·m)."""
    w, b = width_nm, desired_nm
    if w > 0.0:
        eps = TURN_FRACTION * w
        if direction > 0.0:
            if b > extreme_nm:
                extreme_nm = b
            elif b < extreme_nm - eps:
                direction, extreme_nm = -1.0, b
        elif b < extreme_nm:
            extreme_nm = b
        elif b > extreme_nm + eps:
            direction, extreme_nm = 1.0, b
    if b <= 0.0:
        return direction, extreme_nm, 0.0
    c = b + w * direction
    return direction, extreme_nm, 0.0 if c < 0.0 else (limit_nm if c > limit_nm else c)
