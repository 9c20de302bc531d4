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

from bam_control.kernel import law
from bam_control.kinematics import _a, forward
from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3
from bam_virtual_env.params import WallParams

WALL_SHAPES = ("plane", "box", "cylinder")
"""The shape codes of :data:`WallLaw` (its first entry is the index here)."""

WallLaw = tuple[
    int, float, float, float, float, float, float, float, float, float, float, float, float,
    float, float, float, float, float, float, float, float, float,
]  # fmt: skip
"""The parameters of :func:`wall_force`: shape code (:data:`WALL_SHAPES`), plane point (3, m)
and unit normal (3), box min (3, m) and max (3, m), cylinder point (3, m) and unit axis (3),
cylinder radius (m), stiffness k (N/m), force cap (N)."""


@law
def wall_distance_normal(
    w: WallLaw, px: float, py: float, pz: float
) -> tuple[float, float, float, float]:
    """(d, n) at grip position p (m, base): signed distance d (m, < 0 inside the wall) and the unit
    direction n back into free space (module docstring). Dot products are summed from 0.0 left to
    right, norms are √(x·x)."""
    shape = w[0]
    if shape == 0:
        n0, n1, n2 = w[4], w[5], w[6]
        d = 0.0 + (px - w[1]) * n0 + (py - w[2]) * n1 + (pz - w[3]) * n2
        return d, n0, n1, n2
    if shape == 1:
        lo0, lo1, lo2, hi0, hi1, hi2 = w[7], w[8], w[9], w[10], w[11], w[12]
        # clip(p, lo, hi) = min(max(p, lo), hi), per axis
        c0 = lo0 if px < lo0 else px
        c0 = hi0 if c0 > hi0 else c0
        c1 = lo1 if py < lo1 else py
        c1 = hi1 if c1 > hi1 else c1
        c2 = lo2 if pz < lo2 else pz
        c2 = hi2 if c2 > hi2 else c2
        e0, e1, e2 = c0 - px, c1 - py, c2 - pz
        gap = math.sqrt(0.0 + e0 * e0 + e1 * e1 + e2 * e2)
        if gap > 0.0:
            return -gap, e0 / gap, e1 / gap, e2 / gap
        b0, b1, b2 = px - lo0, py - lo1, pz - lo2
        a0, a1, a2 = hi0 - px, hi1 - py, hi2 - pz
        # the nearest face: the first of the smallest gaps, the lower faces on a tie
        i_lo = 0
        b_min = b0
        if b1 < b_min:
            i_lo, b_min = 1, b1
        if b2 < b_min:
            i_lo, b_min = 2, b2
        i_hi = 0
        a_min = a0
        if a1 < a_min:
            i_hi, a_min = 1, a1
        if a2 < a_min:
            i_hi, a_min = 2, a2
        if b_min <= a_min:
            return (
                b_min,
                1.0 if i_lo == 0 else 0.0,
                1.0 if i_lo == 1 else 0.0,
                1.0 if i_lo == 2 else 0.0,
            )
        return (
            a_min,
            -1.0 if i_hi == 0 else 0.0,
            -1.0 if i_hi == 1 else 0.0,
            -1.0 if i_hi == 2 else 0.0,
        )
    r0, r1, r2 = px - w[13], py - w[14], pz - w[15]
    a0, a1, a2 = w[16], w[17], w[18]
    along = 0.0 + r0 * a0 + r1 * a1 + r2 * a2
    rho0, rho1, rho2 = r0 - along * a0, r1 - along * a1, r2 - along * a2
    dist = math.sqrt(0.0 + rho0 * rho0 + rho1 * rho1 + rho2 * rho2)
    d = w[19] - dist
    if dist == 0.0:
        return d, 0.0, 0.0, 0.0  # on the axis: deep in free space (d = R > 0), no force
    return d, -rho0 / dist, -rho1 / dist, -rho2 / dist


@law
def wall_force(
    w: WallLaw, th: float, ph: float, r: float, qd0: float, qd1: float, qd2: float
) -> tuple[float, float, float]:
    """f_ve = min(−k d, cap) n while penetrating (d < 0) and not moving out (ṗ·n ≤ 0), else 0
    (N, base), at the grip position p = A (r, 0, 0) and velocity ṗ = J q̇."""
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    px, py, pz = _a(ct, st, cp, sp, r, 0.0, 0.0)
    d, n0, n1, n2 = wall_distance_normal(w, px, py, pz)
    if not d < 0.0:
        return 0.0, 0.0, 0.0
    vx, vy, vz = _a(ct, st, cp, sp, qd2, r * cp * qd0, r * qd1)
    vn = vx * n0 + vy * n1 + vz * n2
    if vn > 0.0 or not math.isfinite(vn):
        return 0.0, 0.0, 0.0
    push = -w[20] * d
    cap = w[21]
    magnitude = cap if cap < push else push  # min(push, cap)
    return magnitude * n0, magnitude * n1, magnitude * n2


class Wall(VirtualEnvironment):
    """Penalty wall (plane, box or cylinder limit) that only resists motion into it (N, base)."""

    kind = "wall"

    def __init__(self, params: WallParams | None = None) -> None:
        self.params = params if params is not None else WallParams()
        p = self.params
        n = np.asarray(p.normal, dtype=float)
        self._n = n / np.linalg.norm(n)
        a = np.asarray(p.cylinder_axis, dtype=float)
        axis = a / np.linalg.norm(a)
        self.law_params: WallLaw = (
            WALL_SHAPES.index(p.shape),
            *(float(x) for x in p.point_m),
            *self._n.tolist(),
            *(float(x) for x in p.box_min_m),
            *(float(x) for x in p.box_max_m),
            *(float(x) for x in p.cylinder_point_m),
            *axis.tolist(),
            float(p.cylinder_radius_m),
            float(p.stiffness_n_per_m),
            float(p.max_force_n),
        )
        """The parameters of :func:`wall_force` (:data:`WallLaw`)."""

    @property
    def normal(self) -> FloatArray:
        """Unit outward normal n of the plane (base frame; the plane's parameter)."""
        return self._n.copy()

    def distance_and_normal(self, p: ArrayLike) -> tuple[float, FloatArray]:
        """(d, n) at grip position p (m, base): signed distance (m, < 0 inside the wall) and the
        unit direction back into free space (module docstring)."""
        px, py, pz = as_vec3("p", p).tolist()
        d, n0, n1, n2 = wall_distance_normal(self.law_params, px, py, pz)
        return d, np.array([n0, n1, n2])

    def signed_distance(self, q: ArrayLike) -> float:
        """d(p(q)) in m; negative when p is inside the wall."""
        return self.distance_and_normal(forward(as_vec3("q", q)))[0]

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve = min(−k d, cap) n while penetrating and not moving out, else 0 (N, base)."""
        return wall_force(self.law_params, q[0], q[1], q[2], qd[0], qd[1], qd[2])
