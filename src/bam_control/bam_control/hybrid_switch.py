"""Hybrid motor / MR-brake switch of the linear axis (paper eq. 9) — no ROS import.

Given the compensation force F_comp (N, along +e_r, eq. 8/12) and the user's force along the axis
F_r (N, the F/T sensor's x component), the motor aids the motion when the user pushes the same way
with enough effort, otherwise the brake renders |F_comp|::

    τ_m = Km F_comp,  τ_b = 0             if F_comp F_r ≥ δ       (9.a, motor mode)
    τ_m = 0,          τ_b = Kb |F_comp|   if F_comp F_r < δ       (9.b, braked mode)

δ (N²) defaults to braked mode when the sensor only reads noise (paper: δ = 3). The brake torque is
a magnitude (a brake can only resist motion, docs/ARCHITECTURE.md "Actuators"), hence |F_comp|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bam_control.kernel import law

__all__ = ["HybridSwitch", "hybrid_switch"]


@dataclass(frozen=True, slots=True)
class HybridSwitch:
    """Eq. (9) with its constants, checked once: effort bound δ (N², ≥ 0), gearings Km, Kb (N·m
    per N = pulley radius, m, > 0), motor and brake torque limits (N·m, > 0). Calling it with
    F_comp (N) of (8)/(12) and the user's force F_r (N) along r, both finite, gives
    (motor N·m, brake N·m, motor_mode): Km·F_comp clamped to ±motor_limit_nm when
    F_comp·F_r ≥ δ, else Kb·|F_comp| clamped to brake_limit_nm."""

    delta_n2: float
    km_m: float
    kb_m: float
    motor_limit_nm: float = math.inf
    brake_limit_nm: float = math.inf

    def __post_init__(self) -> None:
        for name in ("delta_n2", "km_m", "kb_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"hybrid switch: {name} must be finite, got {getattr(self, name)}")
        if self.delta_n2 < 0.0:
            raise ValueError(f"hybrid switch: delta_n2 must be >= 0 N², got {self.delta_n2}")
        if self.km_m <= 0.0 or self.kb_m <= 0.0:
            raise ValueError(
                f"hybrid switch: gearings must be > 0, got km={self.km_m}, kb={self.kb_m}"
            )
        if not (self.motor_limit_nm > 0.0 and self.brake_limit_nm > 0.0):
            raise ValueError("hybrid switch: torque limits must be > 0 N·m")

    def __call__(self, f_comp_n: float, f_r_n: float) -> tuple[float, float, bool]:
        """(motor N·m, signed, + drives r outward; brake N·m, ≥ 0; motor_mode) of (9)."""
        return hybrid_switch(
            f_comp_n,
            f_r_n,
            self.delta_n2,
            self.km_m,
            self.kb_m,
            self.motor_limit_nm,
            self.brake_limit_nm,
        )


@law
def hybrid_switch(
    f_comp_n: float,
    f_r_n: float,
    delta_n2: float,
    km_m: float,
    kb_m: float,
    motor_limit_nm: float,
    brake_limit_nm: float,
) -> tuple[float, float, bool]:
    """(9) on plain floats: (motor N·m, brake N·m, motor_mode) for F_comp (N) and F_r (N) with
    δ (N²), the gearings Km, Kb (m) and the torque limits (N·m) (:class:`HybridSwitch`)."""
    if f_comp_n * f_r_n >= delta_n2:
        tau = km_m * f_comp_n
        lim = motor_limit_nm
        return (lim if tau > lim else -lim if tau < -lim else tau), 0.0, True
    tau_b = kb_m * abs(f_comp_n)
    return 0.0, (tau_b if tau_b < brake_limit_nm else brake_limit_nm), False
