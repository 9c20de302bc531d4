"""Validated parameters of the interaction controller (no ROS import).

Defaults are the paper's — δ = 3 (Sec. 2.3), Kc at the passivity bound (6), η of Table III, its
release rule — except the PI gains (Kp 3, 3, 5,
Ki 10, Kis 31, 31, 51; Table III: 1/1/1, 5/5/10, 6/6/11), the brake-gain observer on the linear
axis, the inertia band and the free-mode gate while decelerating, the hysteresis compensation
on the revolute brakes and the static-friction assist on the linear axis, chosen on the
calibrated simulated brakes (README, "The paper, reproduced"); the paper's values stay a config
change away (:meth:`ControllerParams.paper`). The device's values — the Table I friction
estimates, the masses, gearings and torque clamps — default to the device description
(``config/device.yaml``, :func:`bam_msgs_py.device.device_description`), which
``config/controller.yaml`` does not restate; every other default equals that file (node
``bam_controller``, ``ros__parameters``); a test checks both. Field names are the flat ROS
parameter names of that file.

Over 500 lines because it is the one spec of the controller's ~60 parameters (default, unit,
range, description: the validation, the ROS descriptors and docs/CONFIG.md all come from it),
and the cross-field rules that only hold together; the stages that read them are in their own
modules (docs/CONTROLLER.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from bam_control.paper_tables import TABLE3
from bam_control.passivity import KC_BOUND_TOL, kc_bound
from bam_msgs_py.device import device_description
from bam_msgs_py.names import NodeNames
from bam_msgs_py.param_spec import check_fields, spec
from bam_msgs_py.protections import Weakening
from bam_msgs_py.settings import SettingsError, build, load_yaml, merge, ros_parameters

__all__ = ["FREE_SPEED_ALWAYS", "PAPER_CONTROLLER", "ControllerParams", "SettingsError"]

Vec3 = tuple[float, float, float]

_KC_RULE = (
    "at most the passivity bound (6) 1 - 2σ/F̂c of fc_hat_n and sigma2_n2 (+0.0005 for the "
    "paper's rounding), unless allow_kc_above_bound"
)
_FILTERED = '"filtered" release rule: '
_DEVICE = device_description()


FREE_SPEED_ALWAYS = 100.0
"""``free_speed_mps`` at this value (its maximum) never holds free mode off: the paper's rule."""

PAPER_CONTROLLER: dict[str, Any] = {
    **TABLE3,
    "release_rule": "paper",
    "free_speed_mps": FREE_SPEED_ALWAYS,
    "brake_gain_tau_s": (0.0, 0.0, 0.0),
    "brake_hysteresis_nm": (0.0, 0.0, 0.0),
    "fallback_tau_s": (0.0, 0.0, 0.0),
    "inertia_band_gain": (0.0, 0.0, 0.0),
    "inertia_ff_gain": 0.0,
    "gain_schedule": "none",
    "fs_hat_n": 0.0,
}
"""The fields in which the paper's controller (Table III, Sec. 3.2) differs from ours or could:
:meth:`ControllerParams.paper`."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Parameters of the interaction controller (10)-(12), the friction compensator (2) and the
    hybrid switch (9). Joint vectors are (yaw, pitch, linear).

    Each field is its own spec (:func:`bam_msgs_py.param_spec.spec`: default, description, unit,
    range, read-only), which the controller node publishes as ParameterDescriptors and
    docs/CONFIG.md lists. Construction checks every field against it and then the cross-field
    rules; a refusal is a :class:`ValueError` (a :class:`SettingsError` when built from a
    mapping) naming the field and the bound. Ranges without a bound in the paper are physical
    limits of the BAM far outside any use (e.g. gains ≤ 100, times ≤ 10 s).
    """

    mode: Literal["on", "off"] = spec(
        "on",
        '"on": interaction control (10)-(12) with compensation; "off": the paper\'s open '
        "loop (Sec. 4.1), brakes at Kb·|Jᵀ f_ve|, motor 0, no compensation",
    )
    mode_switch_after_s: float = spec(
        0.0,
        "a change of mode takes effect at the first sample stamped after this device time "
        "(the samples' clock: sim time in lockstep, ROS time in real time), so a switch "
        "scheduled ahead lands on one sample whenever it was asked; 0 = the next sample",
        unit="s",
        range=(0.0, 1e10),
    )
    restart_after_s: float = spec(
        0.0,
        "the controller's dynamic state starts over as at start-up (integrators, free-mode "
        "flags, release filter, brake-gain estimates, inverse plays; the enable ramp ramps in) "
        "at the first sample stamped after this device time, if still ahead: a study's trial "
        "start; 0 = never",
        unit="s",
        range=(0.0, 1e10),
    )
    kp: Vec3 = spec(
        (3.0, 3.2, 5.0),
        "Kp of (10); Table III has 1, 1, 1 (retuned for the calibrated brakes, README)",
        range=(0.0, 100.0),
    )
    ki: Vec3 = spec(
        (10.0, 9.75, 10.0),
        "Ki of (10); Table III has 5, 5, 10",
        unit="1/s",
        range=(0.0, 1000.0),
    )
    kis: Vec3 = spec(
        (31.0, 33.0, 51.0),
        "Kis of (11.b); Table III has 6, 6, 11",
        unit="1/s",
        range=(0.0, 1e5),
        constraints="kis >= kp·ki on every joint (Sec. 3.2)",
    )
    eta: Vec3 = spec(
        (0.25, 0.76, 0.25), "η of (11.a), Table III: band [η, 1+η]·|Jᵀ f_ve|", range=(0.0, 1.0)
    )
    delta: float = spec(
        3.0, "effort bound δ of the hybrid switch (9) (Sec. 2.3)", unit="N²", range=(0.0, 1e4)
    )
    kc: float = spec(
        0.704,
        "compensation gain Kc of (2); default the passivity bound (6); Kc > 1 runs away (Sec. 2.3)",
        range=(0.0, 1.0),
        lo_open=True,
        constraints=_KC_RULE,
    )
    fc_hat_n: float = spec(
        _DEVICE.fc_hat_n,
        "Coulomb estimate F̂c of (1), Table I",
        unit="N",
        range=(0.0, 500.0),
        lo_open=True,
    )
    b_hat_nspm: float = spec(
        _DEVICE.b_hat_nspm, "viscous estimate B̂ of (1), Table I", unit="N·s/m", range=(0.0, 500.0)
    )
    alpha_spm: float = spec(
        _DEVICE.alpha_spm,
        "sigmoid slope α of (1), Table I",
        unit="s/m",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    sigma2_n2: float = spec(
        _DEVICE.sigma2_n2,
        "residual variance σ² of F_tot − F̂_tot (4), (6), Table I",
        unit="N²",
        range=(0.0, 1e4),
    )
    fs_hat_n: float = spec(
        12.25,
        "breakaway force F̂s of the linear joint at rest (beyond the paper: model (1) is 0 at "
        "ṙ = 0), identified at the reversals of the friction trial "
        "(bam_control.identification.identify_breakaway); 0 = no static-friction assist, the paper",
        unit="N",
        range=(0.0, 500.0),
    )
    static_gain: float = spec(
        0.71,
        "gain K_s of the static-friction assist K_s·F̂s (bam_control.friction."
        "static_friction_assist); at most the identified bound 1 − 2σ_s/F̂s",
        range=(0.0, 1.0),
    )
    static_speed_mps: float = spec(
        0.01,
        "the static-friction assist fades out linearly by this linear speed |ṙ|",
        unit="m/s",
        range=(0.0, 1.0),
        lo_open=True,
    )
    static_band_n: float = spec(
        2.0,
        "user push along r that gets the whole static-friction assist (a smaller one gets its "
        "share)",
        unit="N",
        range=(0.0, 100.0),
        lo_open=True,
    )
    mass_kg: float = spec(
        _DEVICE.linear_mass_kg,
        "effective mass m of linear joint + end effector, Sec. 2.2 and (8)",
        unit="kg",
        range=(0.0, 100.0),
        lo_open=True,
    )
    gravity_mps2: float = spec(9.81, "g of (8)/(12)", unit="m/s²", range=(0.0, 20.0))
    kb_yaw: float = spec(
        _DEVICE.kb_yaw,
        "Kb yaw of (9): brake N·m per joint N·m (cable drive 120:1)",
        unit="N·m/N·m",
        range=(0.0, 1.0),
        lo_open=True,
    )
    kb_pitch: float = spec(
        _DEVICE.kb_pitch,
        "Kb pitch of (9): brake N·m per joint N·m (cable drive 120:1)",
        unit="N·m/N·m",
        range=(0.0, 1.0),
        lo_open=True,
    )
    kb_linear_m: float = spec(
        _DEVICE.kb_linear_m,
        "Kb linear of (9.b): brake N·m per belt N (pulley radius)",
        unit="m",
        range=(0.0, 1.0),
        lo_open=True,
    )
    km_m: float = spec(
        _DEVICE.km_m,
        "Km of (9.a): motor N·m per N (pulley radius / 4:1 gear)",
        unit="m",
        range=(0.0, 1.0),
        lo_open=True,
    )
    motor_torque_limit_nm: float = spec(
        _DEVICE.motor_torque_limit_nm,
        "motor torque clamp (Faulhaber 3257)",
        unit="N·m",
        range=(0.0, 10.0),
        lo_open=True,
    )
    brake_torque_limit_nm: Vec3 = spec(
        _DEVICE.brake_torque_limit_nm,
        "brake torque clamps yaw, pitch, linear (Placid B15 ≈ 15 lb·in)",
        unit="N·m",
        range=(0.0, 100.0),
        lo_open=True,
    )
    free_threshold: float = spec(
        0.0,
        "free mode on joint i when u_i·(Jᵀ A f_u)_i >= this (Sec. 3.2: 0; 1e9 = never free)",
        unit="N²·m² (yaw, pitch), N² (linear)",
        range=(0.0, 1e9),
    )
    ve_timeout_s: float = spec(
        0.05,
        "the node treats f_ve older than this as absent (free motion)",
        unit="s",
        range=(0.0, 10.0),
        lo_open=True,
    )
    assembly: Literal["auto", "same_sample", "newest_ve"] = spec(
        "auto",
        'which inputs a step waits for: "same_sample": the joint state, wrench and f_ve of one '
        'sample (reproducible); "newest_ve": joint state and wrench, with the newest f_ve at '
        'most ve_timeout_s old (no wait for the VE: real time); "auto": same_sample on '
        "simulated time (lockstep), newest_ve in real time (bam_control.sample_assembler)",
    )
    sensor_timeout_s: float = spec(
        0.02,
        "the node commands nothing (stale) when sensors are older than this",
        unit="s",
        range=(0.0, 10.0),
        lo_open=True,
    )
    allow_kc_above_bound: bool = spec(
        False,
        "accept Kc above the passivity bound (6) (paper: 0.9 was usable); at start-up only: "
        "a design decision of the session, said loudly and recorded, never a runtime switch",
        read_only=True,
    )
    enable_ramp_s: float = spec(
        0.5,
        "on enable, brake and motor commands ramp in over this time (0 = step)",
        unit="s",
        range=(0.0, 60.0),
    )
    release_rule: Literal["paper", "filtered"] = spec(
        "paper",
        '"paper": free mode per joint when u_i·(Jᵀ A f_u)_i >= free_threshold '
        '(Sec. 3.2); "filtered": low-pass filtered user force with engage/release hysteresis '
        "and a dwell time (beyond the paper, docs/CONTROLLER.md)",
    )
    release_tau_s: float = spec(
        0.01,
        _FILTERED + "time constant of the first-order low-pass on the user force",
        unit="s",
        range=(0.0, 10.0),
    )
    release_engage_n: float = spec(
        2.0,
        _FILTERED + "a free joint re-engages when the filtered "
        "force pushing against the VE force rises to this (Cartesian "
        "N along the joint direction)",
        unit="N",
        range=(-1000.0, 1000.0),
    )
    release_release_n: float = spec(
        -0.5,
        _FILTERED + "an engaged joint releases once the "
        "filtered force has stayed <= this for release_dwell_s "
        "(negative = the user pulls away)",
        unit="N",
        range=(-1000.0, 1000.0),
        constraints="release_release_n < release_engage_n",
    )
    release_dwell_s: float = spec(
        0.01,
        _FILTERED + "time below release_release_n before the joint releases",
        unit="s",
        range=(0.0, 10.0),
    )
    free_speed_mps: float = spec(
        0.05,
        "free mode (either release rule) is held off while the joint decelerates faster than "
        "this Cartesian speed |q̇_i|·s_i (beyond the paper; 100 = never held off, the paper's "
        "Sec. 3.2)",
        unit="m/s",
        range=(0.0, FREE_SPEED_ALWAYS),
    )
    brake_gain_tau_s: Vec3 = spec(
        (0.0, 0.0, 0.25),
        "per joint: time constant of the brake-gain observer that learns the fraction of the "
        "table torque the brake renders (beyond the paper; 0 = off: the table is taken as right)",
        unit="s",
        range=(0.0, 1000.0),
    )
    brake_gain_min_speed_mps: float = spec(
        0.05,
        "brake-gain observer: learn only while the joint moves faster than this (Cartesian)",
        unit="m/s",
        range=(0.0, 10.0),
    )
    brake_gain_floor_n: float = spec(
        5.0,
        "brake-gain observer: force floor of its normalized step (no division by ~0)",
        unit="N",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    brake_gain_range: tuple[float, float] = spec(
        (0.1, 2.0),
        "brake-gain observer: clamp of the estimates ĝ (min, max)",
        range=(0.01, 100.0),
        constraints="min < max",
    )
    fallback_tau_s: Vec3 = spec(
        (9.06, 9.06, 0.0),
        "per joint: time constant of the open-loop fallback's brake-rendering residual, the "
        "low-passed excess of the resistance rendered over the one asked relative to the VE's; "
        "past fallback_onset the command blends towards the open loop's Kb·|Jᵀ f_ve| (beyond "
        "the paper, bam_control.open_loop_fallback; 0 = off, the paper)",
        unit="s",
        range=(0.0, 100.0),
    )
    fallback_onset: float = spec(
        0.426,
        "open-loop fallback: residual at which the blend towards the open loop starts",
        range=(0.0, 100.0),
    )
    fallback_full: float = spec(
        0.536,
        "open-loop fallback: residual at which the command is the open loop's",
        range=(0.0, 100.0),
        lo_open=True,
        constraints="fallback_full > fallback_onset",
    )
    fallback_start: float = spec(
        1.0,
        "open-loop fallback: the residual a brake not yet seen to render starts at (start-up, "
        "restart), as a fraction of fallback_full: 1 = fallback_full, the open loop's command; "
        "0 = no evidence, the closed loop's command until the residual rises",
        range=(0.0, 1.0),
    )
    fallback_entry_s: float = spec(
        0.15,
        "open-loop fallback: after each entry (a joint's Jᵀ f_ve from 0 to ≠ 0 after "
        "fallback_entry_after_s of free space) the joint keeps the closed loop's command for "
        "this long, its residual not updated: the loop renders a wall's entry at once, the open "
        "loop's Kb·|Jᵀ f_ve| only as the penetration grows (0 = off)",
        unit="s",
        range=(0.0, 10.0),
    )
    fallback_entry_after_s: float = spec(
        0.05,
        "open-loop fallback: the free space (Jᵀ f_ve = 0 or no VE) before a contact that makes "
        "it an entry; a field that acts from the first motion, or a start in contact, has none",
        unit="s",
        range=(0.0, 10.0),
    )
    fallback_floor_n: float = spec(
        5.0,
        "open-loop fallback: force floor of the residual's normalization (no division by ~0)",
        unit="N",
        range=(0.0, 1000.0),
        lo_open=True,
    )
    inertia_ff_gain: float = spec(
        0.0,
        "fraction of the arm's inertia M̂(q) q̈ added to the feed-forward (beyond the paper, "
        "Sec. 5's model-based observer; 0 = the paper's (10))",
        range=(0.0, 2.0),
    )
    brake_hysteresis_nm: Vec3 = spec(
        (0.025, 0.025, 0.0),
        "per brake: half-width w of the inverse play that compensates the brake's magnetic "
        "hysteresis on its command, torque at the brake shaft in table units (beyond the paper, "
        "Sec. 3: the brakes 'exhibit hysteresis'; bam_control.brake_hysteresis; 0 = off)",
        unit="N·m",
        range=(0.0, 1.0),
    )
    inertia_band_gain: Vec3 = spec(
        (1.0, 1.25, 1.0),
        "per joint: fraction g of the arm's inertia effort M̂(q)|q̈| by which the dynamic "
        "saturation (11.a) is widened: upper edge (1+η)(|τ_ve| + g M̂|q̈|) while the joint "
        "decelerates, lower edge η·max(0, |τ_ve| − g M̂|q̈|) while it accelerates (beyond the "
        "paper, Sec. 4.2; 0 = the paper's band)",
        range=(0.0, 5.0),
    )
    derivative_filter_hz: float = spec(
        15.0,
        "bandwidth of the state-variable differentiator giving q̈ (inertia feed-forward, "
        "inertia band, free-mode gate)",
        unit="Hz",
        range=(0.1, 500.0),
    )
    gain_schedule: Literal["none", "inertia"] = spec(
        "none",
        '"none": Table III gains everywhere; "inertia": Kp of yaw/pitch scaled by '
        "I_i(q_ref)/I_i(q), the parallel-axis inertia ratio (beyond the paper, Sec. 5)",
    )
    schedule_ref_radius_m: float = spec(
        0.76,
        "radius r_ref at which the scheduled gains equal Table III (Fig. 4 trials: 0.76 m)",
        unit="m",
        range=(0.0, 5.0),
        lo_open=True,
    )
    schedule_yaw_inertia0_kgm2: float = spec(
        0.6,
        "controller's estimate of the yaw inertia at r = 0 (scheduling)",
        unit="kg·m²",
        range=(0.0, 100.0),
    )
    schedule_pitch_inertia0_kgm2: float = spec(
        0.5,
        "controller's estimate of the pitch inertia at r = 0 (scheduling)",
        unit="kg·m²",
        range=(0.0, 100.0),
    )
    schedule_mass_kg: float = spec(
        _DEVICE.moving_mass_kg,
        "controller's estimate of the moving point mass at the "
        "grip (parallel-axis term m r², scheduling)",
        unit="kg",
        range=(0.0, 100.0),
        lo_open=True,
    )
    schedule_ratio_min: float = spec(
        0.2, "lower clamp of the scheduled inertia ratio", range=(0.0, 100.0), lo_open=True
    )
    schedule_ratio_max: float = spec(
        1.0,
        "upper clamp of the scheduled inertia ratio (1 = never above Table III)",
        range=(0.0, 100.0),
        lo_open=True,
        constraints="schedule_ratio_max >= schedule_ratio_min",
    )

    def __post_init__(self) -> None:
        """Check every field against its spec, then the rules between fields: Kis >= Kp·Ki
        (Sec. 3.2), Kc below the passivity bound (6), the release hysteresis, the schedule
        clamp."""
        check_fields(self)
        errors: list[str] = []
        if self.release_release_n >= self.release_engage_n:
            errors.append(
                f"release_release_n: must be < release_engage_n (hysteresis), got "
                f"{self.release_release_n} >= {self.release_engage_n}"
            )
        if self.brake_gain_range[0] >= self.brake_gain_range[1]:
            errors.append(f"brake_gain_range: min must be < max, got {self.brake_gain_range}")
        if self.fallback_full <= self.fallback_onset:
            errors.append(
                f"fallback_full: must be > fallback_onset, got {self.fallback_full} <= "
                f"{self.fallback_onset}"
            )
        if self.schedule_ratio_max < self.schedule_ratio_min:
            errors.append(
                f"schedule_ratio_max: must be >= schedule_ratio_min, got "
                f"{self.schedule_ratio_max} < {self.schedule_ratio_min}"
            )
        for i, joint in enumerate(("yaw", "pitch", "linear")):
            need = self.kp[i] * self.ki[i]
            if self.kis[i] < need * (1.0 - 1e-12):  # tolerate float rounding of Kp·Ki
                errors.append(
                    f"kis: {joint} Kis={self.kis[i]} < Kp·Ki={need} (the paper requires "
                    "Kis >= Kp·Ki, Sec. 3.2)"
                )
        if not errors and not self.allow_kc_above_bound:
            bound = self.kc_bound
            if self.kc > bound + KC_BOUND_TOL:
                errors.append(
                    f"kc: {self.kc} exceeds the passivity bound (6) 1 - 2σ/F̂c = {bound:.4f} "
                    f"(fc_hat_n={self.fc_hat_n} N, sigma2_n2={self.sigma2_n2} N²); set "
                    "allow_kc_above_bound: true to accept it"
                )
        if errors:
            raise ValueError("; ".join(errors))

    @property
    def kc_bound(self) -> float:
        """Passivity bound (6) of the friction estimates: 1 − 2σ/F̂c (dimensionless)."""
        return kc_bound(self.fc_hat_n, self.sigma2_n2)

    def weakenings(self) -> list[Weakening]:
        """The protections these settings weaken (:mod:`bam_msgs_py.protections`): the bound (6)
        on Kc lifted (and exceeded), the enable ramp off."""
        out = []
        bound = self.kc_bound
        if self.kc > bound + KC_BOUND_TOL:
            out.append(
                Weakening(
                    "passivity bound (6) on kc",
                    f"allow_kc_above_bound, kc = {self.kc:g} > 1 − 2σ/F̂c = {bound:.4f}",
                    "the compensator may cancel more friction than is certainly there (the "
                    "paper: marginal stability above the bound, runaway above 1); the driver's "
                    "guard still clamps the motor to its own guard.kc_max",
                )
            )
        elif self.allow_kc_above_bound:
            out.append(
                Weakening(
                    "passivity bound (6) on kc",
                    "allow_kc_above_bound = true",
                    f"kc is not checked against the bound {bound:.4f} for this session (kc = "
                    f"{self.kc:g}, within it for now)",
                )
            )
        if self.enable_ramp_s == 0.0:
            out.append(
                Weakening(
                    "enable ramp",
                    "enable_ramp_s = 0",
                    "compensation and force feedback step in on enable and on a mode change",
                )
            )
        return out

    def with_changes(self, **changes: Any) -> ControllerParams:
        """A validated copy with ``changes`` applied (ROS parameter names; lists become tuples).

        Raises :class:`SettingsError` (a ValueError) naming the key; ``self`` is unchanged, so a
        node can reject a bad runtime parameter change and keep the old value."""
        return merge(self, changes)

    @classmethod
    def paper(cls, **changes: Any) -> ControllerParams:
        """The paper's controller: Table III gains and η, its free-mode rule at every speed, no
        brake-gain observer, no inertia feed-forward, no gain schedule (the defaults otherwise);
        ``changes`` on top (validated)."""
        return cls(**{**PAPER_CONTROLLER, **changes})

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
        return {
            f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
            for f in dataclasses.fields(self)
        }
