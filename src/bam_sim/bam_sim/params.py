"""Parameters of the simulated BAM and its human operator (frozen, validated dataclasses).

Each field is its spec (:func:`bam_msgs_py.param_spec.spec`: default, description, unit, range),
checked with the cross-field rules in ``__post_init__``. Every default here equals
``config/sim.yaml`` (a test checks it); the YAML file's comments carry the source of each value
(paper value, datasheet, or "assumed; confirm"). Build instances with
:func:`load_sim_params` or ``bam_msgs_py.settings.build(PlantParams, mapping)``, which refuse
unknown keys with :class:`bam_msgs_py.settings.SettingsError`.

Paper: "Interaction Control for a Brake Actuated Manipulator" (sections 2-4); its Table I gives
the linear-axis friction, section 2.2 the effective mass, section 2.1 the B15 brakes and the
200 N resistance at 1 m, section 3 the brakes' 15-25 ms response; the defaults quote Table I and
the mass from :mod:`bam_control.paper_tables`. These are the simulated plant's *truth*, kept apart
from the lab's estimates of its device (``config/device.yaml``, :mod:`bam_msgs_py.device`) even
where they are equal.

Over 500 lines because it is the one spec of every plant, sensor and operator parameter of
``config/sim.yaml`` (default, unit, range, description), with their cross-field rules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from bam_control.paper_tables import LINEAR_MASS_KG, TABLE1
from bam_msgs_py.config import config_file
from bam_msgs_py.param_spec import Bound, check_fields, nested, spec
from bam_msgs_py.settings import SettingsError, build, load_yaml

__all__ = [
    "BrakeParams",
    "MotorParams",
    "OperatorParams",
    "PlantParams",
    "SensorParams",
    "SimParams",
    "TrajectoryParams",
    "default_sim_yaml",
    "load_sim_params",
]

G_MPS2 = 9.81  # standard gravity used by the plant (m/s²)


_PI = math.pi
_YAW = (-_PI, _PI)
_PITCH = Bound(-_PI / 2, _PI / 2, lo_open=True, hi_open=True)
_R = Bound(0.0, 5.0, lo_open=True)
_JOINTS = (_YAW, _PITCH, _R)
"""Per-joint ranges of a configuration (rad, rad, m): yaw within ±π, pitch strictly inside
±π/2 (the spherical coordinates are singular there), r > 0."""


@dataclass(frozen=True)
class BrakeParams:
    """Placid Industries B15 magnetic-particle ("MR") brakes: the simulator's truth of current →
    torque (:mod:`bam_sim.brake`: amplifier clamp, Prandtl–Ishlinskii hysteresis on the current,
    static curve with threshold and saturation, first-order lag, drag).

    Torques are at the brake shaft (N·m), currents in A. The joint effort is ``torque / kb``
    (ARCHITECTURE.md: N·m per joint N·m for yaw/pitch, N·m per N on the linear belt). The
    driver's torque → current table is not here: ``config/driver.yaml`` ``brake_lut``.
    """

    rated_current_A: float = spec(
        0.5,
        "amplifier output limit: setpoints above are clamped (brake_cmd range 0-0.5 A)",
        unit="A",
        range=(0.0, 100.0),
        lo_open=True,
    )
    torque_per_amp_NmpA: float = spec(
        5.0,
        "slope k of the static curve's linear region",
        unit="N·m/A",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    threshold_current_A: float = spec(
        0.02,
        "threshold i_th of the static curve: little torque below it (particles must chain)",
        unit="A",
        range=(0.0, 100.0),
    )
    knee_width_A: float = spec(
        0.01,
        "width w of the smooth threshold (softplus) of the static curve",
        unit="A",
        range=(0.0, 100.0),
        lo_open=True,
    )
    saturation_torque_nm: float = spec(
        2.2,
        "asymptote T_sat of the static curve (magnetic saturation); 1.7 N·m (B15 = 15 lb·in, "
        "200 N at 1 m, paper 2.1) is reached near 0.48 A",
        unit="N·m",
        range=(0.0, 100.0),
        lo_open=True,
        constraints="> residual_drag_nm",
    )
    hysteresis_A: float = spec(
        0.02,
        "full width h in current between the rising and falling branches of a major loop",
        unit="A",
        range=(0.0, 100.0),
    )
    hysteresis_plays: int = spec(
        3,
        "number N of play operators of the Prandtl–Ishlinskii hysteresis (half-widths k·h/(N+1))",
        range=(1, 20),
    )
    time_constant_s: float = spec(
        0.020,
        "first-order lag from magnetizing current to torque (paper section 3: 15-25 ms; up to "
        "30 ms for the robustness sweep's stress cell)",
        unit="s",
        range=(0.015, 0.03),
    )
    residual_drag_nm: float = spec(
        0.005,
        "torque at zero current, always present (particle drag)",
        unit="N·m",
        range=(0.0, 100.0),
    )
    torque_scale: tuple[float, float, float] = spec(
        (0.568, 0.568, 0.0761),
        "per unit (yaw, pitch, linear): its current-dependent torque relative to the brake "
        "the driver's table was measured on (unit-to-unit variation and drift)",
        range=(0.0, 10.0),
        lo_open=True,
    )
    kb: tuple[float, float, float] = spec(
        (1.0 / 120.0, 1.0 / 120.0, 0.0085),
        "gearings Kb (ARCHITECTURE.md): yaw, pitch N·m per joint N·m; linear N·m per N",
        unit="N·m/N·m, N·m/N·m, m",
        range=(0.0, 1.0),
        lo_open=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if self.residual_drag_nm >= self.saturation_torque_nm:
            raise ValueError("residual_drag_nm must be smaller than saturation_torque_nm")


@dataclass(frozen=True)
class MotorParams:
    """Faulhaber 3257-like DC motor on the linear axis (torque at the motor shaft, N·m)."""

    km_m: float = spec(
        0.002125,
        "Km (ARCHITECTURE.md): motor N·m per N along r (pulley radius / 4:1 gear)",
        unit="m",
        range=(0.0, 1.0),
        lo_open=True,
    )
    torque_limit_nm: float = spec(
        0.13,
        "shaft torque limit; ±61 N along r through Km",
        unit="N·m",
        range=(0.0, 10.0),
        lo_open=True,
    )
    torque_constant_NmpA: float = spec(
        0.0401,
        "kt for the reported current; 3257 024CR-like, assumed",
        unit="N·m/A",
        range=(0.0, 10.0),
        lo_open=True,
    )
    electrical_time_constant_s: float = spec(
        0.0003,
        "first-order lag of the current loop (0 = instantaneous; a 'short' lag)",
        unit="s",
        range=(0.0, 0.01),
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SensorParams:
    """Encoders and the ATI Mini45 (SI-290-10) at the grip."""

    encoder_counts_per_rev: int = spec(
        65536,
        "joint-side counts per revolution of yaw and pitch (2^16 → 9.59e-5 rad)",
        unit="counts/rev",
        range=(2, 2**31),
    )
    encoder_linear_resolution_m: float = spec(
        5.0e-6, "linear encoder resolution", unit="m", range=(0.0, 0.01), lo_open=True
    )
    ft_force_range_N: tuple[float, float, float] = spec(
        (290.0, 290.0, 580.0),
        "Mini45 SI-290-10 force ranges Fx, Fy, Fz (±)",
        unit="N",
        range=(0.0, 1e4),
        lo_open=True,
    )
    ft_torque_range_nm: tuple[float, float, float] = spec(
        (10.0, 10.0, 10.0),
        "Mini45 SI-290-10 torque ranges Tx, Ty, Tz (±)",
        unit="N·m",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    ft_force_resolution_N: float = spec(
        0.0625, "force quantization, 1/16 N", unit="N", range=(0.0, 10.0), lo_open=True
    )
    ft_torque_resolution_nm: float = spec(
        0.002, "torque quantization", unit="N·m", range=(0.0, 10.0), lo_open=True
    )
    ft_force_noise_std_N: float = spec(
        0.1, "Gaussian white noise per force component (std)", unit="N", range=(0.0, 100.0)
    )
    ft_torque_noise_std_nm: float = spec(
        0.002, "Gaussian white noise per torque component (std)", unit="N·m", range=(0.0, 10.0)
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class PlantParams:
    """The BAM's mechanics: spherical arm (yaw θ, pitch φ, linear r), friction, workspace.

    Mass matrix (point mass ``moving_mass_kg`` at the grip, parallel-axis theorem, paper section 5):
    ``M(q) = diag(yaw_inertia0 + m_mv (r cos φ)², pitch_inertia0 + m_mv r², linear_mass)``.
    """

    linear_mass_kg: float = spec(
        LINEAR_MASS_KG,
        "effective mass of the linear joint plus end effector "
        "(paper 2.2, from [3]); also the mass whose weight acts along r "
        "(−m g sin φ)",
        unit="kg",
        range=(0.0, 100.0),
        lo_open=True,
    )
    moving_mass_kg: float = spec(
        LINEAR_MASS_KG,
        "point mass at the grip that makes the revolute inertia grow with r",
        unit="kg",
        range=(0.0, 100.0),
    )
    yaw_inertia0_kgm2: float = spec(
        0.60,
        "yaw inertia at r = 0: structure, cable drum, reflected brake rotor",
        unit="kg·m²",
        range=(0.0, 100.0),
        lo_open=True,
    )
    pitch_inertia0_kgm2: float = spec(
        0.50,
        "pitch inertia at r = 0, including the balancing spring mechanism",
        unit="kg·m²",
        range=(0.0, 100.0),
        lo_open=True,
    )
    coulomb_friction: tuple[float, float, float] = spec(
        (1.99, 1.99, TABLE1["fc"]),
        'Coulomb friction; linear from Table I, revolute "<2 N·m" (paper 2.1; fitted by bam '
        "calibrate)",
        unit="N·m, N·m, N",
        range=(Bound(0.0, 2.0, hi_open=True), Bound(0.0, 2.0, hi_open=True), (0.0, 500.0)),
    )
    viscous_friction: tuple[float, float, float] = spec(
        (0.05, 0.05, TABLE1["b"]),
        "viscous friction; linear from Table I",
        unit="N·m·s/rad, N·m·s/rad, N·s/m",
        range=(0.0, 1000.0),
    )
    friction_alpha_spm: float = spec(
        TABLE1["alpha"],
        "shape α of the linear axis' sliding Coulomb term "
        "F_c (2/(1+e^{−α|v|}) − 1) of model (1) (Table I); the "
        "revolute axes keep a hard-sign Coulomb term",
        unit="s/m",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    linear_static_friction_ratio: float = spec(
        0.798,
        "breakaway (static) capacity of the linear joint's Coulomb friction at rest, as a "
        "fraction s of F_c + w: a joint at rest sticks while |push| ≤ s (F_c + w) + brake "
        "(model (1) itself has no friction at v = 0; fitted by bam calibrate to Table I σ²)",
        unit="1",
        range=(0.0, 1.0),
    )
    linear_friction_noise_var_N2: float = spec(
        TABLE1["sigma2"],
        "stationary variance of the linear friction-magnitude noise w (Table I)",
        unit="N²",
        range=(0.0, 1e4),
    )
    linear_friction_noise_cutoff_hz: float = spec(
        5.0,
        "cut-off of the first-order low-pass that band-limits w",
        unit="Hz",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    gravity_mps2: float = spec(
        G_MPS2,
        "gravity; pitch gravity is balanced by the spring mechanism (paper 2.3) up to the "
        "residual V_b below",
        unit="m/s²",
        range=(0.0, 20.0),
    )
    pitch_balance_moment_kgm: float = spec(
        -0.0168,
        "μ0 of the balancer residual V_b = g (μ0 + μ1 r) sin φ + ½ κ φ²: unbalanced mass moment",
        unit="kg·m",
        range=(-10.0, 10.0),
    )
    pitch_balance_mass_kg: float = spec(
        0.18,
        "μ1 of V_b: the part of the moving mass the r-coupled balancer misses",
        unit="kg",
        range=(-10.0, 10.0),
    )
    pitch_balance_stiffness_Nmprad: float = spec(
        -2.63,
        "κ of V_b: stiffness error of the balancer springs about φ = 0",
        unit="N·m/rad",
        range=(-100.0, 100.0),
    )
    q_min: tuple[float, float, float] = spec(
        (-1.5708, -0.70, 0.25),
        "lower workspace limits",
        unit="rad, rad, m",
        range=_JOINTS,
        constraints="q_min < q_max",
    )
    q_max: tuple[float, float, float] = spec(
        (1.5708, 0.70, 1.25),
        "upper workspace limits; r_max = 1.25 m (paper Fig. 6)",
        unit="rad, rad, m",
        range=_JOINTS,
    )
    q0: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.76),
        "default initial configuration; r = 0.76 m as in Fig. 4",
        unit="rad, rad, m",
        range=_JOINTS,
        constraints="q_min <= q0 <= q_max",
    )
    stop_stiffness: tuple[float, float, float] = spec(
        (20000.0, 20000.0, 50000.0),
        "end-stop stiffness",
        unit="N·m/rad, N·m/rad, N/m",
        range=(0.0, 1e7),
        lo_open=True,
    )
    stop_damping: tuple[float, float, float] = spec(
        (400.0, 400.0, 500.0),
        "end-stop damping",
        unit="N·m·s/rad, N·m·s/rad, N·s/m",
        range=(0.0, 1e5),
    )
    max_substep_s: float = spec(
        0.0005,
        "longest physics substep; a 1 ms control step is split "
        "into ceil(1 ms / this): physics runs at >= 1 kHz",
        unit="s",
        range=(0.0, 0.001),
        lo_open=True,
    )
    brake: BrakeParams = nested(BrakeParams, "the B15 brakes")
    motor: MotorParams = nested(MotorParams, "the linear-axis motor")
    sensors: SensorParams = nested(SensorParams, "encoders and the F/T sensor")

    def __post_init__(self) -> None:
        check_fields(self)
        if not all(lo < hi for lo, hi in zip(self.q_min, self.q_max, strict=True)):
            raise ValueError(f"q_min must be below q_max: {self.q_min} vs {self.q_max}")
        if not all(
            lo <= v <= hi for lo, v, hi in zip(self.q_min, self.q0, self.q_max, strict=True)
        ):
            raise ValueError(f"q0 {self.q0} must lie inside the workspace")


@dataclass(frozen=True)
class TrajectoryParams:
    """The on-screen target ("oscillating dot", paper 4.1): a sinusoid along one joint axis.

    Joint-space target ``q_c + amplitude · sin ψ(t) · e_axis`` mapped to Cartesian. The frequency
    may sweep smoothly between ``frequency_hz`` and ``sweep_to_hz`` with period ``sweep_period_s``
    (the friction-identification protocol's "back and forth at varying speeds", paper 2.2).
    """

    axis: Literal["yaw", "pitch", "linear"] = spec(
        "pitch", "joint along which the dot oscillates (paper 4.1)"
    )
    centre: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.76),
        "centre configuration; r = 0.76 m for the pitch trials (Fig. 4)",
        unit="rad, rad, m",
        range=_JOINTS,
    )
    amplitude: float = spec(
        0.30, "amplitude (rad for yaw/pitch, m for linear)", unit="rad or m", range=(0.0, _PI)
    )
    frequency_hz: float = spec(
        0.3, "oscillation frequency, the sweep's start", unit="Hz", range=(0.0, 100.0), lo_open=True
    )
    sweep_to_hz: float = spec(
        0.3,
        "sweep end frequency; equal to frequency_hz for a pure sinusoid",
        unit="Hz",
        range=(0.0, 100.0),
        lo_open=True,
    )
    sweep_period_s: float = spec(
        20.0,
        "period of the raised-cosine frequency sweep f0 → f1 → f0",
        unit="s",
        range=(0.0, 1e4),
        lo_open=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class OperatorParams:
    """The human hand: a bounded Cartesian spring-damper about a delayed view of the target."""

    stiffness_Npm: float = spec(
        400.0, "arm stiffness about the equilibrium point", unit="N/m", range=(0.0, 1e5)
    )
    damping_Nspm: float = spec(
        40.0,
        "arm damping relative to the equilibrium point's velocity",
        unit="N·s/m",
        range=(0.0, 1e4),
    )
    reaction_delay_s: float = spec(
        0.12,
        "visual reaction delay: the equilibrium point follows the target delayed by this",
        unit="s",
        range=(0.0, 1.0),
    )
    max_force_N: float = spec(
        60.0, "bound on the norm of the hand force", unit="N", range=(0.0, 1000.0), lo_open=True
    )
    tremor_std_N: float = spec(
        0.3,
        "stationary std of the band-limited tremor per Cartesian axis",
        unit="N",
        range=(0.0, 100.0),
    )
    tremor_cutoff_hz: float = spec(
        10.0,
        "cut-off of the first-order low-pass that shapes the tremor",
        unit="Hz",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    tremor_sample_s: float = spec(
        0.001,
        "grid on which the tremor is generated; the tremor is a function of t only",
        unit="s",
        range=(0.0, 1.0),
        lo_open=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SimParams:
    """The simulator sections of ``config/sim.yaml``."""

    plant: PlantParams = field(default_factory=PlantParams)
    operator: OperatorParams = field(default_factory=OperatorParams)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)


_SECTIONS = ("plant", "operator", "trajectory")


def default_sim_yaml() -> Path:
    """Path of ``sim.yaml`` in the bam config folder (:func:`bam_msgs_py.config.config_file`)."""
    return config_file("sim.yaml")


def load_sim_params(source: str | Path | Mapping[str, Any] | None = None) -> SimParams:
    """:class:`SimParams` from ``config/sim.yaml`` (default), another YAML file, or a mapping.

    Only the ``plant``, ``operator`` and ``trajectory`` sections are read (other top-level sections
    belong to other consumers, e.g. batch experiments); inside them an unknown key or a value out
    of range raises :class:`SettingsError` naming the dotted key.
    """
    if source is None:
        source = default_sim_yaml()
    doc = dict(source) if isinstance(source, Mapping) else load_yaml(source)
    picked: dict[str, Any] = {}
    for name in _SECTIONS:
        section = doc.get(name)
        if section is None:
            continue
        if not isinstance(section, Mapping):
            raise SettingsError(f"{name}: expected a mapping, got {section!r}")
        picked[name] = section
    return build(SimParams, picked)
