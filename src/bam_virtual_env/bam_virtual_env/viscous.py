"""Viscous field, paper eq. (13), rendered as Cartesian viscosity (§4.1: 44 N·s/m).

The paper prints f_ve = −B_ve q̇ but states the damping in Cartesian units and evaluates it "when
transformed into Cartesian space and projected onto a single axis", so the velocity used is the
Cartesian one, ṗ = J(q) q̇ (m/s):

    f_ve = −E diag(b) Eᵀ ṗ        (N, ``bam_base``)

with b = ``damping_ns_per_m`` and E the orthonormal frame in which B_ve is diagonal:
E = [e_θ | e_φ | e_r] (frame ``"joint"``, from A(q) = [e_r | e_θ | e_φ]) or E = I (``"base"``).
"Viscous on the pitch axis" is b = (0, 44, 0) in the joint frame: damping only along e_φ, so
f_ve = −44 (e_φ·ṗ) e_φ = −44 r φ̇ e_φ. E diag(b) Eᵀ is positive semi-definite for b ≥ 0, so
f_ve · ṗ = −Σ b_i (e_i·ṗ)² ≤ 0. The joint frame has no singularity (A(q) is defined everywhere).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from bam_control.kernel import law
from bam_control.kinematics import _a, attitude
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3
from bam_virtual_env.params import ViscousParams


@law
def viscous_force(
    joint: bool,
    b0: float,
    b1: float,
    b2: float,
    th: float,
    ph: float,
    r: float,
    qd0: float,
    qd1: float,
    qd2: float,
) -> tuple[float, float, float]:
    """f_ve = −B_ve J(q) q̇ (N, base frame), eq. (13), with b = (b0, b1, b2) (N·s/m) along
    (e_θ, e_φ, e_r) (``joint``) or the base axes. Joint frame: ṗ has the components s ⊙ q̇ on
    (e_θ, e_φ, e_r) (lever arms s = (r cos φ, r, 1)), so f_ve = A (−b_r ṙ, −b_θ s_θ θ̇, −b_φ s_φ φ̇);
    base frame: f_ve = −diag(b) J q̇."""
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    if joint:
        s_yaw = r * cp
        return _a(ct, st, cp, sp, -b2 * qd2, -b0 * (s_yaw * qd0), -b1 * (r * qd1))
    vx, vy, vz = _a(ct, st, cp, sp, qd2, r * cp * qd0, r * qd1)
    return -b0 * vx, -b1 * vy, -b2 * vz


# Columns of A(q) = [e_r | e_θ | e_φ] reordered to joint order [e_θ | e_φ | e_r].
_JOINT_ORDER = (1, 2, 0)


class ViscousField(VirtualEnvironment):
    """f_ve = −B_ve ṗ (eq. 13) with B_ve diagonal in N·s/m along the joint or base directions."""

    kind = "viscous"

    def __init__(self, params: ViscousParams | None = None) -> None:
        self.params = params if params is not None else ViscousParams()
        self._b = np.asarray(self.params.damping_ns_per_m, dtype=float)
        b0, b1, b2 = (float(x) for x in self.params.damping_ns_per_m)
        self.law_params: tuple[bool, float, float, float] = (
            self.params.frame == "joint",
            b0,
            b1,
            b2,
        )
        """The parameters of :func:`viscous_force`: joint frame?, b (N·s/m)."""

    def damping_matrix(self, q: ArrayLike) -> FloatArray:
        """B_ve (N·s/m, 3×3, ``bam_base``) at configuration q: E diag(b) Eᵀ."""
        qv = as_vec3("q", q)
        if self.params.frame == "base":
            return np.diag(self._b)
        e = np.asarray(attitude(qv), dtype=float)[:, _JOINT_ORDER]
        return (e * self._b) @ e.T

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = −B_ve J(q) q̇ (N, base frame), eq. (13): :func:`viscous_force`."""
        j, b0, b1, b2 = self.law_params
        return viscous_force(j, b0, b1, b2, q[0], q[1], q[2], qd[0], qd[1], qd[2])
