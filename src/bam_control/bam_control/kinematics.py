"""Spherical kinematics of the BAM (no ROS import).

Conventions are fixed by ``docs/ARCHITECTURE.md`` ("Coordinates"): q = (θ yaw [rad], φ pitch [rad],
r linear [m]); base frame x forward, y left, z up; θ about z, φ elevation above the x-y plane::

    p(q) = r · e_r
    e_r  = (cos φ cos θ, cos φ sin θ, sin φ)
    e_θ  = (−sin θ, cos θ, 0)
    e_φ  = (−sin φ cos θ, −sin φ sin θ, cos φ)
    J(q) = [ r cos φ · e_θ | r · e_φ | e_r ]        (ṗ = J q̇)
    A(q) = [ e_r | e_θ | e_φ ]                      (F/T sensor frame → base)

The paper's control law (10)/(11.b) uses Jᵀ f_ve and Jᵀ A f_u. Because the columns of J are the
columns of A scaled by (r cos φ, r, 1) (and permuted), Jᵀ A is the sparse matrix::

    Jᵀ A = [[0, r cos φ, 0],
            [0, 0,       r],
            [1, 0,       0]]

so the user's joint efforts need no trigonometry beyond cos φ. The ``*_fast`` functions below take
and return plain Python floats: a numpy 3×3 product costs several µs, the float version ~0.3 µs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "attitude",
    "forward",
    "jacobian",
    "jt_a_times_fast",
    "jt_times_fast",
    "unit_vectors",
]


def _q3(q: ArrayLike) -> tuple[float, float, float]:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"q must have 3 elements (yaw rad, pitch rad, linear m), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"q must be finite, got {arr.tolist()}")
    return float(arr[0]), float(arr[1]), float(arr[2])


def unit_vectors(q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                        NDArray[np.float64]]:
    """The spherical unit vectors (e_r, e_θ, e_φ) in ``bam_base`` at q (ARCHITECTURE.md; the
    columns of the paper's attitude matrix A in (10)). Dimensionless."""
    th, ph, _ = _q3(q)
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    e_r = np.array([cp * ct, cp * st, sp])
    e_th = np.array([-st, ct, 0.0])
    e_ph = np.array([-sp * ct, -sp * st, cp])
    return e_r, e_th, e_ph


def forward(q: ArrayLike) -> NDArray[np.float64]:
    """Grip position p(q) = r · e_r in ``bam_base`` (m) — the forward kinematics behind J in
    (10)."""
    th, ph, r = _q3(q)
    cp = math.cos(ph)
    return np.array([r * cp * math.cos(th), r * cp * math.sin(th), r * math.sin(ph)])


def jacobian(q: ArrayLike) -> NDArray[np.float64]:
    """J(q) = ∂p/∂q = [r cos φ · e_θ | r · e_φ | e_r] (3×3; columns in m/rad, m/rad, 1), the
    Jacobian of the paper's (10); τ = Jᵀ f maps a base-frame force (N) to joint efforts
    (N·m, N·m, N)."""
    th, ph, r = _q3(q)
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    return np.array(
        [
            [-r * cp * st, -r * sp * ct, cp * ct],
            [r * cp * ct, -r * sp * st, cp * st],
            [0.0, r * cp, sp],
        ]
    )


def attitude(q: ArrayLike) -> NDArray[np.float64]:
    """Attitude matrix A(q) = [e_r | e_θ | e_φ] of (10): rotates a vector from the F/T sensor frame
    ``bam_ft_sensor`` (x along the arm, y azimuthal, z elevation) into ``bam_base``. Orthonormal,
    det +1. Dimensionless."""
    th, ph, _ = _q3(q)
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    return np.array(
        [
            [cp * ct, -st, -sp * ct],
            [cp * st, ct, -sp * st],
            [sp, 0.0, cp],
        ]
    )


def jt_times_fast(
    theta: float, phi: float, r: float, fx: float, fy: float, fz: float
) -> tuple[float, float, float]:
    """Jᵀ f for a base-frame force f = (fx, fy, fz) (N) without building J — the feed-forward
    term Jᵀ f_ve of (10)/(11.b). Returns joint efforts (N·m yaw, N·m pitch, N linear).

    Jᵀ f = (r cos φ (e_θ·f), r (e_φ·f), e_r·f). Plain floats in, plain floats out."""
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    horiz = ct * fx + st * fy  # component of f along the horizontal projection of e_r
    return (
        r * cp * (ct * fy - st * fx),
        r * (cp * fz - sp * horiz),
        cp * horiz + sp * fz,
    )


def jt_a_times_fast(phi: float, r: float, f_sensor: Sequence[float]) -> tuple[float, float, float]:
    """Jᵀ A f_u for a sensor-frame force f_u (N) — the user's joint efforts in (10)/(11.b) and in
    the free-mode test of Sec. 3.2. Jᵀ A = [[0, r cos φ, 0], [0, 0, r], [1, 0, 0]], so the result is
    (r cos φ · f_y, r · f_z, f_x) in (N·m, N·m, N)."""
    fx, fy, fz = f_sensor
    return (r * math.cos(phi) * fy, r * fz, fx)
