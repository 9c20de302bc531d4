"""Spherical kinematics of the BAM (no ROS import): the Jacobian J and attitude matrix A of (10).

Conventions are fixed by ``docs/ARCHITECTURE.md`` ("Coordinates"): q = (θ yaw [rad], φ pitch [rad],
r linear [m]); base frame x forward, y left, z up; θ about z, φ elevation above the x-y plane::

    p(q) = r · e_r
    e_r  = (cos φ cos θ, cos φ sin θ, sin φ)
    e_θ  = (−sin θ, cos θ, 0)
    e_φ  = (−sin φ cos θ, −sin φ sin θ, cos φ)
    J(q) = [ r cos φ · e_θ | r · e_φ | e_r ]        (ṗ = J q̇)
    A(q) = [ e_r | e_θ | e_φ ]                      (F/T sensor frame → base)

The columns of J are the columns of A scaled by the lever arms s = (r cos φ, r, 1) and permuted,
so Jᵀ A is the sparse matrix [[0, r cos φ, 0], [0, 0, r], [1, 0, 0]] and the user's joint efforts
need no trigonometry beyond cos φ.

**One function per product.** A f and Aᵀ f are written once, on scalar components; J k, Jᵀ f,
Jᵀ A f and p(q) are built from them and the lever arms s = (r cos φ, r, 1) (J = A · [columns
scaled by s, permuted]). Given plain floats they compute with :mod:`math` (the 1 kHz path: a
fraction of a µs, where a numpy 3×3 product costs several µs); given numpy arrays of samples they
compute elementwise with numpy (analysis of a whole trace). A caller that evaluates several
products at one configuration passes its trigonometry :func:`trig` once as ``cs`` (the simulated
plant, sensors and operator at 1 kHz); the result is the same as without it. Every other module
— controller, guard, simulated plant and sensors, VEs, batch simulation, analysis — calls these.
The 3×3 matrices :func:`jacobian` and :func:`attitude` are built from the same products (their
columns are the images of the unit vectors), so there is no second copy of the formulas.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.kernel import law

__all__ = [
    "attitude",
    "attitude_t_times",
    "attitude_times",
    "forward",
    "grip_position",
    "jacobian",
    "jacobian_times",
    "joint_inertias",
    "joint_inertias_cos",
    "jt_a_times",
    "jt_a_times_cos",
    "jt_times",
    "jt_times_trig",
    "lever_arms",
    "trig",
    "unit_vectors",
]

X = TypeVar("X", float, NDArray[np.float64])
Vec3 = tuple[Any, Any, Any]
Trig = tuple[Any, Any, Any, Any]
"""(cos θ, sin θ, cos φ, sin φ) of a configuration, :func:`trig`."""


_cos, _sin = math.cos, math.sin


def trig(theta: Any, phi: Any) -> Trig:
    """(cos θ, sin θ, cos φ, sin φ): :mod:`math` for plain numbers (the 1 kHz path), numpy when an
    angle is an array of samples. Only the angles go through a library function; the other
    arguments enter by arithmetic, which broadcasts either way. The products below take it as
    ``cs`` when the caller has it already (same result as without)."""
    if type(theta) is float and type(phi) is float:
        return _cos(theta), _sin(theta), _cos(phi), _sin(phi)
    if isinstance(theta, np.ndarray) or isinstance(phi, np.ndarray):
        return np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    return _cos(theta), _sin(theta), _cos(phi), _sin(phi)


def _cos_of(phi: Any) -> Any:
    """cos φ with :mod:`math` for a number, numpy for an array (the callers take cos φ from
    their ``cs`` or, for a float, from :mod:`math` first, without this call)."""
    if type(phi) is float or not isinstance(phi, np.ndarray):
        return _cos(phi)
    return np.cos(phi)


def _q3(q: ArrayLike) -> tuple[float, float, float]:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"q must have 3 elements (yaw rad, pitch rad, linear m), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"q must be finite, got {arr.tolist()}")
    return float(arr[0]), float(arr[1]), float(arr[2])


@law
def _a(ct: Any, st: Any, cp: Any, sp: Any, fx: Any, fy: Any, fz: Any) -> Vec3:
    """A f = fx e_r + fy e_θ + fz e_φ from the trigonometry of q (the one formula of A)."""
    return (
        cp * ct * fx - st * fy - sp * ct * fz,
        cp * st * fx + ct * fy - sp * st * fz,
        sp * fx + cp * fz,
    )


@law
def _at(ct: Any, st: Any, cp: Any, sp: Any, fx: Any, fy: Any, fz: Any) -> Vec3:
    """Aᵀ f = (e_r·f, e_θ·f, e_φ·f) from the trigonometry of q (the one formula of Aᵀ)."""
    return (
        cp * ct * fx + cp * st * fy + sp * fz,
        -st * fx + ct * fy,
        -sp * ct * fx - sp * st * fy + cp * fz,
    )


def attitude_times(
    theta: X, phi: X, fx: X | float, fy: X | float, fz: X | float, cs: Trig | None = None
) -> Vec3:
    """A(q) f = fx e_r + fy e_θ + fz e_φ: a vector from the F/T sensor frame ``bam_ft_sensor``
    (x along the arm, y azimuthal, z elevation) in ``bam_base`` — the A f_u of (10)."""
    ct, st, cp, sp = trig(theta, phi) if cs is None else cs
    return _a(ct, st, cp, sp, fx, fy, fz)


def attitude_t_times(theta: X, phi: X, fx: X, fy: X, fz: X, cs: Trig | None = None) -> Vec3:
    """Aᵀ(q) f = (e_r·f, e_θ·f, e_φ·f): a base-frame vector in the sensor frame (A is orthonormal,
    Aᵀ = A⁻¹); e.g. the reading f_u = Aᵀ f_hand of the simulated F/T sensor."""
    ct, st, cp, sp = trig(theta, phi) if cs is None else cs
    return _at(ct, st, cp, sp, fx, fy, fz)


def grip_position(theta: X, phi: X, r: X, cs: Trig | None = None) -> Vec3:
    """Grip position p(q) = r · e_r = A (r, 0, 0) in ``bam_base`` (m): the forward kinematics
    behind J in (10). ``theta``, ``phi`` (rad), ``r`` (m): floats, or arrays of samples."""
    ct, st, cp, sp = trig(theta, phi) if cs is None else cs
    return _a(ct, st, cp, sp, r, 0.0, 0.0)


def lever_arms(phi: X, r: X, cs: Trig | None = None) -> Vec3:
    """Lever arms s = (r cos φ, r, 1) (m per rad, m per rad, 1): the column norms of J, so that
    JᵀJ = diag(s²) and a joint effort τ_i is the Cartesian force τ_i / s_i along its direction."""
    one = 1.0 if type(r) is float or not isinstance(r, np.ndarray) else np.ones_like(r)
    c = cs[2] if cs is not None else _cos(phi) if type(phi) is float else _cos_of(phi)
    return r * c, r, one


def jacobian_times(
    theta: X, phi: X, r: X, k_yaw: X, k_pitch: X, k_linear: X, cs: Trig | None = None
) -> Vec3:
    """J(q) k in ``bam_base``: ṗ = J q̇ (m/s) for joint velocities k = q̇ (rad/s, rad/s, m/s), or
    the Cartesian vector of any joint-space vector. J = [r cos φ e_θ | r e_φ | e_r], so
    J k = A (k_r, r cos φ k_θ, r k_φ)."""
    ct, st, cp, sp = trig(theta, phi) if cs is None else cs
    return _a(ct, st, cp, sp, k_linear, r * cp * k_yaw, r * k_pitch)


def jt_times(theta: X, phi: X, r: X, fx: X, fy: X, fz: X, cs: Trig | None = None) -> Vec3:
    """Jᵀ f: the joint efforts (N·m yaw, N·m pitch, N linear) of a base-frame force f (N) — the
    feed-forward term Jᵀ f_ve of (10)/(11.b): (r cos φ e_θ·f, r e_φ·f, e_r·f) from Aᵀ f."""
    ct, st, cp, sp = trig(theta, phi) if cs is None else cs
    return jt_times_trig(ct, st, cp, sp, r, fx, fy, fz)


@law
def jt_times_trig(ct: Any, st: Any, cp: Any, sp: Any, r: Any, fx: Any, fy: Any, fz: Any) -> Vec3:
    """:func:`jt_times` from the trigonometry (cos θ, sin θ, cos φ, sin φ) of q: Jᵀ f (N·m, N·m,
    N) of a base-frame force f (N), the feed-forward τ_ve of (10)."""
    f_r, f_theta, f_phi = _at(ct, st, cp, sp, fx, fy, fz)
    return r * cp * f_theta, r * f_phi, f_r


def jt_a_times(phi: X, r: X, fx: X, fy: X, fz: X, cs: Trig | None = None) -> Vec3:
    """Jᵀ A f for a sensor-frame force f (N): the user's joint efforts in (10)/(11.b) and in the
    free-mode test of Sec. 3.2. Jᵀ A = [[0, r cos φ, 0], [0, 0, r], [1, 0, 0]], so the result is
    (r cos φ · f_y, r · f_z, f_x) in (N·m, N·m, N)."""
    c = cs[2] if cs is not None else _cos(phi) if type(phi) is float else _cos_of(phi)
    return jt_a_times_cos(c, r, fx, fy, fz)


@law
def jt_a_times_cos(c: Any, r: Any, fx: Any, fy: Any, fz: Any) -> Vec3:
    """:func:`jt_a_times` from c = cos φ: (r cos φ · f_y, r · f_z, f_x) (N·m, N·m, N)."""
    return r * c * fy, r * fz, fx


def joint_inertias(
    phi: X,
    r: X,
    yaw_inertia0_kgm2: float,
    pitch_inertia0_kgm2: float,
    point_mass_kg: float,
    linear_mass_kg: float,
    cs: Trig | None = None,
) -> Vec3:
    """Diagonal of the mass matrix M(q) by the parallel-axis theorem (paper Sec. 5), a structure
    plus a point mass m at the grip: (I_θ0 + m r² cos²φ, I_φ0 + m r², m_lin) in (kg·m², kg·m²,
    kg). The simulated plant's dynamics and the controller's gain schedule both use it."""
    c = cs[2] if cs is not None else _cos(phi) if type(phi) is float else _cos_of(phi)
    return joint_inertias_cos(
        c, r, yaw_inertia0_kgm2, pitch_inertia0_kgm2, point_mass_kg, linear_mass_kg
    )


@law
def joint_inertias_cos(
    c: Any,
    r: Any,
    yaw_inertia0_kgm2: float,
    pitch_inertia0_kgm2: float,
    point_mass_kg: float,
    linear_mass_kg: float,
) -> Vec3:
    """:func:`joint_inertias` from c = cos φ: (I_θ0 + m r² cos²φ, I_φ0 + m r², m_lin) (kg·m²,
    kg·m², kg)."""
    mr2 = point_mass_kg * r * r
    return yaw_inertia0_kgm2 + mr2 * c * c, pitch_inertia0_kgm2 + mr2, linear_mass_kg


# --------------------------------------------------------------------------- 3×3 matrices
_UNIT = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def forward(q: ArrayLike) -> NDArray[np.float64]:
    """Grip position p(q) (m, ``bam_base``) as a (3,) array: :func:`grip_position` of q."""
    return np.array(grip_position(*_q3(q)))


def jacobian(q: ArrayLike) -> NDArray[np.float64]:
    """J(q) = ∂p/∂q = [r cos φ · e_θ | r · e_φ | e_r] (3×3; columns in m/rad, m/rad, 1), the
    Jacobian of (10): the columns are :func:`jacobian_times` of the unit joint vectors."""
    th, ph, r = _q3(q)
    return np.column_stack([jacobian_times(th, ph, r, *e) for e in _UNIT])


def attitude(q: ArrayLike) -> NDArray[np.float64]:
    """Attitude matrix A(q) = [e_r | e_θ | e_φ] of (10): sensor frame → ``bam_base``; orthonormal,
    det +1; the columns are :func:`attitude_times` of the unit vectors."""
    th, ph, _ = _q3(q)
    return np.column_stack([attitude_times(th, ph, *e) for e in _UNIT])


def unit_vectors(
    q: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The spherical unit vectors (e_r, e_θ, e_φ) in ``bam_base`` at q: the columns of A."""
    a = attitude(q)
    return a[:, 0], a[:, 1], a[:, 2]
