"""Basic brake-rendered wall (dissipative only; a richer wall comes later).

A plane through point p0 (m) with unit normal n pointing out of the wall into free space. With the
signed distance d = (p − p0)·n (m, negative inside) and stiffness k (N/m):

    f_ve = −k · d · n   if d < 0 and ṗ·n ≤ 0 (moving in, or holding),   else 0

capped at ``max_force_n``. The force pushes out of the wall but only while the hand does not move
out: brakes can resist motion into the wall, they cannot push the hand back out. Hence
f_ve · ṗ = −k d (n·ṗ) ≤ 0 always (zero when holding).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bam_control.kinematics import forward, jacobian
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3, check_time
from bam_virtual_env.params import WallParams


class Wall(VirtualEnvironment):
    """Penalty wall that only resists motion into the plane (N, base frame)."""

    kind = "wall"

    def __init__(self, params: WallParams | None = None) -> None:
        self.params = params if params is not None else WallParams()
        self._p0 = np.asarray(self.params.point_m, dtype=float)
        n = np.asarray(self.params.normal, dtype=float)
        self._n = n / np.linalg.norm(n)

    @property
    def normal(self) -> FloatArray:
        """Unit outward normal n (base frame)."""
        return self._n.copy()

    def signed_distance(self, q: ArrayLike) -> float:
        """d = (p(q) − p0)·n in m; negative when p is inside the wall."""
        p = np.asarray(forward(as_vec3("q", q)), dtype=float)
        return float((p - self._p0) @ self._n)

    def force(self, t: float, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """f_ve = −k d n while penetrating and not moving out, else 0 (N, base frame)."""
        check_time(t)
        qv = as_vec3("q", q)
        qdv = as_vec3("qd", qd)
        d = self.signed_distance(qv)
        if d >= 0.0:
            return np.zeros(3)
        vn = float((np.asarray(jacobian(qv), dtype=float) @ qdv) @ self._n)
        if vn > 0.0:
            return np.zeros(3)
        magnitude = min(-self.params.stiffness_n_per_m * d, self.params.max_force_n)
        return magnitude * self._n
