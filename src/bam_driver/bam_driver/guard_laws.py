"""The passivity guard's arithmetic as laws on plain numbers (no ROS import).

:class:`bam_driver.passivity_guard.PassivityGuard` and its :class:`~bam_driver.passivity_guard.
EnergyTank` (the module docstring there has the envelope and the tank) compute with these
functions, and the batch engine compiles the same ones (:mod:`bam_control.kernel`): the guard's
parameters as the tuple :data:`GuardLaw`, its state as :data:`GuardTuple`, one period
:func:`guard_filter`. The friction terms are :mod:`bam_control.friction`'s formulas on floats,
operation for operation (test/driver/test_driver_laws.py checks them bit for bit): the
compensator (2) Kc·F̂c·tanh(α ṙ/2) + B̂ ṙ, the certain dissipation F_low tanh(α|ṙ|/2)|ṙ| + B_low ṙ²,
the gravity hold (8) m g sin φ and the motor force beyond the hold. ``b if b < a else a`` stands
for min(a, b) and ``b if b > a else a`` for max(a, b).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from bam_control.friction import static_friction_assist
from bam_control.kernel import law

if TYPE_CHECKING:
    from bam_driver.passivity_guard import GuardParams, GuardState

__all__ = [
    "GuardLaw",
    "GuardTuple",
    "beyond_hold",
    "guard_envelope",
    "guard_filter",
    "guard_kernel_params",
    "guard_kernel_state",
    "guard_load_kernel_state",
    "tank_budget",
    "tank_dissipation",
    "tank_scale",
    "tank_update",
]

_ROUNDING_N = 1e-9
"""A command this close outside the envelope (N) is a rounding error of the same sum computed in
another order (the controller's F_comp against the guard's edge): clamped, not counted."""

GuardLaw = tuple[
    bool, float, float, float, float, float, float, float, float, float, float, float, float,
    float, float, float,
]  # fmt: skip
"""The parameters of :func:`guard_filter` (:func:`guard_kernel_params`): enabled, F̂c (N), B̂
(N·s/m), α (s/m), Kc_max, F̂s (N), K_s,max, v_s (m/s), F_band (N), m (kg), g (m/s²), Km (m),
F_low (N), B_low (N·s/m), tank max (J), tank low level (J)."""

GuardTuple = tuple[int, int, int, float, float, float, float, float, float, float]
"""A :class:`GuardState` as the tuple the laws step: cycles, clamped, tank_limited, tank level,
tank minimum, motor work, injected, net motor work, credited, withheld (counts, J)."""


@law
def beyond_hold(motor_force_n: float, hold_n: float) -> float:
    """F_m − clamp(F_m, min(0, h), max(0, h)) (N): the motor force beyond the gravity hold h
    (:func:`bam_control.friction.motor_force_beyond_hold` on floats)."""
    if hold_n >= 0.0:
        if motor_force_n > hold_n:
            return motor_force_n - hold_n
        return motor_force_n if motor_force_n < 0.0 else 0.0
    if motor_force_n < hold_n:
        return motor_force_n - hold_n
    return motor_force_n if motor_force_n > 0.0 else 0.0


@law
def tank_scale(level_j: float, low_j: float) -> float:
    """Factor in [0, 1] on the friction part of the envelope: 1 at or above the tank's low level
    (J), falling linearly to 0 when it is empty."""
    if level_j >= low_j:
        return 1.0
    x = level_j / low_j
    return x if x > 0.0 else 0.0


@law
def tank_dissipation(rdot_mps: float, f_low_n: float, b_low_nspm: float, alpha_spm: float) -> float:
    """The certain friction dissipation D (W) at ṙ (m/s): F_low tanh(α|ṙ|/2)|ṙ| + B_low ṙ²
    (:func:`bam_control.friction.friction_power` at (F_low, B_low))."""
    speed = abs(rdot_mps)
    return f_low_n * math.tanh(0.5 * alpha_spm * speed) * speed + b_low_nspm * rdot_mps * rdot_mps


@law
def tank_budget(level_j: float, dissipation_w: float, dt_s: float) -> float:
    """The most energy (J) the motor may put in beyond the hold over the next period: what the
    tank holds plus that period's certain dissipation, E + D·dt (≥ 0)."""
    return (level_j if level_j > 0.0 else 0.0) + dissipation_w * dt_s


@law
def tank_update(
    p: GuardLaw,
    s: GuardTuple,
    dt_s: float,
    motor_force_n: float,
    gravity_force_n: float,
    rdot_mps: float,
    floor: bool,
) -> GuardTuple:
    """The energy account of one period (:meth:`EnergyTank.update`): charged with the certain
    dissipation D, drained by the motor's power beyond the hold P = e(F_m)·ṙ (W);
    E ← min(E_max, E + (D − P)·dt), put back at 0 below it when ``floor``."""
    cycles, clamped, limited, level, level_min, work, injected, net, credited, withheld = s
    power = beyond_hold(motor_force_n, gravity_force_n) * rdot_mps
    dissipation = tank_dissipation(rdot_mps, p[12], p[13], p[3])
    work += motor_force_n * rdot_mps * dt_s
    net += power * dt_s
    if power > 0.0:
        injected += power * dt_s
    credited += dissipation * dt_s
    level = level + (dissipation - power) * dt_s
    if floor and level < 0.0:
        level = 0.0
    cap = p[14]
    level = level if level < cap else cap
    if level < level_min:
        level_min = level
    return cycles, clamped, limited, level, level_min, work, injected, net, credited, withheld


@law
def guard_envelope(
    p: GuardLaw, level_j: float, gravity_n: float, rdot_mps: float, push_n: float
) -> tuple[float, float]:
    """(lowest, highest) motor force along +r (N) allowed: the gravity hold plus the compensator
    (2) at Kc_max along the motion and the static-friction assist along the push, the friction
    part scaled by the tank (:func:`tank_scale`); 0 always inside."""
    s = (p[4] * p[1]) * math.tanh(0.5 * p[3] * rdot_mps) + p[2] * rdot_mps
    if p[5] > 0.0:
        s += static_friction_assist(rdot_mps, push_n, p[5], p[6], p[7], p[8])
    s *= tank_scale(level_j, p[15])
    lo = gravity_n + (s if s < 0.0 else 0.0)
    hi = gravity_n + (s if s > 0.0 else 0.0)
    return (lo if lo < 0.0 else 0.0, hi if hi > 0.0 else 0.0)


@law(inline=True)
def guard_filter(
    p: GuardLaw,
    s: GuardTuple,
    dt_s: float,
    motor_torque_nm: float,
    rdot_mps: float,
    phi_rad: float,
    push_n: float,
) -> tuple[GuardTuple, float]:
    """:meth:`PassivityGuard.filter` on floats: (the stepped state, the motor torque to apply
    N·m), the command clamped into :func:`guard_envelope` and capped at the tank's budget
    E + D·dt, the applied force accounted by :func:`tank_update`."""
    cycles, clamped, limited_n, level, level_min, work, injected, net, credited, withheld = s
    cycles += 1
    finite = (
        math.isfinite(motor_torque_nm)
        and math.isfinite(rdot_mps)
        and math.isfinite(phi_rad)
        and math.isfinite(push_n)
    )
    km = p[11]
    st = (cycles, clamped, limited_n, level, level_min, work, injected, net, credited, withheld)
    if not p[0]:
        if finite:
            fg = p[9] * p[10] * math.sin(phi_rad)
            st = tank_update(p, st, dt_s, motor_torque_nm / km, fg, rdot_mps, False)
        return st, motor_torque_nm
    if not finite:
        clamped += 1
        st = (cycles, clamped, limited_n, level, level_min, work, injected, net, credited, withheld)
        return st, 0.0
    asked = force = motor_torque_nm / km
    fg = p[9] * p[10] * math.sin(phi_rad)
    lo, hi = guard_envelope(p, level, fg, rdot_mps, push_n)
    limited = False
    if force < lo or force > hi:
        # A command at the edge, computed by the controller in another order, can be out by a
        # rounding error: put back on the edge, not counted as a clamp.
        if force < lo - _ROUNDING_N or force > hi + _ROUNDING_N:
            clamped += 1
            if tank_scale(level, p[15]) < 1.0:
                limited_n += 1
                limited = True
        force = lo if force < lo else hi
    # The tank's cap, before the energy leaves: P·dt ≤ E + D·dt at the ṙ it accounts.
    excess = beyond_hold(force, fg)
    energy = excess * rdot_mps * dt_s
    if energy > 0.0:
        budget = tank_budget(level, tank_dissipation(rdot_mps, p[12], p[13], p[3]), dt_s)
        if energy > budget:
            force -= excess * (1.0 - budget / energy)
            if not limited:
                clamped += 1
                limited_n += 1
                limited = True
    if limited:
        held = (asked - force) * rdot_mps * dt_s
        if held > 0.0:
            withheld += held
    st = (cycles, clamped, limited_n, level, level_min, work, injected, net, credited, withheld)
    st = tank_update(p, st, dt_s, force, fg, rdot_mps, True)
    return st, force * km


def guard_kernel_params(params: GuardParams) -> GuardLaw:
    """``params`` as the :data:`GuardLaw` tuple of :func:`guard_filter`."""
    p = params
    return (
        bool(p.enabled),
        float(p.fc_hat_n),
        float(p.b_hat_nspm),
        float(p.alpha_spm),
        float(p.kc_max),
        float(p.fs_hat_n),
        float(p.static_gain_max),
        float(p.static_speed_mps),
        float(p.static_band_n),
        float(p.mass_kg),
        float(p.gravity_mps2),
        float(p.km_m),
        float(p.f_low_n),
        float(p.dissipation_b_fraction * p.b_hat_nspm),
        float(p.tank_max_j),
        float(p.tank_low_j),
    )


def guard_kernel_state(state: GuardState) -> GuardTuple:
    """``state`` as the :data:`GuardTuple` the laws step."""
    s = state
    return (
        s.cycles,
        s.clamped,
        s.tank_limited,
        s.tank_level_j,
        s.tank_min_j,
        s.motor_work_j,
        s.injected_j,
        s.net_motor_j,
        s.credited_j,
        s.withheld_j,
    )


def guard_load_kernel_state(state: GuardState, t: GuardTuple) -> None:
    """Write the stepped tuple ``t`` back into ``state`` (in place)."""
    (
        state.cycles,
        state.clamped,
        state.tank_limited,
        state.tank_level_j,
        state.tank_min_j,
        state.motor_work_j,
        state.injected_j,
        state.net_motor_j,
        state.credited_j,
        state.withheld_j,
    ) = (int(t[0]), int(t[1]), int(t[2]), *(float(x) for x in t[3:]))
