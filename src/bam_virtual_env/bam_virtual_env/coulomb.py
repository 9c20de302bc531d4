"""Non-linear Coulomb friction field, paper eq. (14): Jᵀ f_ve = −C_ve(t) sign(q̇).

Joint efforts (yaw N·m, pitch N·m, linear N):

    τ_i(t) = −c_i(t) · tanh(q̇_i / v_i),   c_i(t) = offset_i + amplitude_i sin(2π f_i t + φ0_i)

tanh with a small velocity scale v_i replaces sign() so the force is continuous at q̇_i = 0.
The Cartesian force is f_ve = J^{-T} τ. J(q) = [r cos φ e_θ | r e_φ | e_r] has orthogonal columns
(ARCHITECTURE.md), so JᵀJ = diag(s_i²) with lever arms s = (r cos φ, r, 1) and

    f_ve = J diag(1/s_i²) τ = Σ_i (τ_i / s_i) ê_i

(ê_i the unit joint directions). Singular J: where s_i < ``min_lever_arm_m`` (r → 0, or φ → ±90°
for yaw) axis i renders **zero** force instead of a huge or NaN one; the other axes are unaffected.
Dissipative: f_ve · ṗ = Σ_i τ_i q̇_i over the rendered axes = −Σ c_i tanh(q̇_i/v_i) q̇_i ≤ 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from bam_control.kernel import law
from bam_control.kinematics import _a
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3, check_time
from bam_virtual_env.params import CoulombParams

CoulombLaw = tuple[
    float, float, float, float, float, float, float, float, float,
    float, float, float, float, float, float, float,
]  # fmt: skip
"""The parameters of :func:`coulomb_force`: offsets (3), amplitudes (3), angular frequencies
(3, rad/s), phases (3, rad), sign velocity scales (3) and the squared minimum lever arm (m²)."""


@law
def coulomb_coefficients(p: CoulombLaw, t: float) -> tuple[float, float, float]:
    """Diagonal of C_ve(t) of eq. (14): c_i = max(0, offset_i + amplitude_i sin(ω_i t + φ0_i))
    (N·m, N·m, N); ``0.0 if c < 0.0 else c`` is max(c, 0.0), bit for bit."""
    c0 = p[0] + p[3] * math.sin(p[6] * t + p[9])
    c1 = p[1] + p[4] * math.sin(p[7] * t + p[10])
    c2 = p[2] + p[5] * math.sin(p[8] * t + p[11])
    return (0.0 if c0 < 0.0 else c0, 0.0 if c1 < 0.0 else c1, 0.0 if c2 < 0.0 else c2)


@law
def coulomb_joint_effort(
    p: CoulombLaw, t: float, qd0: float, qd1: float, qd2: float
) -> tuple[float, float, float]:
    """τ = Jᵀ f_ve = −C_ve(t) tanh(q̇ / v) (N·m, N·m, N), the right side of eq. (14)."""
    c0, c1, c2 = coulomb_coefficients(p, t)
    tanh = math.tanh
    return (-c0 * tanh(qd0 / p[12]), -c1 * tanh(qd1 / p[13]), -c2 * tanh(qd2 / p[14]))


@law
def coulomb_force(
    p: CoulombLaw, t: float, th: float, ph: float, r: float, qd0: float, qd1: float, qd2: float
) -> tuple[float, float, float]:
    """f_ve = J^{-T} τ = J diag(1/s²) τ (N, base frame), eq. (14); zero on axes whose lever arm
    s_i (s = (r cos φ, r, 1)) is below the minimum (or where τ_i = 0)."""
    t0, t1, t2 = coulomb_joint_effort(p, t, qd0, qd1, qd2)
    lmin2 = p[15]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    s0 = r * cp
    sq0, sq1, sq2 = s0 * s0, r * r, 1.0 * 1.0
    k0 = t0 / sq0 if sq0 >= lmin2 and t0 != 0.0 else 0.0
    k1 = t1 / sq1 if sq1 >= lmin2 and t1 != 0.0 else 0.0
    k2 = t2 / sq2 if sq2 >= lmin2 and t2 != 0.0 else 0.0
    return _a(ct, st, cp, sp, k2, r * cp * k0, r * k1)


class NonlinearCoulomb(VirtualEnvironment):
    """Time-varying Coulomb friction per joint, eq. (14), smooth sign, singular-J guard."""

    kind = "coulomb"

    def __init__(self, params: CoulombParams | None = None) -> None:
        self.params = params if params is not None else CoulombParams()
        p = self.params
        self.law_params: CoulombLaw = (
            *(float(x) for x in p.offset),
            *(float(x) for x in p.amplitude),
            *(2.0 * math.pi * float(x) for x in p.frequency_hz),
            *(float(x) for x in p.phase_rad),
            *(float(x) for x in p.sign_velocity_scale),
            float(p.min_lever_arm_m) ** 2,
        )  # type: ignore[assignment]
        """The parameters of :func:`coulomb_force` (:data:`CoulombLaw`)."""

    def coefficients(self, t: float) -> FloatArray:
        """Diagonal of C_ve(t) (N·m, N·m, N), never negative."""
        return np.array(coulomb_coefficients(self.law_params, check_time(t)))

    def joint_effort(self, t: float, qd: ArrayLike) -> FloatArray:
        """τ = Jᵀ f_ve = −C_ve(t) tanh(q̇ / v) (N·m, N·m, N), the right side of eq. (14)."""
        q0, q1, q2 = as_vec3("qd", qd).tolist()
        return np.array(coulomb_joint_effort(self.law_params, check_time(t), q0, q1, q2))

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = J^{-T} τ = J diag(1/s²) τ (N, base frame); zero on axes whose lever arm s_i is
        below the minimum."""
        return coulomb_force(self.law_params, t, q[0], q[1], q[2], qd[0], qd[1], qd[2])
