"""The paper's force-tracking law, (10)/(11) with the free mode of Sec. 3.2, per joint — no ROS.

Per joint, with τ_ve = (Jᵀ f_ve)_i the feed-forward, τ_u = (Jᵀ A f_u)_i the user's effort and
e = τ_ve + τ_u the force error (docs/ARCHITECTURE.md's sign convention: f_u is the force of the
hand on the grip, so the paper's Jᵀ(f_ve − A f_u) is τ_ve + τ_u here)::

    u   = τ_ve + Kp e + I + S                                   (10), (11.b)
    I  ← I + Kp Ki e dt                                         ∫Kp·Ki·e dζ
    S  ← S + Kis e_s dt,  e_s = 0 inside the band, τ_ve − u outside it      (11.a)
    free when u·τ_u ≥ threshold: u = 0, I = S = 0                             (Sec. 3.2)

The states are the integrators' *contributions* I and S (N·m, N·m, N), the band is read signed
on s = u·sign(τ_ve), and the integration is conditional and sign-consistent (I·S ≥ 0):
docs/CONTROLLER.md, "The paper's law". :func:`track` is one joint's update with any band;
:func:`step` is the law over the three joints with the paper's band and free mode, which the
controller with :meth:`~bam_control.params.ControllerParams.paper` parameters is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from bam_control.kernel import law

__all__ = [
    "Band",
    "ForceTrackingOutput",
    "ForceTrackingState",
    "JointGains",
    "add_unwinding",
    "paper_band",
    "step",
    "track",
]

Vec3 = tuple[float, float, float]


class JointGains(NamedTuple):
    """One joint's gains of (10)/(11) as the law uses them."""

    kp: float
    """Kp of (10) (dimensionless)."""
    kp_ki: float
    """Kp·Ki, the gain of the integral contribution I (1/s)."""
    kis: float
    """Kis of (11.b) (1/s)."""
    eta: float
    """η of (11.a) (dimensionless)."""


Gains = tuple[JointGains, JointGains, JointGains]
"""Yaw, pitch, linear."""


Band = tuple[float, float]
"""(lower, upper) edge of the band (11.a) on s = u·sign(τ_ve) (N·m or N)."""


@law
def paper_band(magnitude: float, eta: float) -> Band:
    """The band (11.a) on s = u·sign(τ_ve): (η|τ_ve|, (1+η)|τ_ve|); ``magnitude`` |τ_ve|."""
    lower = eta * magnitude
    return lower, magnitude + lower


@law
def add_unwinding(target: float, other: float, inc: float) -> tuple[float, float]:
    """(target, other) after adding ``inc`` to ``target`` (I or S), unwinding ``other`` (S or I)
    first while it has the opposite sign: the two integrators of a joint keep I·S ≥ 0, so
    |I| + |S| = |I + S| stays bounded while u (which depends on I + S only) is unchanged."""
    if other * inc < 0.0:
        if abs(inc) <= abs(other):
            return target, other + inc
        inc += other
        other = 0.0
    return target + inc, other


@law
def track(
    u: float,
    feed_forward: float,
    error: float,
    integral: float,
    saturation: float,
    kp_ki: float,
    kis: float,
    lower: float,
    upper: float,
    dt: float,
) -> Vec3:
    """One engaged joint's step of (11), returning (u applied, I, S) (N·m or N).

    ``u``, the unsaturated (11.b) output, is saturated to the band [``lower``, ``upper``] on
    s = u·sign(τ_ve) (0 when s ≤ 0: a brake cannot push); then I += Kp·Ki·e·dt (conditional:
    this increment alone never takes u across an edge) and, outside the band,
    S += min(1, Kis·dt)·(τ_ve − u) (11.a). With τ_ve = 0 the band is {0}. ``dt`` (s)."""
    inc_i = kp_ki * error * dt
    f = feed_forward
    if f != 0.0:
        sgn = 1.0 if f > 0.0 else -1.0
        s = u * sgn  # projection on the feed-forward direction
        if s <= 0.0:
            u_app = 0.0
        elif s < lower:
            u_app = sgn * lower
        elif s > upper:
            u_app = sgn * upper
        else:
            u_app = u
        inside = lower <= s <= upper
        d = inc_i * sgn
        if d > 0.0:
            room = upper - s
            if room <= 0.0:
                inc_i = 0.0
            elif d > room:
                inc_i = sgn * room
        elif d < 0.0:
            room = s - lower
            if room <= 0.0:
                inc_i = 0.0
            elif -d > room:
                inc_i = -sgn * room
    else:  # the band is {0}: the Ki term may only bring u back to 0
        u_app = 0.0
        inside = u == 0.0
        if inc_i * u >= 0.0:
            inc_i = 0.0
        elif abs(inc_i) > abs(u):
            inc_i = -u
    if inc_i != 0.0:
        integral, saturation = add_unwinding(integral, saturation, inc_i)
    if not inside:
        g = kis * dt  # at most 1: no overshoot past τ_ve for a coarse dt
        inc_s = (g if g < 1.0 else 1.0) * (f - u)
        saturation, integral = add_unwinding(saturation, integral, inc_s)
    return u_app, integral, saturation  # a plain tuple: 3 per 1 kHz step (bench)


@dataclass(frozen=True, slots=True)
class ForceTrackingState:
    """The integrator contributions of (11.b) per joint (yaw, pitch, linear)."""

    integral: Vec3 = (0.0, 0.0, 0.0)
    """I = ∫Kp·Ki·e dζ (N·m, N·m, N)."""
    saturation: Vec3 = (0.0, 0.0, 0.0)
    """S = ∫Kis·e_s dζ (N·m, N·m, N)."""


class ForceTrackingOutput(NamedTuple):
    """One :func:`step` of the paper's law."""

    u: Vec3
    """Applied joint effort after free mode and the band (N·m, N·m, N)."""
    u_raw: Vec3
    """Unsaturated (11.b) output (the free-mode test's u)."""
    free: tuple[bool, bool, bool]
    """Free mode per joint (Sec. 3.2)."""


def step(
    state: ForceTrackingState,
    feed_forward: Vec3,
    user: Vec3,
    gains: Gains,
    dt: float,
    free_threshold: float = 0.0,
) -> tuple[ForceTrackingState, ForceTrackingOutput]:
    """(10)/(11) and the free mode of Sec. 3.2 over the three joints, one period ``dt`` (s).

    ``feed_forward``: τ_ve = Jᵀ f_ve; ``user``: τ_u = Jᵀ A f_u (N·m, N·m, N); a joint is free when
    u·τ_u ≥ ``free_threshold`` (Sec. 3.2: 0)."""
    integral, saturation = list(state.integral), list(state.saturation)
    u_app, u_raw, free = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [False, False, False]
    for j in range(3):
        kp, kp_ki, kis, eta = gains[j]
        f, e = feed_forward[j], feed_forward[j] + user[j]
        u = f + kp * e + integral[j] + saturation[j]
        u_raw[j] = u
        if u * user[j] >= free_threshold:
            free[j], integral[j], saturation[j] = True, 0.0, 0.0
            continue
        lower, upper = paper_band(abs(f), eta)
        u_app[j], integral[j], saturation[j] = track(
            u, f, e, integral[j], saturation[j], kp_ki, kis, lower, upper, dt
        )
    new = ForceTrackingState(_vec3(integral), _vec3(saturation))
    return new, ForceTrackingOutput(_vec3(u_app), _vec3(u_raw), (free[0], free[1], free[2]))


def _vec3(x: list[float]) -> Vec3:
    return x[0], x[1], x[2]
