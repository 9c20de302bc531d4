"""Parameters of the virtual environments (VEs), as frozen dataclasses (no ROS import).

Every default here equals ``config/ve.yaml`` (one ``bam_ve_<kind>`` section per VE node; a test
checks it). Build them from a mapping with :func:`bam_msgs_py.settings.build`, which refuses
unknown keys; range checks live in ``__post_init__`` and raise :class:`ValueError`.

Per-joint vectors are in joint order (yaw θ, pitch φ, linear r); their units differ per entry and
are given in each field's docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Vec3 = tuple[float, float, float]


def _check_finite(name: str, values: Vec3) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: every value must be finite, got {values!r}")


def _check_nonneg(name: str, values: Vec3) -> None:
    _check_finite(name, values)
    if any(v < 0.0 for v in values):
        raise ValueError(f"{name}: every value must be >= 0, got {values!r}")


def _check_pos(name: str, values: Vec3) -> None:
    _check_finite(name, values)
    if any(v <= 0.0 for v in values):
        raise ValueError(f"{name}: every value must be > 0, got {values!r}")


@dataclass(frozen=True)
class ViscousParams:
    """Viscous field, paper eq. (13) read as Cartesian viscosity: f_ve = −B_ve ṗ, ṗ = J(q) q̇.

    ``damping_ns_per_m``: diagonal of B_ve in N·s/m (paper: 44 N·s/m = 0.25 lb·s/in on each axis).
    ``frame`` says along which orthonormal directions B_ve is diagonal:

    - ``"joint"`` (default): the moving joint directions (e_θ, e_φ, e_r) of ARCHITECTURE.md, in
      joint order, so ``(0, 44, 0)`` renders 44 N·s/m of Cartesian damping only along e_φ (the
      pitch trials of Fig. 4: "projected onto a single axis") and ``(0, 0, 44)`` only along e_r.
    - ``"base"``: the fixed ``bam_base`` axes (x, y, z).

    With three equal values the two frames give the same force (isotropic damping).
    """

    damping_ns_per_m: Vec3 = (44.0, 44.0, 44.0)
    frame: Literal["joint", "base"] = "joint"

    def __post_init__(self) -> None:
        _check_nonneg("damping_ns_per_m", self.damping_ns_per_m)
        if self.frame not in ("joint", "base"):
            raise ValueError(f"frame: must be 'joint' or 'base', got {self.frame!r}")


@dataclass(frozen=True)
class CoulombParams:
    """Non-linear Coulomb friction, paper eq. (14): Jᵀ f_ve = −C_ve(t) sign(q̇).

    C_ve(t) is diagonal with c_i(t) = offset_i + amplitude_i · sin(2π frequency_i t + phase_i),
    in joint-effort units (yaw N·m, pitch N·m, linear N). Defaults resemble Fig. 5: 1–6 N·m on the
    revolute axes and 4–20 N on the linear axis, varying at 0.2 Hz while the operator moves at
    another frequency. ``offset >= |amplitude|`` is required so that c_i(t) >= 0 (dissipative).

    ``sign_velocity_scale`` (rad/s, rad/s, m/s): sign(q̇_i) is replaced by tanh(q̇_i / scale_i),
    a smooth sign (like the sigmoid of eq. 1) that is continuous through zero velocity; it reaches
    0.96 at twice the scale.

    ``min_lever_arm_m``: the Cartesian force on axis i is τ_i / s_i with the lever arm s_i = |J e_i|
    (r cos φ for yaw, r for pitch, 1 for linear). Where s_i < min_lever_arm_m (J singular or nearly
    so: r → 0 or φ → ±90°), that axis renders zero force instead of an unbounded one.
    """

    amplitude: Vec3 = (2.5, 2.5, 8.0)
    offset: Vec3 = (3.5, 3.5, 12.0)
    frequency_hz: Vec3 = (0.2, 0.2, 0.2)
    phase_rad: Vec3 = (0.0, 0.0, 0.0)
    sign_velocity_scale: Vec3 = (0.02, 0.02, 0.01)
    min_lever_arm_m: float = 0.05

    def __post_init__(self) -> None:
        _check_finite("amplitude", self.amplitude)
        _check_nonneg("offset", self.offset)
        _check_nonneg("frequency_hz", self.frequency_hz)
        _check_finite("phase_rad", self.phase_rad)
        _check_pos("sign_velocity_scale", self.sign_velocity_scale)
        for i, (a, c) in enumerate(zip(self.amplitude, self.offset, strict=True)):
            if abs(a) > c:
                raise ValueError(
                    f"offset[{i}] = {c} must be >= |amplitude[{i}]| = {abs(a)} so that "
                    "C_ve(t) >= 0 (a brake-rendered VE must stay dissipative)"
                )
        if not (math.isfinite(self.min_lever_arm_m) and self.min_lever_arm_m > 0.0):
            raise ValueError(f"min_lever_arm_m: must be > 0, got {self.min_lever_arm_m!r}")


@dataclass(frozen=True)
class WallParams:
    """Brake-rendered (dissipative-only) wall or workspace limit, ``shape``:

    - ``"plane"`` (default): a plane through ``point_m`` (m, ``bam_base``) with ``normal``
      (unitless, normalised on use) pointing out of the wall into free space; d = (p − point)·n.
    - ``"box"``: free space is the axis-aligned box [``box_min_m``, ``box_max_m``] (m, base);
      d = distance to the nearest face inside (> 0), −|p − clamp(p)| outside.
    - ``"cylinder"``: free space is the infinite cylinder of radius ``cylinder_radius_m`` about
      the axis through ``cylinder_point_m`` along ``cylinder_axis``; d = R − (radial distance).

    d (m) is negative inside the wall, n is the unit direction back into free space. f_ve =
    −k·d·n (pushes out, k = ``stiffness_n_per_m``) only while d < 0 and the hand moves in or holds
    (ṗ·n ≤ 0); zero while it moves out, because brakes cannot push. The magnitude is capped at
    ``max_force_n`` (the BAM resists up to 200 N at 1 m).
    """

    point_m: Vec3 = (0.6, 0.0, 0.0)
    normal: Vec3 = (-1.0, 0.0, 0.0)
    stiffness_n_per_m: float = 2000.0
    max_force_n: float = 200.0
    shape: Literal["plane", "box", "cylinder"] = "plane"
    box_min_m: Vec3 = (0.3, -0.5, -0.5)
    box_max_m: Vec3 = (0.9, 0.5, 0.5)
    cylinder_point_m: Vec3 = (0.0, 0.0, 0.0)
    cylinder_axis: Vec3 = (0.0, 0.0, 1.0)
    cylinder_radius_m: float = 1.0

    def __post_init__(self) -> None:
        _check_finite("point_m", self.point_m)
        _check_finite("normal", self.normal)
        if math.hypot(*self.normal) < 1e-9:
            raise ValueError(f"normal: must be a non-zero vector, got {self.normal!r}")
        for name in ("stiffness_n_per_m", "max_force_n"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        if self.shape not in ("plane", "box", "cylinder"):
            raise ValueError(f"shape: must be 'plane', 'box' or 'cylinder', got {self.shape!r}")
        _check_finite("box_min_m", self.box_min_m)
        _check_finite("box_max_m", self.box_max_m)
        if any(lo >= hi for lo, hi in zip(self.box_min_m, self.box_max_m, strict=True)):
            raise ValueError(f"box_min_m must be < box_max_m on every axis, got "
                             f"{self.box_min_m!r} and {self.box_max_m!r}")
        _check_finite("cylinder_point_m", self.cylinder_point_m)
        _check_finite("cylinder_axis", self.cylinder_axis)
        if math.hypot(*self.cylinder_axis) < 1e-9:
            raise ValueError(f"cylinder_axis: must be a non-zero vector, got "
                             f"{self.cylinder_axis!r}")
        if not (math.isfinite(self.cylinder_radius_m) and self.cylinder_radius_m > 0.0):
            raise ValueError(f"cylinder_radius_m: must be > 0, got {self.cylinder_radius_m!r}")


@dataclass(frozen=True)
class FreeParams:
    """Free motion: f_ve = 0 (no parameters)."""
