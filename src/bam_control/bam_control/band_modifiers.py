"""Stages that move the band (11.a) or the gains of (10)/(11) with the arm's state — no ROS.

Beyond the paper: the inertia band (Sec. 4.2) and the gain schedule by the parallel-axis
inertia ratio (Sec. 5). docs/CONTROLLER.md, "Inertia band" and "Gain schedule".
"""

from __future__ import annotations

from bam_control.force_tracking import Band, JointGains
from bam_control.kernel import law
from bam_control.kinematics import joint_inertias
from bam_control.params import ControllerParams

__all__ = ["GainSchedule", "gain_table", "inertia_band", "schedule_ratio", "scheduled_gains"]

Vec3 = tuple[float, float, float]
Gains = tuple[JointGains, JointGains, JointGains]


def gain_table(params: ControllerParams) -> Gains:
    """Table III as the law uses it: (Kp, Kp·Ki, Kis, η) per joint."""
    kp, ki, kis, eta = params.kp, params.ki, params.kis, params.eta
    return (
        JointGains(kp[0], kp[0] * ki[0], kis[0], eta[0]),
        JointGains(kp[1], kp[1] * ki[1], kis[1], eta[1]),
        JointGains(kp[2], kp[2] * ki[2], kis[2], eta[2]),
    )


@law
def inertia_band(magnitude: float, eta: float, widen: float) -> Band:
    """The band (11.a) (η|τ_ve|, (1+η)|τ_ve|) of :func:`~bam_control.force_tracking.paper_band`
    widened by ``widen`` w = g·(signed inertia effort) (g: ``inertia_band_gain``, the effort of
    :func:`bam_control.feed_forward.inertia_efforts`; N·m or N): decelerating (w > 0) the upper
    edge becomes (1+η)(|τ_ve| + w), accelerating (w < 0) the lower edge η·max(0, |τ_ve| + w).
    ``magnitude``: |τ_ve|."""
    lower = eta * magnitude
    upper = magnitude + lower
    if widen > 0.0:
        upper += (1.0 + eta) * widen
    elif widen < 0.0:
        lower = eta * (magnitude + widen) if magnitude + widen > 0.0 else 0.0
    return lower, upper


class GainSchedule:
    """Kp, Kp·Ki and Kis of the revolute joints by the inertia ratio ρ_i(q) = clamp(I_i(q_ref) /
    I_i(q), ``schedule_ratio_min``, ``schedule_ratio_max``), q_ref: φ = 0, r =
    ``schedule_ref_radius_m``, the inertias of :func:`~bam_control.kinematics.joint_inertias`
    with the controller's estimates; Kp → ρ Kp, Kp·Ki → ρ Kp·Ki, Kis → max(1, ρ) Kis, η kept.
    The linear joint's ρ is 1 (its mass is isotropic)."""

    __slots__ = ("_clamp", "_estimates", "_reference", "_table")

    def __init__(self, params: ControllerParams, table: Gains) -> None:
        self._table = table
        self._estimates = (
            params.schedule_yaw_inertia0_kgm2,
            params.schedule_pitch_inertia0_kgm2,
            params.schedule_mass_kg,
            params.schedule_mass_kg,
        )
        self._reference = joint_inertias(0.0, params.schedule_ref_radius_m, *self._estimates)
        self._clamp = (params.schedule_ratio_min, params.schedule_ratio_max)

    def ratio(self, phi: float, r: float) -> Vec3:
        """ρ(q) per joint (dimensionless; linear: 1)."""
        ref_y, ref_p, _ = self._reference
        i_y, i_p, _ = joint_inertias(phi, r, *self._estimates)
        lo, hi = self._clamp
        return schedule_ratio(ref_y, ref_p, i_y, i_p, lo, hi)

    def gains_at(self, phi: float, r: float) -> Gains:
        """The scheduled gains at φ (rad), r (m)."""
        rho = self.ratio(phi, r)
        g0, g1, g2 = (
            JointGains(*scheduled_gains(g.kp, g.kp_ki, g.kis, rho[i]), g.eta)
            for i, g in enumerate(self._table)
        )
        return g0, g1, g2


@law
def schedule_ratio(
    ref_yaw: float, ref_pitch: float, yaw: float, pitch: float, lo: float, hi: float
) -> Vec3:
    """ρ per joint: clamp(I_ref / I(q), lo, hi) for yaw and pitch from their inertias (kg·m²) at
    q_ref and at q; linear 1 (:class:`GainSchedule`). ``min(max(x, lo), hi)`` written out."""
    x = ref_yaw / yaw
    x = lo if lo > x else x
    x = hi if hi < x else x
    y = ref_pitch / pitch
    y = lo if lo > y else y
    y = hi if hi < y else y
    return x, y, 1.0


@law
def scheduled_gains(kp: float, kp_ki: float, kis: float, rho: float) -> Vec3:
    """One joint's scheduled (Kp, Kp·Ki, Kis) at ratio ρ: (ρ Kp, ρ Kp·Ki, max(1, ρ) Kis)."""
    return kp * rho, kp_ki * rho, kis * (rho if rho > 1.0 else 1.0)
