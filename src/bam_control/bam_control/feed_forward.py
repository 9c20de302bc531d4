"""The arm's inertia as the controller estimates it, and the inertia feed-forward stage — no ROS.

Beyond the paper (Sec. 4.2: "the MR brakes are not effective for inertial compensation"; Sec. 5:
"a model based observer"): M̂(q) q̈ per joint from the parallel-axis inertias of the controller's
estimates and q̈ of a state-variable differentiator on the measured q̇. The inertia feed-forward,
the inertia band (:mod:`bam_control.band_modifiers`) and the free-mode gate
(:mod:`bam_control.release_policy`) read it. docs/CONTROLLER.md, "Inertia feed-forward".
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from bam_control.kernel import law
from bam_control.kinematics import Trig, joint_inertias_cos
from bam_control.params import ControllerParams

__all__ = [
    "InertiaEstimate",
    "differentiator_step",
    "inertia_efforts",
    "inertia_feed_forward",
    "inertia_feed_forward_joint",
]

Vec3 = tuple[float, float, float]


class InertiaEstimate:
    """M̂(q) q̈ per joint (N·m, N·m, N): q̈ of a critically damped state-variable differentiator
    per joint, x1'' = ω² (q̇ − x1) − 2ω x1' with ω = 2π·``derivative_filter_hz`` (x1' ≈ q̈ delayed
    by ≈ 2/ω), times the inertias of :func:`~bam_control.kinematics.joint_inertias` with
    ``schedule_yaw_inertia0_kgm2``, ``schedule_pitch_inertia0_kgm2``, ``schedule_mass_kg`` and
    ``mass_kg``. The first step after :meth:`reset` starts the filter at rest on q̇ (q̈ = 0)."""

    __slots__ = ("_estimates", "_filter", "_omega")

    def __init__(self, params: ControllerParams) -> None:
        self._filter: list[list[float]] | None = None
        """[[x1, x1'] per joint], None before the first step."""
        self.configure(params)

    def configure(self, params: ControllerParams) -> None:
        """Take the bandwidth and the inertia estimates of ``params``; the filter state stays."""
        self._omega = 2.0 * math.pi * params.derivative_filter_hz
        self._estimates = (
            params.schedule_yaw_inertia0_kgm2,
            params.schedule_pitch_inertia0_kgm2,
            params.schedule_mass_kg,
            params.mass_kg,
        )

    def reset(self) -> None:
        """Forget the filter state."""
        self._filter = None

    def update(self, dt: float, qd: Vec3, phi: float, r: float, cs: Trig) -> list[float]:
        """M̂(q) q̈ after one filter step on ``qd`` (rad/s, rad/s, m/s) over ``dt`` (s); ``cs``:
        the :func:`~bam_control.kinematics.trig` of q."""
        states = self._filter
        if states is None:
            states = self._filter = [[float(v), 0.0] for v in qd]
            s0, s1, s2 = states
        else:
            w = self._omega
            k1, k2 = w * w * dt, 2.0 * w * dt
            s0, s1, s2 = states  # written out per joint: this runs every 1 kHz step
            s0[0], s0[1] = differentiator_step(k1, k2, dt, s0[0], s0[1], qd[0])
            s1[0], s1[1] = differentiator_step(k1, k2, dt, s1[0], s1[1], qd[1])
            s2[0], s2[1] = differentiator_step(k1, k2, dt, s2[0], s2[1], qd[2])
        i0, i1, m, m_lin = self._estimates
        inertia = joint_inertias_cos(cs[2], r, i0, i1, m, m_lin)
        return [inertia[0] * s0[1], inertia[1] * s1[1], inertia[2] * s2[1]]


@law
def differentiator_step(
    k1: float, k2: float, dt: float, x: float, xd: float, qd: float
) -> tuple[float, float]:
    """One step of the state-variable differentiator of :class:`InertiaEstimate` on the joint
    velocity ``qd``: x' ← x' + k1 (q̇ − x) − k2 x', then x ← x + dt x' (k1 = ω² dt, k2 = 2ω dt,
    ``dt`` s); returns (x, x'), x' ≈ q̈ (rad/s², rad/s², m/s²)."""
    xd = xd + (k1 * (qd - x) - k2 * xd)
    return x + dt * xd, xd


@law
def inertia_efforts(qd: Sequence[float], inertia_qdd: Sequence[float]) -> Vec3:
    """The arm's inertia effort per joint, signed on the brake's side (N·m, N·m, N): +|M̂ q̈|
    while the joint decelerates (q̇·q̈ < 0: the brake must add it to the VE's force), −|M̂ q̈|
    while it accelerates (the user's push already holds it)."""
    m0, m1, m2 = inertia_qdd  # written out: this runs every 1 kHz step
    a0, a1, a2 = abs(m0), abs(m1), abs(m2)
    return (
        a0 if m0 * qd[0] < 0.0 else -a0,
        a1 if m1 * qd[1] < 0.0 else -a1,
        a2 if m2 * qd[2] < 0.0 else -a2,
    )


def inertia_feed_forward(
    feed_forward: Sequence[float], inertia_qdd: Sequence[float], gain: float
) -> list[float]:
    """τ_ff = τ_ve + g_I·M̂ q̈ per joint, resistance only: in τ_ve's direction and never beyond 0
    (a brake cannot push); 0 where τ_ve = 0. ``gain`` g_I: ``inertia_ff_gain`` (0 = (10))."""
    return [inertia_feed_forward_joint(feed_forward[j], inertia_qdd[j], gain) for j in range(3)]


@law
def inertia_feed_forward_joint(feed_forward: float, inertia_qdd: float, gain: float) -> float:
    """One joint of :func:`inertia_feed_forward`: τ_ve + g_I·M̂ q̈ if that keeps τ_ve's sign,
    else 0; 0 where τ_ve = 0 (N·m or N)."""
    f = feed_forward
    if f == 0.0:
        return 0.0
    a = f + gain * inertia_qdd
    return a if a * f > 0.0 else 0.0
