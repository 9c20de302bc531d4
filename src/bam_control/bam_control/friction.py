"""Linear-axis friction model, compensator and gravity term (paper Sec. 2.2-2.3, 3.3) — no ROS.

Every function accepts a float (fast path for the 1 kHz controller: ``math``) or a numpy array
(identification, plots: ``numpy``) and returns the same kind.

Sign convention (docs/ARCHITECTURE.md): forces are along +e_r (outward). F̂_f(ṙ) has the sign of ṙ:
it is the friction the user must overcome, so the compensation that *aids* the motion is +F̂_tot.

The sigmoid of (1) is written with tanh: 2/(1 + e^(−αṙ)) − 1 = tanh(αṙ/2) exactly, which cannot
overflow for large |αṙ| (the exp form overflows for αṙ < −709).
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from bam_control.kernel import law

__all__ = [
    "compensation_force",
    "compensator",
    "friction_model",
    "friction_power",
    "gravity_compensation",
    "linear_axis_total",
    "motor_force_beyond_hold",
    "sigmoid_coulomb",
    "static_friction_assist",
]

X = TypeVar("X", float, np.ndarray)


def sigmoid_coulomb(rdot_mps: X, fc_hat_n: float, alpha_spm: float) -> X:
    """Sigmoid Coulomb term of (1)/(2): F̂ = F̂c (2/(1 + e^(−α ṙ)) − 1) = F̂c tanh(α ṙ / 2) (N).

    ``rdot_mps``: linear velocity ṙ (m/s); ``fc_hat_n``: F̂c (N); ``alpha_spm``: α (s/m)."""
    tanh = math.tanh if type(rdot_mps) is float or not isinstance(rdot_mps, np.ndarray) else np.tanh
    return fc_hat_n * tanh(0.5 * alpha_spm * rdot_mps)


def friction_model(rdot_mps: X, fc_hat_n: float, b_hat_nspm: float, alpha_spm: float) -> X:
    """Friction model (1): F̂_f = F̂c (2/(1 + e^(−α ṙ)) − 1) + B̂ ṙ (N).

    ``b_hat_nspm``: viscous coefficient B̂ (N·s/m)."""
    return sigmoid_coulomb(rdot_mps, fc_hat_n, alpha_spm) + b_hat_nspm * rdot_mps


def friction_power(rdot_mps: X, fc_hat_n: float, b_hat_nspm: float, alpha_spm: float) -> X:
    """Power (W, ≥ 0) dissipated by friction of model (1) at ṙ: F̂_f(ṙ)·ṙ = F̂c tanh(α|ṙ|/2)|ṙ|
    + B̂ ṙ² — the right-hand side of the energy balance (5). With the 95 % lower bound F̂c − 2σ of
    (6) it is the dissipation that is certain (the driver's energy tank)."""
    speed = abs(rdot_mps)
    return sigmoid_coulomb(speed, fc_hat_n, alpha_spm) * speed + b_hat_nspm * rdot_mps * rdot_mps


def compensator(rdot_mps: X, fc_hat_n: float, b_hat_nspm: float, alpha_spm: float, kc: float) -> X:
    """Friction compensator (2): F̂_tot = Kc F̂ + B̂ ṙ (N), Kc the passivity-bounded gain of (6)
    (dimensionless) applied to the Coulomb sigmoid only (a sigmoid of magnitude Kc·F̂c)."""
    return sigmoid_coulomb(rdot_mps, kc * fc_hat_n, alpha_spm) + b_hat_nspm * rdot_mps


@law
def static_friction_assist(
    rdot_mps: float,
    push_n: float,
    fs_hat_n: float,
    gain: float,
    speed_mps: float,
    band_n: float,
) -> float:
    """Static-friction (breakaway) compensation at rest, beyond the paper (N along +e_r).

    Model (1) has no friction at ṙ = 0, so the compensator (2) gives nothing while the carriage
    sticks at a reversal, and the user has to push up to the breakaway force F_s before it moves.
    This term lends the motor to that push, in its direction, by at most K_s·F̂s:

        F_st = K_s F̂s · clamp(F_r / F_band, −1, 1) · max(0, 1 − |ṙ| / v_s)

    ``push_n`` F_r: the user's force along +e_r (N, the F/T's x); ``fs_hat_n`` F̂s: the breakaway
    force identified at the reversals of the friction trial
    (:func:`bam_control.identification.identify_breakaway`, N; 0 = off, the paper); ``gain``
    K_s: at most the bound 1 − 2σ_s/F̂s, (6) read for the breakaway force with σ_s its spread;
    ``speed_mps`` v_s: the term fades out linearly by this speed (m/s); ``band_n`` F_band: the
    push that gets the whole of it (N).

    Passive: at rest the motor does no work (P = F·ṙ = 0). It can move the carriage only
    together with a user who pushes the same way, since K_s·F̂s stays below the breakaway force
    (with 95 % confidence); once the carriage slides faster than v_s the term is gone, and the
    power it puts in below v_s is at most K_s·F̂s·v_s. The driver's guard allows exactly this
    envelope (:class:`bam_driver.passivity_guard.PassivityGuard`) and its energy tank accounts the
    work."""
    if fs_hat_n <= 0.0 or gain <= 0.0:
        return 0.0
    fade = 1.0 - abs(rdot_mps) / speed_mps
    if fade <= 0.0:
        return 0.0
    x = push_n / band_n
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return gain * fs_hat_n * x * fade


def gravity_compensation(phi_rad: X, mass_kg: float, gravity_mps2: float) -> X:
    """Gravity term of (8)/(12) as a force along +e_r (N): m g sin φ.

    The paper prints m·g·r·sin φ, which is the gravity *torque* about the pitch axis (a moment, N·m,
    handled there by the spring mechanism). Along the linear joint the carriage of mass m feels the
    component of its weight −m g ẑ on e_r, i.e. −m g (ẑ·e_r) = −m g sin φ, independent of r; holding
    it therefore needs +m g sin φ (N). ``phi_rad``: pitch φ (rad) above the horizontal."""
    sin = math.sin if type(phi_rad) is float or not isinstance(phi_rad, np.ndarray) else np.sin
    return mass_kg * gravity_mps2 * sin(phi_rad)


def motor_force_beyond_hold(motor_force_n: X, hold_n: X) -> X:
    """The part of a motor force F_m (N along +e_r) beyond the gravity hold it provides (N).

    ``hold_n`` h = m g sin φ, the hold (8) (:func:`gravity_compensation`). A motor force between
    0 and h holds (part of) the carriage's weight: its work is an exchange with the potential
    energy of the carriage, as a counterweight's would be. Only what lies outside that band is
    the motor's own, non-conservative push (friction compensation along the motion, the
    static-friction assist, anything a faulty controller adds):

        F_m − clamp(F_m, min(0, h), max(0, h))

    Gravity's own work is not in it: with the motor off (F_m = 0) the result is 0 however the
    carriage slides, which ``F_m − h`` (the weight's work charged to the motor whenever the
    brake, not the motor, held the carriage) was not. The driver's energy tank and the passivity
    audit both account the motor with this one definition."""
    if isinstance(motor_force_n, np.ndarray) or isinstance(hold_n, np.ndarray):
        return motor_force_n - np.clip(
            motor_force_n, np.minimum(hold_n, 0.0), np.maximum(hold_n, 0.0)
        )
    if hold_n >= 0.0:
        if motor_force_n > hold_n:
            return motor_force_n - hold_n
        return motor_force_n if motor_force_n < 0.0 else 0.0
    if motor_force_n < hold_n:
        return motor_force_n - hold_n
    return motor_force_n if motor_force_n > 0.0 else 0.0


def linear_axis_total(
    rdot_mps: X,
    phi_rad: X,
    u_r_n: X,
    fc_hat_n: float,
    b_hat_nspm: float,
    alpha_spm: float,
    kc: float,
    mass_kg: float,
    gravity_mps2: float,
) -> X:
    """Final linear-axis command (12): F_comp = F̂_tot(ṙ) + m g sin φ + u_r (N along +e_r).

    The total compensation (8) — the compensator (2) plus the gravity hold
    (:func:`gravity_compensation`) — is this with u_r = 0; u_r is the linear row of the
    interaction controller (11.b) (N). With plain floats this is :func:`compensation_force`."""
    if type(rdot_mps) is float and type(phi_rad) is float and not isinstance(u_r_n, np.ndarray):
        return compensation_force(
            rdot_mps, phi_rad, u_r_n, fc_hat_n, b_hat_nspm, alpha_spm, kc, mass_kg, gravity_mps2
        )
    return (
        compensator(rdot_mps, fc_hat_n, b_hat_nspm, alpha_spm, kc)
        + gravity_compensation(phi_rad, mass_kg, gravity_mps2)
        + u_r_n
    )


@law
def compensation_force(
    rdot_mps: float,
    phi_rad: float,
    u_r_n: float,
    fc_hat_n: float,
    b_hat_nspm: float,
    alpha_spm: float,
    kc: float,
    mass_kg: float,
    gravity_mps2: float,
) -> float:
    """(12) on plain floats, the controller's 1 kHz law: F_comp = Kc F̂c tanh(α ṙ / 2) + B̂ ṙ
    + m g sin φ + u_r (N along +e_r), the same operations as :func:`compensator` +
    :func:`gravity_compensation` + u_r (``rdot_mps`` m/s, ``phi_rad`` rad, ``u_r_n`` N)."""
    return (
        (kc * fc_hat_n) * math.tanh(0.5 * alpha_spm * rdot_mps)
        + b_hat_nspm * rdot_mps
        + mass_kg * gravity_mps2 * math.sin(phi_rad)
        + u_r_n
    )
