"""Parameters of the simulated BAM and its human operator (frozen, validated dataclasses).

Every default here equals ``config/sim.yaml`` (a test checks it); the YAML file carries the unit
and the source of each value (paper value, datasheet, or "assumed; confirm"). Build instances with
:func:`load_sim_params` or ``bam_msgs_py.settings.build(PlantParams, mapping)``, which refuse
unknown keys with :class:`bam_msgs_py.settings.SettingsError`.

Paper: "Interaction Control for a Brake Actuated Manipulator" (sections 2-4); its Table I gives
the linear-axis friction, section 2.2 the effective mass 3.56 kg, section 2.1 the B15 brakes and the
200 N resistance at 1 m, section 3 the brakes' 15-25 ms response.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

from bam_msgs_py.config import config_file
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


def _positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def _non_negative(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


def _all_finite(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"{f.name} must be finite, got {value!r}")


@dataclass(frozen=True)
class BrakeParams:
    """Placid Industries B15 magnetic-particle ("MR") brakes, one model for all three joints.

    Torques are at the brake shaft (N·m). The joint effort is ``torque / kb`` (ARCHITECTURE.md:
    N·m per joint N·m for yaw/pitch, N·m per N on the linear belt).
    """

    max_torque_Nm: float = 1.7
    """Saturation (N·m). 200 N at 1 m (paper 2.1) = 200 N·m · 1/120 ≈ 1.67 N·m; B15 = 15 lb·in."""
    time_constant_s: float = 0.020
    """First-order lag from command to torque (s); paper section 3: 15-25 ms. Validated to that."""
    hysteresis_Nm: float = 0.034
    """Full width of the play (backlash) hysteresis between rising and falling command (N·m)."""
    residual_drag_Nm: float = 0.005
    """Torque at zero command (N·m), always present (remanence/particle drag)."""
    torque_per_amp_NmpA: float = 4.0
    """Coil torque per ampere (N·m/A), for the reported coil current only."""
    kb: tuple[float, float, float] = (1.0 / 120.0, 1.0 / 120.0, 0.0085)
    """Gearings Kb (ARCHITECTURE.md): yaw, pitch N·m per joint N·m; linear N·m per N."""

    def __post_init__(self) -> None:
        _all_finite(self)
        _positive(self, "max_torque_Nm", "torque_per_amp_NmpA")
        _non_negative(self, "hysteresis_Nm", "residual_drag_Nm")
        if not 0.015 <= self.time_constant_s <= 0.025:
            raise ValueError(
                f"time_constant_s must be within the paper's 15-25 ms, got {self.time_constant_s}"
            )
        if self.hysteresis_Nm >= self.max_torque_Nm:
            raise ValueError("hysteresis_Nm must be smaller than max_torque_Nm")
        if self.residual_drag_Nm >= self.max_torque_Nm:
            raise ValueError("residual_drag_Nm must be smaller than max_torque_Nm")
        if len(self.kb) != 3 or not all(k > 0.0 for k in self.kb):
            raise ValueError(f"kb must be 3 positive gearings, got {self.kb!r}")


@dataclass(frozen=True)
class MotorParams:
    """Faulhaber 3257-like DC motor on the linear axis (torque at the motor shaft, N·m)."""

    km_m: float = 0.002125
    """Km (ARCHITECTURE.md): motor N·m per N along r (pulley radius / 4:1 gear), m."""
    torque_limit_Nm: float = 0.13
    """Shaft torque limit (N·m); ±61 N along r through Km."""
    torque_constant_NmpA: float = 0.0401
    """kt (N·m/A) for the reported current; 3257 024CR-like, assumed."""
    electrical_time_constant_s: float = 0.0003
    """First-order lag of the current loop (s); 0 = instantaneous."""

    def __post_init__(self) -> None:
        _all_finite(self)
        _positive(self, "km_m", "torque_limit_Nm", "torque_constant_NmpA")
        _non_negative(self, "electrical_time_constant_s")
        if self.electrical_time_constant_s > 0.01:
            raise ValueError("electrical_time_constant_s must be <= 0.01 s (a 'short' lag)")


@dataclass(frozen=True)
class SensorParams:
    """Encoders and the ATI Mini45 (SI-290-10) at the grip."""

    encoder_counts_per_rev: int = 65536
    """Joint-side counts per revolution of yaw and pitch (2^16 → 9.59e-5 rad)."""
    encoder_linear_resolution_m: float = 5.0e-6
    """Linear encoder resolution (m per count)."""
    ft_force_range_N: tuple[float, float, float] = (290.0, 290.0, 580.0)
    """Mini45 SI-290-10 force ranges Fx, Fy, Fz (± N)."""
    ft_torque_range_Nm: tuple[float, float, float] = (10.0, 10.0, 10.0)
    """Mini45 SI-290-10 torque ranges Tx, Ty, Tz (± N·m)."""
    ft_force_resolution_N: float = 0.0625
    """Force quantization (N), 1/16 N."""
    ft_torque_resolution_Nm: float = 0.002
    """Torque quantization (N·m)."""
    ft_force_noise_std_N: float = 0.1
    """Gaussian white noise per force component (N, std)."""
    ft_torque_noise_std_Nm: float = 0.002
    """Gaussian white noise per torque component (N·m, std)."""

    def __post_init__(self) -> None:
        _all_finite(self)
        if self.encoder_counts_per_rev < 2:
            raise ValueError("encoder_counts_per_rev must be >= 2")
        _positive(self, "encoder_linear_resolution_m", "ft_force_resolution_N",
                  "ft_torque_resolution_Nm")
        _non_negative(self, "ft_force_noise_std_N", "ft_torque_noise_std_Nm")
        for name in ("ft_force_range_N", "ft_torque_range_Nm"):
            value = getattr(self, name)
            if len(value) != 3 or not all(v > 0.0 for v in value):
                raise ValueError(f"{name} must be 3 positive ranges, got {value!r}")


@dataclass(frozen=True)
class PlantParams:
    """The BAM's mechanics: spherical arm (yaw θ, pitch φ, linear r), friction, workspace.

    Mass matrix (point mass ``moving_mass_kg`` at the grip, parallel-axis theorem, paper section 5):
    ``M(q) = diag(yaw_inertia0 + m_mv (r cos φ)², pitch_inertia0 + m_mv r², linear_mass)``.
    """

    linear_mass_kg: float = 3.56
    """Effective mass of the linear joint plus end effector (paper 2.2, from [3]); also the mass
    whose weight acts along r (−m g sin φ)."""
    moving_mass_kg: float = 3.56
    """Point mass at the grip that makes the revolute inertia grow with r (kg)."""
    yaw_inertia0_kgm2: float = 0.60
    """Yaw inertia at r = 0 (kg·m²): structure, cable drum, reflected brake rotor."""
    pitch_inertia0_kgm2: float = 0.50
    """Pitch inertia at r = 0 (kg·m²), including the balancing spring mechanism."""
    coulomb_friction: tuple[float, float, float] = (0.8, 0.8, 15.81)
    """Coulomb friction (N·m, N·m, N); linear from Table I, revolute "<2 N·m" (paper 2.1)."""
    viscous_friction: tuple[float, float, float] = (0.05, 0.05, 7.59)
    """Viscous friction (N·m·s/rad, N·m·s/rad, N·s/m); linear from Table I."""
    friction_alpha_spm: float = 19.72
    """Shape α of the linear axis' sliding Coulomb term F_c (2/(1+e^{−α|v|}) − 1) of model (1)
    (s/m, Table I); the revolute axes keep a hard-sign Coulomb term."""
    linear_friction_noise_var_N2: float = 5.47
    """Stationary variance of the linear friction-magnitude noise w (N², Table I)."""
    linear_friction_noise_cutoff_hz: float = 5.0
    """Cut-off of the first-order low-pass that band-limits w (Hz)."""
    gravity_mps2: float = G_MPS2
    """Gravity (m/s²). Pitch gravity is balanced by the spring mechanism (paper 2.3)."""
    q_min: tuple[float, float, float] = (-1.5708, -0.70, 0.25)
    """Lower workspace limits (rad, rad, m)."""
    q_max: tuple[float, float, float] = (1.5708, 0.70, 1.25)
    """Upper workspace limits (rad, rad, m); r_max = 1.25 m (paper Fig. 6)."""
    q0: tuple[float, float, float] = (0.0, 0.0, 0.76)
    """Default initial configuration (rad, rad, m); r = 0.76 m as in Fig. 4."""
    stop_stiffness: tuple[float, float, float] = (20000.0, 20000.0, 50000.0)
    """End-stop stiffness (N·m/rad, N·m/rad, N/m)."""
    stop_damping: tuple[float, float, float] = (400.0, 400.0, 500.0)
    """End-stop damping (N·m·s/rad, N·m·s/rad, N·s/m)."""
    max_substep_s: float = 0.0005
    """Longest physics substep (s); a 1 ms control step is split into ceil(1 ms / this)."""
    brake: BrakeParams = field(default_factory=BrakeParams)
    motor: MotorParams = field(default_factory=MotorParams)
    sensors: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self) -> None:
        _all_finite(self)
        _positive(self, "linear_mass_kg", "yaw_inertia0_kgm2", "pitch_inertia0_kgm2",
                  "linear_friction_noise_cutoff_hz", "friction_alpha_spm")
        _non_negative(self, "moving_mass_kg", "linear_friction_noise_var_N2", "gravity_mps2")
        for name in ("coulomb_friction", "viscous_friction", "stop_stiffness", "stop_damping",
                     "q_min", "q_max", "q0"):
            if len(getattr(self, name)) != 3:
                raise ValueError(f"{name} must have 3 values (yaw, pitch, linear)")
        for name in ("coulomb_friction", "viscous_friction", "stop_damping"):
            if any(v < 0.0 for v in getattr(self, name)):
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if any(v <= 0.0 for v in self.stop_stiffness):
            raise ValueError(f"stop_stiffness must be > 0, got {self.stop_stiffness!r}")
        if max(self.coulomb_friction[:2]) >= 2.0:
            raise ValueError("revolute Coulomb friction must stay below 2 N·m (paper 2.1)")
        if not all(lo < hi for lo, hi in zip(self.q_min, self.q_max, strict=True)):
            raise ValueError(f"q_min must be below q_max: {self.q_min} vs {self.q_max}")
        if self.q_min[2] <= 0.0:
            raise ValueError("r_min (q_min[2]) must be > 0 m")
        if not (-math.pi / 2 < self.q_min[1] and self.q_max[1] < math.pi / 2):
            raise ValueError("pitch limits must stay inside (-pi/2, pi/2)")
        if not all(lo <= v <= hi for lo, v, hi in zip(self.q_min, self.q0, self.q_max,
                                                      strict=True)):
            raise ValueError(f"q0 {self.q0} must lie inside the workspace")
        if not 0.0 < self.max_substep_s <= 0.001:
            raise ValueError("max_substep_s must be in (0, 1 ms]: physics runs at >= 1 kHz")


@dataclass(frozen=True)
class TrajectoryParams:
    """The on-screen target ("oscillating dot", paper 4.1): a sinusoid along one joint axis.

    Joint-space target ``q_c + amplitude · sin ψ(t) · e_axis`` mapped to Cartesian. The frequency
    may sweep smoothly between ``frequency_hz`` and ``sweep_to_hz`` with period ``sweep_period_s``
    (the friction-identification protocol's "back and forth at varying speeds", paper 2.2).
    """

    axis: Literal["yaw", "pitch", "linear"] = "pitch"
    """Joint along which the dot oscillates."""
    centre: tuple[float, float, float] = (0.0, 0.0, 0.76)
    """Centre configuration (rad, rad, m); r = 0.76 m for the pitch trials (Fig. 4)."""
    amplitude: float = 0.30
    """Amplitude (rad for yaw/pitch, m for linear)."""
    frequency_hz: float = 0.3
    """Oscillation frequency (Hz), the sweep's start."""
    sweep_to_hz: float = 0.3
    """Sweep end frequency (Hz); equal to frequency_hz for a pure sinusoid."""
    sweep_period_s: float = 20.0
    """Period of the raised-cosine frequency sweep f0 → f1 → f0 (s)."""

    def __post_init__(self) -> None:
        _all_finite(self)
        if self.axis not in ("yaw", "pitch", "linear"):
            raise ValueError(f"axis must be yaw, pitch or linear, got {self.axis!r}")
        if len(self.centre) != 3:
            raise ValueError("centre must have 3 values")
        _non_negative(self, "amplitude")
        _positive(self, "frequency_hz", "sweep_to_hz", "sweep_period_s")
        if self.centre[2] <= 0.0:
            raise ValueError("centre r must be > 0 m")


@dataclass(frozen=True)
class OperatorParams:
    """The human hand: a bounded Cartesian spring-damper about a delayed view of the target."""

    stiffness_Npm: float = 400.0
    """Arm stiffness about the equilibrium point (N/m)."""
    damping_Nspm: float = 40.0
    """Arm damping relative to the equilibrium point's velocity (N·s/m)."""
    reaction_delay_s: float = 0.12
    """Visual reaction delay: the equilibrium point follows the target delayed by this (s)."""
    max_force_N: float = 60.0
    """Bound on the norm of the hand force (N)."""
    tremor_std_N: float = 0.3
    """Stationary std of the band-limited tremor per Cartesian axis (N)."""
    tremor_cutoff_hz: float = 10.0
    """Cut-off of the first-order low-pass that shapes the tremor (Hz)."""
    tremor_sample_s: float = 0.001
    """Grid on which the tremor is generated (s); the tremor is a function of t only."""

    def __post_init__(self) -> None:
        _all_finite(self)
        _non_negative(self, "stiffness_Npm", "damping_Nspm", "reaction_delay_s", "tremor_std_N")
        _positive(self, "max_force_N", "tremor_cutoff_hz", "tremor_sample_s")
        if self.reaction_delay_s > 1.0:
            raise ValueError("reaction_delay_s must be <= 1 s")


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
