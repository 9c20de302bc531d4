"""Brake-rendered wall and workspace limits: plane, box or cylinder (dissipative only).

Each shape defines, for a grip position p (m, ``bam_base``), a signed distance d(p) (m, negative
inside the wall) and a unit direction n(p) back into free space:

    plane     d = (p − p0)·n̂                                   n = n̂ (outward normal)
    box       free space [lo, hi]; inside: d = min_i min(p_i − lo_i, hi_i − p_i), n = the normal
              of the nearest face (pointing inwards); outside: c = clamp(p, lo, hi),
              d = −|c − p|, n = (c − p)/|c − p|
    cylinder  free space |ρ| ≤ R with ρ = (p − c) − ((p − c)·â) â; d = R − |ρ|, n = −ρ/|ρ|

With stiffness k (N/m):

    f_ve = min(−k d, max_force_n) · n   if d < 0 and ṗ·n ≤ 0 (moving in, or holding),   else 0

The force pushes back into free space but only while the hand does not move out: brakes can
resist motion into the wall, they cannot push the hand back out. Hence f_ve · ṗ = |f_ve| (n·ṗ)
≤ 0 always (zero when holding). Releasing a hand held at rest by the brakes is the controller's
job (``release_rule`` of bam_control.params); the VE only says which force to resist with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from bam_control.kinematics import forward, grip_position, jacobian_times
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3
from bam_virtual_env.params import WallParams


class Wall(VirtualEnvironment):
    """Penalty wall (plane, box or cylinder limit) that only resists motion into it (N, base)."""

    kind = "wall"

    def __init__(self, params: WallParams | None = None) -> None:
        self.params = params if params is not None else WallParams()
        p = self.params
        self._p0 = np.asarray(p.point_m, dtype=float)
        n = np.asarray(p.normal, dtype=float)
        self._n = n / np.linalg.norm(n)
        self._lo = np.asarray(p.box_min_m, dtype=float)
        self._hi = np.asarray(p.box_max_m, dtype=float)
        self._c = np.asarray(p.cylinder_point_m, dtype=float)
        a = np.asarray(p.cylinder_axis, dtype=float)
        self._a = a / np.linalg.norm(a)
        self._shape = p.shape

    @property
    def normal(self) -> FloatArray:
        """Unit outward normal n of the plane (base frame; the plane's parameter)."""
        return self._n.copy()

    def distance_and_normal(self, p: ArrayLike) -> tuple[float, FloatArray]:
        """(d, n) at grip position p (m, base): signed distance (m, < 0 inside the wall) and the
        unit direction back into free space (module docstring)."""
        pv = as_vec3("p", p)
        if self._shape == "plane":
            return float((pv - self._p0) @ self._n), self._n.copy()
        if self._shape == "box":
            c = np.clip(pv, self._lo, self._hi)
            delta = c - pv
            gap = float(np.linalg.norm(delta))
            if gap > 0.0:
                return -gap, delta / gap
            below = pv - self._lo
            above = self._hi - pv
            i_lo, i_hi = int(np.argmin(below)), int(np.argmin(above))
            n = np.zeros(3)
            if below[i_lo] <= above[i_hi]:
                n[i_lo] = 1.0
                return float(below[i_lo]), n
            n[i_hi] = -1.0
            return float(above[i_hi]), n
        rel = pv - self._c
        rho = rel - (rel @ self._a) * self._a
        dist = float(np.linalg.norm(rho))
        d = self.params.cylinder_radius_m - dist
        if dist == 0.0:
            return d, np.zeros(3)  # on the axis: deep in free space (d = R > 0), no force
        return d, -rho / dist

    def signed_distance(self, q: ArrayLike) -> float:
        """d(p(q)) in m; negative when p is inside the wall."""
        return self.distance_and_normal(forward(as_vec3("q", q)))[0]

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = min(−k d, cap) n while penetrating and not moving out, else 0 (N, base)."""
        th, ph, r = q
        d, n = self.distance_and_normal(np.array(grip_position(th, ph, r)))
        if not d < 0.0:
            return 0.0, 0.0, 0.0
        vx, vy, vz = jacobian_times(th, ph, r, qd[0], qd[1], qd[2])
        vn = float(vx * n[0] + vy * n[1] + vz * n[2])
        if vn > 0.0 or not math.isfinite(vn):
            return 0.0, 0.0, 0.0
        magnitude = min(-self.params.stiffness_n_per_m * d, self.params.max_force_n)
        return magnitude * float(n[0]), magnitude * float(n[1]), magnitude * float(n[2])
