"""Parameters of the virtual environments (VEs), as frozen dataclasses (no ROS import).

Every default here equals ``config/ve.yaml`` (one ``bam_ve_<kind>`` section per VE node; a test
checks it). Build them from a mapping with :func:`bam_msgs_py.settings.build`, which refuses
unknown keys. Each field is its spec (:func:`bam_msgs_py.param_spec.spec`: description, unit,
range), checked with the cross-field rules in ``__post_init__``; a refusal is a ValueError naming
the field.

Per-joint vectors are in joint order (yaw θ, pitch φ, linear r); their units differ per entry and
are given in each field's docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from bam_msgs_py.param_spec import check_fields, spec

Vec3 = tuple[float, float, float]


_POS_M = (-5.0, 5.0)
"""Positions in bam_base (m): the BAM's workspace is r <= 1.25 m; ±5 m leaves any fixture room."""
_DIRECTION = (-1000.0, 1000.0)
"""Components of a direction vector (normalised on use; any non-zero vector is fine)."""


@dataclass(frozen=True)
class VeNodeSettings:
    """The VE node's own settings, beside its VE's parameters (every ``bam_ve_<kind>``)."""

    time_origin_s: float = spec(
        -1.0,
        "device time from which the VE's time runs (a study's trial start: its C_ve(t) phase "
        "starts there); -1: from the first sample the node renders",
        unit="s",
        range=(-1.0, 1e10),
    )

    def __post_init__(self) -> None:
        check_fields(self)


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

    damping_ns_per_m: Vec3 = spec(
        (44.0, 44.0, 44.0),
        "diagonal of B_ve of (13) along the frame's three directions (paper Sec. 4.1: 44 N·s/m)",
        unit="N·s/m",
        range=(0.0, 1e4),
    )
    frame: Literal["joint", "base"] = spec(
        "joint",
        '"joint": along (e_θ, e_φ, e_r), so (0, 44, '
        '0) damps pitch only; "base": along bam_base x, y, z',
    )

    def __post_init__(self) -> None:
        check_fields(self)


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

    amplitude: Vec3 = spec(
        (2.5, 2.5, 8.0),
        "amplitude_i of c_i(t) of (14)",
        unit="N·m, N·m, N",
        range=(-1000.0, 1000.0),
        constraints="|amplitude_i| <= offset_i",
    )
    offset: Vec3 = spec(
        (3.5, 3.5, 12.0), "offset_i of c_i(t) of (14)", unit="N·m, N·m, N", range=(0.0, 1000.0)
    )
    frequency_hz: Vec3 = spec(
        (0.2, 0.2, 0.2),
        "frequency of c_i(t) (Fig. 5: slower than the operator)",
        unit="Hz",
        range=(0.0, 100.0),
    )
    phase_rad: Vec3 = spec(
        (0.0, 0.0, 0.0), "phase of c_i(t)", unit="rad", range=(-2.0 * math.pi, 2.0 * math.pi)
    )
    sign_velocity_scale: Vec3 = spec(
        (0.02, 0.02, 0.01),
        "smooth sign: sign(q̇_i) -> tanh(q̇_i / scale_i)",
        unit="rad/s, rad/s, m/s",
        range=(0.0, 10.0),
        lo_open=True,
    )
    min_lever_arm_m: float = spec(
        0.05,
        "lever arm |J e_i| below which axis i renders zero force (J singular)",
        unit="m",
        range=(0.0, 1.0),
        lo_open=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        for i, (a, c) in enumerate(zip(self.amplitude, self.offset, strict=True)):
            if abs(a) > c:
                raise ValueError(
                    f"offset[{i}] = {c} must be >= |amplitude[{i}]| = {abs(a)} so that "
                    "C_ve(t) >= 0 (a brake-rendered VE must stay dissipative)"
                )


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

    point_m: Vec3 = spec(
        (0.6, 0.0, 0.0), "plane: a point of the plane (bam_base)", unit="m", range=_POS_M
    )
    normal: Vec3 = spec(
        (-1.0, 0.0, 0.0),
        "plane: outward normal (into free space), normalised on use",
        range=_DIRECTION,
        constraints="non-zero",
    )
    stiffness_n_per_m: float = spec(2000.0, "k of f_ve = −k·d·n", unit="N/m", range=(0.0, 1e6))
    max_force_n: float = spec(
        200.0,
        "cap on |f_ve| (BAM: 200 N maximum resistance at 1 m, Sec. 2)",
        unit="N",
        range=(0.0, 1e4),
    )
    shape: Literal["plane", "box", "cylinder"] = spec(
        "plane",
        '"plane" (point_m, normal), "box" (free space inside [box_min_m, box_max_m]) or '
        '"cylinder" (free space inside cylinder_radius_m about the axis through '
        "cylinder_point_m along cylinder_axis)",
    )
    box_min_m: Vec3 = spec(
        (0.3, -0.5, -0.5),
        "box: corner (bam_base)",
        unit="m",
        range=_POS_M,
        constraints="box_min_m < box_max_m on every axis",
    )
    box_max_m: Vec3 = spec(
        (0.9, 0.5, 0.5), "box: opposite corner (bam_base)", unit="m", range=_POS_M
    )
    cylinder_point_m: Vec3 = spec(
        (0.0, 0.0, 0.0), "cylinder: a point of the axis (bam_base)", unit="m", range=_POS_M
    )
    cylinder_axis: Vec3 = spec(
        (0.0, 0.0, 1.0),
        "cylinder: axis direction, normalised on use",
        range=_DIRECTION,
        constraints="non-zero",
    )
    cylinder_radius_m: float = spec(
        1.0, "cylinder: radius of the free region", unit="m", range=(0.0, 5.0), lo_open=True
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if math.hypot(*self.normal) < 1e-9:
            raise ValueError(f"normal: must be a non-zero vector, got {self.normal!r}")
        if any(lo >= hi for lo, hi in zip(self.box_min_m, self.box_max_m, strict=True)):
            raise ValueError(
                f"box_min_m must be < box_max_m on every axis, got "
                f"{self.box_min_m!r} and {self.box_max_m!r}"
            )
        if math.hypot(*self.cylinder_axis) < 1e-9:
            raise ValueError(
                f"cylinder_axis: must be a non-zero vector, got {self.cylinder_axis!r}"
            )


@dataclass(frozen=True)
class FreeParams:
    """Free motion: f_ve = 0 (no parameters)."""
