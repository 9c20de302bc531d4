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

from bam_control.kinematics import jacobian_times, lever_arms, trig
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3, check_time
from bam_virtual_env.params import CoulombParams


class NonlinearCoulomb(VirtualEnvironment):
    """Time-varying Coulomb friction per joint, eq. (14), smooth sign, singular-J guard."""

    kind = "coulomb"

    def __init__(self, params: CoulombParams | None = None) -> None:
        self.params = params if params is not None else CoulombParams()
        p = self.params
        self._amp = [float(x) for x in p.amplitude]
        self._off = [float(x) for x in p.offset]
        self._omega = [2.0 * math.pi * float(x) for x in p.frequency_hz]
        self._phase = [float(x) for x in p.phase_rad]
        self._vscale = [float(x) for x in p.sign_velocity_scale]
        self._lmin2 = float(p.min_lever_arm_m) ** 2

    def coefficients(self, t: float) -> FloatArray:
        """Diagonal of C_ve(t) (N·m, N·m, N), never negative."""
        return np.array(self._coefficients(check_time(t)))

    def _coefficients(self, t: float) -> list[float]:
        return [
            max(o + a * math.sin(w * t + p0), 0.0)
            for o, a, w, p0 in zip(self._off, self._amp, self._omega, self._phase, strict=True)
        ]

    def joint_effort(self, t: float, qd: ArrayLike) -> FloatArray:
        """τ = Jᵀ f_ve = −C_ve(t) tanh(q̇ / v) (N·m, N·m, N), the right side of eq. (14)."""
        return np.array(self._joint_effort(check_time(t), as_vec3("qd", qd).tolist()))

    def _joint_effort(self, t: float, qd: Sequence[float]) -> list[float]:
        c = self._coefficients(t)
        return [-c[i] * math.tanh(qd[i] / self._vscale[i]) for i in range(3)]

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = J^{-T} τ = J diag(1/s²) τ (N, base frame); zero on axes whose lever arm s_i is
        below the minimum."""
        th, ph, r = q
        tau = self._joint_effort(t, qd)
        lmin2 = self._lmin2
        cs = trig(th, ph)
        k = [0.0, 0.0, 0.0]
        for i, s in enumerate(lever_arms(ph, r, cs)):
            s2 = s * s
            if s2 >= lmin2 and tau[i] != 0.0:
                k[i] = tau[i] / s2
        return jacobian_times(th, ph, r, k[0], k[1], k[2], cs)
