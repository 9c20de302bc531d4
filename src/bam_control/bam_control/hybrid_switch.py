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
from typing import NamedTuple

__all__ = ["HybridCommand", "hybrid_switch", "hybrid_switch_fast"]


class HybridCommand(NamedTuple):
    """Result of (9): motor torque (N·m, signed, + drives r outward), brake torque (N·m, ≥ 0)."""

    motor_nm: float
    brake_nm: float
    motor_mode: bool


def hybrid_switch_fast(
    f_comp_n: float,
    f_r_n: float,
    delta_n2: float,
    km_m: float,
    kb_m: float,
    motor_limit_nm: float = math.inf,
    brake_limit_nm: float = math.inf,
) -> tuple[float, float, bool]:
    """Eq. (9) on plain floats: (motor N·m, brake N·m, motor_mode). Motor torque Km·F_comp clamped
    to ±motor_limit_nm; brake torque Kb·|F_comp| clamped to brake_limit_nm. Km, Kb in N·m per N
    (= pulley radius, m)."""
    if f_comp_n * f_r_n >= delta_n2:
        tau = km_m * f_comp_n
        if tau > motor_limit_nm:
            tau = motor_limit_nm
        elif tau < -motor_limit_nm:
            tau = -motor_limit_nm
        return tau, 0.0, True
    tau_b = kb_m * abs(f_comp_n)
    if tau_b > brake_limit_nm:
        tau_b = brake_limit_nm
    return 0.0, tau_b, False


def hybrid_switch(
    f_comp_n: float,
    f_r_n: float,
    delta_n2: float,
    km_m: float,
    kb_m: float,
    motor_limit_nm: float = math.inf,
    brake_limit_nm: float = math.inf,
) -> HybridCommand:
    """Eq. (9): choose motor (F_comp·F_r ≥ δ) or brake (F_comp·F_r < δ) for the linear axis.

    ``f_comp_n``: F_comp (N) of (8)/(12); ``f_r_n``: user force along r (N); ``delta_n2``: effort
    bound δ (N², ≥ 0); ``km_m``/``kb_m``: gearings (N·m per N, > 0); limits in N·m (> 0)."""
    for name, v in (
        ("f_comp_n", f_comp_n),
        ("f_r_n", f_r_n),
        ("delta_n2", delta_n2),
        ("km_m", km_m),
        ("kb_m", kb_m),
    ):
        if not math.isfinite(v):
            raise ValueError(f"hybrid_switch: {name} must be finite, got {v}")
    if delta_n2 < 0.0:
        raise ValueError(f"hybrid_switch: delta_n2 must be >= 0 N², got {delta_n2}")
    if km_m <= 0.0 or kb_m <= 0.0:
        raise ValueError(f"hybrid_switch: gearings must be > 0, got km={km_m}, kb={kb_m}")
    if not (motor_limit_nm > 0.0 and brake_limit_nm > 0.0):
        raise ValueError("hybrid_switch: torque limits must be > 0 N·m")
    return HybridCommand(
        *hybrid_switch_fast(f_comp_n, f_r_n, delta_n2, km_m, kb_m, motor_limit_nm, brake_limit_nm)
    )
