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

import numpy as np
from numpy.typing import ArrayLike

from bam_control.kinematics import jacobian
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3, check_time
from bam_virtual_env.params import CoulombParams


class NonlinearCoulomb(VirtualEnvironment):
    """Time-varying Coulomb friction per joint, eq. (14), smooth sign, singular-J guard."""

    kind = "coulomb"

    def __init__(self, params: CoulombParams | None = None) -> None:
        self.params = params if params is not None else CoulombParams()
        p = self.params
        self._amp = np.asarray(p.amplitude, dtype=float)
        self._off = np.asarray(p.offset, dtype=float)
        self._omega = 2.0 * np.pi * np.asarray(p.frequency_hz, dtype=float)
        self._phase = np.asarray(p.phase_rad, dtype=float)
        self._vscale = np.asarray(p.sign_velocity_scale, dtype=float)

    def coefficients(self, t: float) -> FloatArray:
        """Diagonal of C_ve(t) (N·m, N·m, N), never negative."""
        tf = check_time(t)
        c = self._off + self._amp * np.sin(self._omega * tf + self._phase)
        return np.maximum(c, 0.0)

    def joint_effort(self, t: float, qd: ArrayLike) -> FloatArray:
        """τ = Jᵀ f_ve = −C_ve(t) tanh(q̇ / v) (N·m, N·m, N), the right side of eq. (14)."""
        qdv = as_vec3("qd", qd)
        return -self.coefficients(t) * np.tanh(qdv / self._vscale)

    def force(self, t: float, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """f_ve = J^{-T} τ (N, base frame); zero on axes whose lever arm is below the minimum."""
        qv = as_vec3("q", q)
        tau = self.joint_effort(t, qd)
        jac = np.asarray(jacobian(qv), dtype=float)
        s2 = np.sum(jac * jac, axis=0)  # squared lever arms (m², m², 1)
        ok = s2 >= self.params.min_lever_arm_m**2
        scale = np.zeros(3)
        scale[ok] = tau[ok] / s2[ok]
        return jac @ scale
