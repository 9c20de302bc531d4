"""Validated parameters of the interaction controller (no ROS import).

Defaults are the paper's: Table III gains, Table I friction estimates, δ = 3 (Sec. 2.3), Kc at the
passivity bound (6), m = 3.56 kg (Sec. 2.2). They must equal ``config/controller.yaml`` (node
``bam_controller``, ``ros__parameters``); a test checks it. Field names are the flat ROS parameter
names of that file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from bam_control.passivity import kc_bound
from bam_msgs_py.names import NodeNames
from bam_msgs_py.settings import SettingsError, build, load_yaml, merge, ros_parameters

__all__ = ["ControllerParams", "SettingsError"]

Vec3 = tuple[float, float, float]

_KC_BOUND_TOL = 5e-4
"""Kc may exceed the computed bound by this much: the paper quotes the bound to 3 decimals
(0.704 for an exact 0.70416), so a rounded published value must not be rejected."""


_D = {
    "mode": '"on": interaction control (10)-(12) with compensation; "off": the paper\'s open loop '
            "(Sec. 4.1), brakes at Kb·|Jᵀ f_ve|, motor 0, no compensation",
    "kp": "Kp of (10), Table III (dimensionless)",
    "ki": "Ki of (10), Table III",
    "kis": "Kis of (11.b), Table III; the paper requires Kis >= Kp·Ki",
    "eta": "η of (11.a), Table III: band [η, 1+η]·|Jᵀ f_ve|, each in [0, 1]",
    "delta": "effort bound δ of the hybrid switch (9)",
    "kc": "compensation gain Kc of (2), in (0, 1]; default the passivity bound (6)",
    "fc_hat": "Coulomb estimate F̂c of (1), Table I",
    "b_hat": "viscous estimate B̂ of (1), Table I",
    "alpha": "sigmoid slope α of (1), Table I",
    "sigma2": "residual variance σ² of F_tot − F̂_tot, Table I",
    "mass_kg": "effective mass m of linear joint + end effector, Sec. 2.2",
    "gravity_mps2": "g of (8)/(12)",
    "kb_yaw": "Kb yaw: brake N·m per joint N·m (cable drive 120:1)",
    "kb_pitch": "Kb pitch: brake N·m per joint N·m (cable drive 120:1)",
    "kb_linear_m": "Kb linear of (9.b): brake N·m per belt N (pulley radius)",
    "km_m": "Km of (9.a): motor N·m per N (pulley radius / 4:1 gear)",
    "motor_torque_limit_nm": "motor torque clamp (> 0)",
    "brake_torque_limit_nm": "brake torque clamps yaw, pitch, linear (> 0); Placid B15 ≈ 15 lb·in",
    "free_threshold": "free mode on joint i when u_i·(Jᵀ A f_u)_i >= this (Sec. 3.2: 0); >= 0",
    "ve_timeout_s": "the node treats f_ve older than this as absent (free motion)",
    "sensor_timeout_s": "the node commands a safe state when sensors are older than this",
    "allow_kc_above_bound": "accept Kc above the passivity bound (6) (paper: 0.9 was usable)",
    "enable_ramp_s": "on enable, brake and motor commands ramp in over this time (0 = step)",
    "release_rule": '"paper": free mode per joint when u_i·(Jᵀ A f_u)_i >= free_threshold '
                    '(Sec. 3.2); "filtered": low-pass filtered user force with engage/release '
                    "hysteresis and a dwell time (beyond the paper, see interaction_controller)",
    "release_tau_s": '"filtered" rule: time constant of the first-order low-pass on the user force',
    "release_engage_n": '"filtered" rule: a free joint re-engages when the filtered force pushing '
                        "against the VE force rises to this (Cartesian N along the joint "
                        "direction)",
    "release_release_n": '"filtered" rule: an engaged joint releases once the filtered force has '
                         "stayed <= this for release_dwell_s (N; negative = the user pulls away); "
                         "must be < release_engage_n",
    "release_dwell_s": '"filtered" rule: time below release_release_n before the joint releases',
    "gain_schedule": '"none": Table III gains everywhere; "inertia": Kp of yaw/pitch scaled by '
                     "I_i(q_ref)/I_i(q), the parallel-axis inertia ratio (beyond the paper, "
                     "Sec. 5)",
    "schedule_ref_radius_m": "radius r_ref at which the scheduled gains equal Table III "
                             "(Fig. 4 trials: 0.76 m)",
    "schedule_yaw_inertia0_kgm2": "controller's estimate of the yaw inertia at r = 0 (scheduling)",
    "schedule_pitch_inertia0_kgm2": "controller's estimate of the pitch inertia at r = 0 "
                                    "(scheduling)",
    "schedule_mass_kg": "controller's estimate of the moving point mass at the grip (parallel-axis "
                        "term m r², scheduling)",
    "schedule_ratio_min": "lower clamp of the scheduled inertia ratio (> 0)",
    "schedule_ratio_max": "upper clamp of the scheduled inertia ratio (1 = never above Table III)",
}
"""Description of every parameter (ROS ParameterDescriptor text; units in the metadata)."""


def _meta(name: str, unit: str = "") -> dict[str, str]:
    """Field metadata for bam_msgs_py's ROS parameter binding (description, unit)."""
    return {"description": _D[name], "unit": unit} if unit else {"description": _D[name]}


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Parameters of the interaction controller (10)-(12), the friction compensator (2) and the
    hybrid switch (9). Units are in the names or below; joint vectors are (yaw, pitch, linear).

    Raises :class:`ValueError` (a :class:`SettingsError` when built from a mapping) naming the
    offending field when a value is out of range. Each field's description and unit are in its
    metadata (see ``_D``) for the node's ROS ParameterDescriptors.
    """

    mode: Literal["on", "off"] = field(default="on", metadata=_meta("mode"))
    kp: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_meta("kp"))
    ki: Vec3 = field(default=(5.0, 5.0, 10.0), metadata=_meta("ki", "1/s"))
    kis: Vec3 = field(default=(6.0, 6.0, 11.0), metadata=_meta("kis", "1/s"))
    eta: Vec3 = field(default=(0.25, 0.75, 0.25), metadata=_meta("eta"))
    delta: float = field(default=3.0, metadata=_meta("delta", "N²"))
    kc: float = field(default=0.704, metadata=_meta("kc"))
    fc_hat: float = field(default=15.81, metadata=_meta("fc_hat", "N"))
    b_hat: float = field(default=7.59, metadata=_meta("b_hat", "N·s/m"))
    alpha: float = field(default=19.72, metadata=_meta("alpha", "s/m"))
    sigma2: float = field(default=5.47, metadata=_meta("sigma2", "N²"))
    mass_kg: float = field(default=3.56, metadata=_meta("mass_kg", "kg"))
    gravity_mps2: float = field(default=9.81, metadata=_meta("gravity_mps2", "m/s²"))
    kb_yaw: float = field(default=1.0 / 120.0, metadata=_meta("kb_yaw", "N·m/N·m"))
    kb_pitch: float = field(default=1.0 / 120.0, metadata=_meta("kb_pitch", "N·m/N·m"))
    kb_linear_m: float = field(default=0.0085, metadata=_meta("kb_linear_m", "m"))
    km_m: float = field(default=0.002125, metadata=_meta("km_m", "m"))
    motor_torque_limit_nm: float = field(default=0.13,
                                         metadata=_meta("motor_torque_limit_nm", "N·m"))
    brake_torque_limit_nm: Vec3 = field(default=(1.69, 1.69, 1.69),
                                        metadata=_meta("brake_torque_limit_nm", "N·m"))
    free_threshold: float = field(default=0.0, metadata=_meta(
        "free_threshold", "N²·m² (yaw, pitch), N² (linear)"))
    ve_timeout_s: float = field(default=0.05, metadata=_meta("ve_timeout_s", "s"))
    sensor_timeout_s: float = field(default=0.02, metadata=_meta("sensor_timeout_s", "s"))
    allow_kc_above_bound: bool = field(default=False, metadata=_meta("allow_kc_above_bound"))
    enable_ramp_s: float = field(default=0.5, metadata=_meta("enable_ramp_s", "s"))
    release_rule: Literal["paper", "filtered"] = field(default="paper",
                                                       metadata=_meta("release_rule"))
    release_tau_s: float = field(default=0.01, metadata=_meta("release_tau_s", "s"))
    release_engage_n: float = field(default=2.0, metadata=_meta("release_engage_n", "N"))
    release_release_n: float = field(default=-0.5, metadata=_meta("release_release_n", "N"))
    release_dwell_s: float = field(default=0.01, metadata=_meta("release_dwell_s", "s"))
    gain_schedule: Literal["none", "inertia"] = field(default="none",
                                                      metadata=_meta("gain_schedule"))
    schedule_ref_radius_m: float = field(default=0.76, metadata=_meta("schedule_ref_radius_m", "m"))
    schedule_yaw_inertia0_kgm2: float = field(default=0.6, metadata=_meta(
        "schedule_yaw_inertia0_kgm2", "kg·m²"))
    schedule_pitch_inertia0_kgm2: float = field(default=0.5, metadata=_meta(
        "schedule_pitch_inertia0_kgm2", "kg·m²"))
    schedule_mass_kg: float = field(default=3.56, metadata=_meta("schedule_mass_kg", "kg"))
    schedule_ratio_min: float = field(default=0.2, metadata=_meta("schedule_ratio_min"))
    schedule_ratio_max: float = field(default=1.0, metadata=_meta("schedule_ratio_max"))

    def __post_init__(self) -> None:
        """Normalise vectors to float tuples and check every range (Table III, (6), (9), (11))."""
        errors: list[str] = []
        for name in ("kp", "ki", "kis", "eta", "brake_torque_limit_nm"):
            value = getattr(self, name)
            try:
                vec = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected 3 numbers, got {value!r}") from None
            if len(vec) != 3:
                raise ValueError(f"{name}: expected 3 values (yaw, pitch, linear), got {len(vec)}")
            object.__setattr__(self, name, vec)
        scalars = ("delta", "kc", "fc_hat", "b_hat", "alpha", "sigma2", "mass_kg", "gravity_mps2",
                   "kb_yaw", "kb_pitch", "kb_linear_m", "km_m", "motor_torque_limit_nm",
                   "free_threshold", "ve_timeout_s", "sensor_timeout_s", "enable_ramp_s",
                   "release_tau_s", "release_engage_n", "release_release_n", "release_dwell_s",
                   "schedule_ref_radius_m", "schedule_yaw_inertia0_kgm2",
                   "schedule_pitch_inertia0_kgm2", "schedule_mass_kg", "schedule_ratio_min",
                   "schedule_ratio_max")
        for name in scalars:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in (*scalars, "kp", "ki", "kis", "eta", "brake_torque_limit_nm"):
            value = getattr(self, name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{name}: must be finite, got {value!r}")
        if self.mode not in ("on", "off"):
            errors.append(f"mode: must be 'on' or 'off', got {self.mode!r}")
        if self.release_rule not in ("paper", "filtered"):
            errors.append(f"release_rule: must be 'paper' or 'filtered', got {self.release_rule!r}")
        if self.gain_schedule not in ("none", "inertia"):
            errors.append(f"gain_schedule: must be 'none' or 'inertia', got {self.gain_schedule!r}")
        if self.release_release_n >= self.release_engage_n:
            errors.append(f"release_release_n: must be < release_engage_n (hysteresis), got "
                          f"{self.release_release_n} >= {self.release_engage_n}")
        for name in ("schedule_ref_radius_m", "schedule_mass_kg", "schedule_ratio_min"):
            if getattr(self, name) <= 0.0:
                errors.append(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.schedule_ratio_max < self.schedule_ratio_min:
            errors.append(f"schedule_ratio_max: must be >= schedule_ratio_min, got "
                          f"{self.schedule_ratio_max} < {self.schedule_ratio_min}")
        if not isinstance(self.allow_kc_above_bound, bool):
            errors.append(f"allow_kc_above_bound: expected true/false, got "
                          f"{self.allow_kc_above_bound!r}")
        for name in ("kp", "ki", "kis"):
            if any(v < 0.0 for v in getattr(self, name)):
                errors.append(f"{name}: gains must be >= 0, got {getattr(self, name)}")
        if any(not 0.0 <= v <= 1.0 for v in self.eta):
            errors.append(f"eta: each value must be in [0, 1] (11.a), got {self.eta}")
        for i, joint in enumerate(("yaw", "pitch", "linear")):
            need = self.kp[i] * self.ki[i]
            if self.kis[i] < need * (1.0 - 1e-12):  # tolerate float rounding of Kp·Ki
                errors.append(f"kis: {joint} Kis={self.kis[i]} < Kp·Ki={need} (the paper requires "
                              "Kis >= Kp·Ki, Sec. 3.2)")
        if self.delta < 0.0:
            errors.append(f"delta: effort bound of (9) must be >= 0 N², got {self.delta}")
        if not 0.0 < self.kc <= 1.0:
            errors.append(f"kc: must be in (0, 1] (Kc > 1 runs away, Sec. 2.3), got {self.kc}")
        for name in ("fc_hat", "alpha", "mass_kg", "kb_yaw", "kb_pitch", "kb_linear_m", "km_m",
                     "motor_torque_limit_nm", "ve_timeout_s", "sensor_timeout_s"):
            if getattr(self, name) <= 0.0:
                errors.append(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("b_hat", "sigma2", "gravity_mps2", "free_threshold", "enable_ramp_s",
                     "release_tau_s", "release_dwell_s", "schedule_yaw_inertia0_kgm2",
                     "schedule_pitch_inertia0_kgm2"):
            if getattr(self, name) < 0.0:
                errors.append(f"{name}: must be >= 0, got {getattr(self, name)}")
        if any(v <= 0.0 for v in self.brake_torque_limit_nm):
            errors.append(f"brake_torque_limit_nm: must be > 0, got {self.brake_torque_limit_nm}")
        if not errors and not self.allow_kc_above_bound:
            bound = self.kc_bound
            if self.kc > bound + _KC_BOUND_TOL:
                errors.append(
                    f"kc: {self.kc} exceeds the passivity bound (6) 1 - 2σ/F̂c = {bound:.4f} "
                    f"(fc_hat={self.fc_hat} N, sigma2={self.sigma2} N²); set "
                    "allow_kc_above_bound: true to accept it")
        if errors:
            raise ValueError("; ".join(errors))

    @property
    def kc_bound(self) -> float:
        """Passivity bound (6) of the friction estimates: 1 − 2σ/F̂c (dimensionless)."""
        return kc_bound(self.fc_hat, self.sigma2)

    def with_changes(self, **changes: Any) -> ControllerParams:
        """A validated copy with ``changes`` applied (ROS parameter names; lists become tuples).

        Raises :class:`SettingsError` (a ValueError) naming the key; ``self`` is unchanged, so a
        node can reject a bad runtime parameter change and keep the old value."""
        return merge(self, changes)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ControllerParams:
        """Defaults updated by a ``ros__parameters`` mapping; unknown keys raise SettingsError."""
        return build(cls, mapping)

    @classmethod
    def from_ros_params_file(
        cls, path: str | Path, node_name: str = NodeNames.CONTROLLER
    ) -> ControllerParams:
        """Load ``path`` (a ROS 2 params file) section ``node_name: ros__parameters:``."""
        document = load_yaml(path)
        try:
            return cls.from_mapping(ros_parameters(document, node_name))
        except SettingsError as exc:
            raise SettingsError(f"{path}: {exc}") from exc

    @classmethod
    def default_file(cls) -> ControllerParams:
        """Load the project's ``config/controller.yaml``."""
        from bam_msgs_py.config import config_file

        return cls.from_ros_params_file(config_file("controller.yaml"))

    def to_ros_parameters(self) -> dict[str, Any]:
        """Flat ``{name: value}`` (lists for vectors), as in the ros__parameters section."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}
