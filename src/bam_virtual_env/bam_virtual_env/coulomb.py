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

    def _coefficients(self, t: float) -> tuple[float, float, float]:
        # written out per axis (1 kHz path); ``0.0 if c < 0.0 else c`` is max(c, 0.0), bit for bit
        o0, o1, o2 = self._off
        a0, a1, a2 = self._amp
        w0, w1, w2 = self._omega
        p0, p1, p2 = self._phase
        c0 = o0 + a0 * math.sin(w0 * t + p0)
        c1 = o1 + a1 * math.sin(w1 * t + p1)
        c2 = o2 + a2 * math.sin(w2 * t + p2)
        return (0.0 if c0 < 0.0 else c0, 0.0 if c1 < 0.0 else c1, 0.0 if c2 < 0.0 else c2)

    def joint_effort(self, t: float, qd: ArrayLike) -> FloatArray:
        """τ = Jᵀ f_ve = −C_ve(t) tanh(q̇ / v) (N·m, N·m, N), the right side of eq. (14)."""
        return np.array(self._joint_effort(check_time(t), as_vec3("qd", qd).tolist()))

    def _joint_effort(self, t: float, qd: Sequence[float]) -> tuple[float, float, float]:
        c0, c1, c2 = self._coefficients(t)
        v0, v1, v2 = self._vscale
        tanh = math.tanh
        return (-c0 * tanh(qd[0] / v0), -c1 * tanh(qd[1] / v1), -c2 * tanh(qd[2] / v2))

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = J^{-T} τ = J diag(1/s²) τ (N, base frame); zero on axes whose lever arm s_i is
        below the minimum."""
        th, ph, r = q
        t0, t1, t2 = self._joint_effort(t, qd)
        lmin2 = self._lmin2
        cs = trig(th, ph)
        s0, s1, s2 = lever_arms(ph, r, cs)
        # k_i = τ_i / s_i², 0 where the lever arm is below the minimum (or τ_i = 0)
        sq0, sq1, sq2 = s0 * s0, s1 * s1, s2 * s2
        k0 = t0 / sq0 if sq0 >= lmin2 and t0 != 0.0 else 0.0
        k1 = t1 / sq1 if sq1 >= lmin2 and t1 != 0.0 else 0.0
        k2 = t2 / sq2 if sq2 >= lmin2 and t2 != 0.0 else 0.0
        return jacobian_times(th, ph, r, k0, k1, k2, cs)
