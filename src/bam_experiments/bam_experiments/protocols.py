"""The paper's validation protocol on the simulated BAM (Sec. 2.2, 4.1-4.2; Tables I, II, IV).

Trials (settings: the ``protocol`` section of ``config/sim.yaml``; every key overridable):

* **friction** (Sec. 2.2, Tables I/II, linear axis only): the operator drives r back and forth
  following a frequency sweep. ``control="off"``: actuators off (brakes 0, no compensation) →
  identify (1) = Table I. ``control="on"``: the controller with no VE (friction + gravity
  compensation (2)/(8)/(9) only, Kc at the passivity bound 0.704) → identify = Table II.
  The identification input is (t, encoder r, tared F/T x) and m = the controller's mass
  ``mass_kg`` (the device description's ``linear_mass_kg``, config/device.yaml).
* **viscous** (Fig. 4): 44 N·s/m Cartesian viscosity along e_φ (pitch, r = 0.76 m) or e_r
  (linear); control "off" = the paper's open loop (controller mode "off"), "on" = (10)-(12).
* **coulomb** (Fig. 5): eq. (14) with C_ve(t) sinusoidal at 0.2 Hz on the tested axis only while
  the operator tracks a dot at another frequency (0.45 Hz).

Metrics (after discarding ``settle_s`` seconds: the operator first has to catch the dot and the
brakes/integrators to settle; ITAE is integrated with t0 = the start of the kept window):

* damping regression of the user's force A f_u on the grip velocity ṗ = J q̇ (measured:
  encoders + DriverCore's velocity estimate), both projected on the tested axis direction
  (e_φ or e_r at each sample): estimate ± SE (N·s/m), R²;
* force error e = (−f_ve − A f_u) · axis (N): what the hand should push minus what it pushes;
  RMS and ITAE = ∫ (t − t0)|e| dt (N·s²); for pitch also in joint units (×r: N·m, N·m·s²);
* free-motion residual (friction trials): mean |f_u,x| per speed bin, both directions.

The metric definitions live in :mod:`bam_experiments.analysis` (shared with bag analysis).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bam_control.friction import friction_model, sigmoid_coulomb
from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_experiments.analysis import (
    autocorr_inflation,
    axis_directions,
    field_metrics,
    friction_metrics,
)
from bam_experiments.closed_loop import Trace, run_closed_loop
from bam_msgs_py.settings import SettingsError, load_yaml, merge, to_dict
from bam_sim.params import SimParams, TrajectoryParams, default_sim_yaml, load_sim_params

__all__ = [
    "EXPERIMENTS",
    "Config",
    "TrialResult",
    "TrialSetup",
    "load_config",
    "run_trial",
    "trial_setup",
]

EXPERIMENTS = ("friction", "viscous", "coulomb")
OVERRIDE_SECTIONS = ("plant", "operator", "trajectory", "ve", "controller", "protocol")
_FREE_FORM = ("trajectory", "ve")  # protocol sub-mappings checked by their dataclasses instead


def _deep_merge(base: Any, override: Any, key: str, free: bool = False) -> Any:
    """``override`` merged into ``base``; unknown keys raise SettingsError (except free-form)."""
    if not isinstance(override, Mapping):
        return copy.deepcopy(override)
    if not isinstance(base, Mapping):
        raise SettingsError(f"{key}: expected a value, got a mapping")
    out = dict(base)
    for k, v in override.items():
        sub = f"{key}.{k}" if key else str(k)
        if k not in base:
            if not free:
                raise SettingsError(f"unknown key '{sub}' (known: {', '.join(sorted(base))})")
            out[k] = copy.deepcopy(v)
            continue
        out[k] = _deep_merge(base[k], v, sub, free or k in _FREE_FORM)
    return out


@dataclass(frozen=True)
class Config:
    """Everything a trial needs: the sim sections, protocol, VE overrides and controller params."""

    sim: SimParams
    trajectory: dict[str, Any]
    protocol: dict[str, Any]
    ve: dict[str, dict[str, Any]]
    controller: ControllerParams


def load_config(
    override: str | Path | Mapping[str, Any] | None = None, base: str | Path | None = None
) -> Config:
    """``config/sim.yaml`` (or ``base``) with ``override`` (a YAML file or mapping of any subset
    of plant, operator, trajectory, ve, controller, protocol) applied. Unknown keys anywhere raise
    :class:`SettingsError` naming the dotted key."""
    doc = load_yaml(base if base is not None else default_sim_yaml())
    doc.setdefault("ve", {})
    doc.setdefault("controller", {})
    if override is not None:
        ov = dict(override) if isinstance(override, Mapping) else load_yaml(override)
        for name in ov:
            if name not in OVERRIDE_SECTIONS:
                raise SettingsError(
                    f"unknown section '{name}' (known: {', '.join(OVERRIDE_SECTIONS)})"
                )
        for name in ("plant", "operator", "trajectory", "protocol"):
            if name in ov:
                doc[name] = _deep_merge(doc.get(name, {}), ov[name], name, free=name != "protocol")
        for name in ("ve", "controller"):
            if name in ov:
                if not isinstance(ov[name], Mapping):
                    raise SettingsError(f"{name}: expected a mapping")
                doc[name] = {**doc[name], **ov[name]}
    sim = load_sim_params(doc)  # validates plant/operator/trajectory
    for k in doc["ve"]:
        if k not in ("viscous", "coulomb"):
            raise SettingsError(f"unknown key 've.{k}' (known: coulomb, viscous)")
    controller = ControllerParams.default_file().with_changes(**doc["controller"])
    cfg = Config(
        sim=sim,
        trajectory=dict(doc.get("trajectory", {})),
        protocol=dict(doc["protocol"]),
        ve=dict(doc["ve"]),
        controller=controller,
    )
    for exp in EXPERIMENTS:  # fail early on a bad trial trajectory/VE, not mid-reproduce
        for axis in ("pitch", "linear"):
            if exp == "friction" and axis == "pitch":
                continue
            _trial_sim(cfg, exp, axis)
            if exp != "friction":
                _trial_ve(cfg, exp, axis)
    return cfg


def _trial_section(cfg: Config, experiment: str, axis: str) -> dict[str, Any]:
    sec = cfg.protocol[experiment]
    return sec if experiment == "friction" else sec[axis]


def _trial_sim(cfg: Config, experiment: str, axis: str) -> SimParams:
    traj = {**cfg.trajectory, **_trial_section(cfg, experiment, axis).get("trajectory", {})}
    tp = merge(TrajectoryParams(), traj, f"protocol.{experiment}.trajectory")
    return SimParams(plant=cfg.sim.plant, operator=cfg.sim.operator, trajectory=tp)


def _trial_ve(cfg: Config, experiment: str, axis: str) -> Any:
    from bam_virtual_env.registry import make_ve

    mapping = {**_trial_section(cfg, experiment, axis).get("ve", {}), **cfg.ve.get(experiment, {})}
    return make_ve(experiment, mapping)


@dataclass(frozen=True)
class TrialSetup:
    """What one protocol trial shows the user, for a runner on the live graph (``bam study``):
    the VE (kind, parameters; none for the friction trial), the dot's trajectory
    (TrajectoryParams fields), its duration and settle interval (s)."""

    ve_kind: str | None
    ve_params: dict[str, Any]
    trajectory: dict[str, Any]
    duration_s: float
    settle_s: float


def trial_setup(cfg: Config, experiment: str, axis: str) -> TrialSetup:
    """The protocol's trial ``experiment`` on ``axis`` as :func:`run_trial` runs it."""
    if experiment not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {experiment!r} (known: {', '.join(EXPERIMENTS)})")
    if experiment == "friction" and axis != "linear":
        raise ValueError("friction identification is done on the linear axis (paper 2.2)")
    traj = _trial_sim(cfg, experiment, axis).trajectory
    ve_params = (
        {}
        if experiment == "friction"
        else {**_trial_section(cfg, experiment, axis).get("ve", {}), **cfg.ve.get(experiment, {})}
    )
    return TrialSetup(
        ve_kind=None if experiment == "friction" else experiment,
        ve_params=ve_params,
        trajectory=to_dict(traj),
        duration_s=float(cfg.protocol[experiment]["duration_s"]),
        settle_s=float(cfg.protocol["settle_s"]),
    )


@dataclass
class TrialResult:
    """One trial: its metrics (JSON-ready), the trace and what produced it."""

    experiment: str
    axis: str
    control: str
    metrics: dict[str, Any]
    trace: Trace
    settle_s: float
    extra: dict[str, Any]


def _axis_dirs(q: np.ndarray, axis: str) -> np.ndarray:
    return axis_directions(q, axis)


def plant_friction_truth(sim: SimParams, velocities: np.ndarray | None = None) -> dict[str, float]:
    """The simulated linear-axis friction, in the terms of model (1) (N, N·s/m, s/m, N²).

    The plant's mean sliding friction is ``F_c tanh(α|v|/2) + B|v|`` (model (1) with the plant's
    Table I values) **plus** the brake's residual drag at zero command, ``drag/Kb`` ≈ 0.59 N, a
    hard-sign Coulomb term (physical: an MR brake drags a little with no current). (1) cannot
    represent a sigmoid plus a step exactly, so an identification can only recover the (1) that
    best fits the sum. Like with like:

    * ``fc`` = F_c + drag (the high-speed asymptote the fit sees), ``fc_plant_only`` = F_c,
      ``b`` = B, ``alpha`` = α (the plant's parameters), ``sigma2`` = var w;
    * with ``velocities`` (the trial's true r speeds): ``fc_fit``, ``b_fit``, ``alpha_fit`` = (1)
      fitted by least squares to the plant's noise-free mean friction at those speeds (the values
      a perfect identification would return for this trial), and ``sigma2_fit`` = var w ·
      mean(tanh²(α v/2)) (the noise multiplies the Coulomb term, so it fades near v = 0);
    * ``fs`` = s·F_c + drag: the mean breakaway force at rest (the stick capacity
      s·(F_c + w) + drag of ``plant.linear_static_friction_ratio`` s)."""
    p = sim.plant
    drag = p.brake.residual_drag_nm / p.brake.kb[2]
    fc, b, alpha = p.coulomb_friction[2], p.viscous_friction[2], p.friction_alpha_spm
    out = {
        "fc": fc + drag,
        "fc_plant_only": fc,
        "brake_drag_n": drag,
        "b": b,
        "alpha": alpha,
        "sigma2": p.linear_friction_noise_var_N2,
        "fs": p.linear_static_friction_ratio * fc + drag,
    }
    if velocities is not None:
        from scipy.optimize import least_squares

        v = np.asarray(velocities, dtype=float)
        shape = sigmoid_coulomb(v, 1.0, alpha)
        mean = friction_model(v, fc, b, alpha) + drag * np.sign(v)
        sol = least_squares(
            lambda x: friction_model(v, x[0], x[1], x[2]) - mean,
            np.array([fc + drag, b, alpha]),
            x_scale="jac",
        )
        out.update(
            fc_fit=float(sol.x[0]),
            b_fit=float(sol.x[1]),
            alpha_fit=float(sol.x[2]),
            sigma2_fit=float(p.linear_friction_noise_var_N2 * np.mean(shape * shape)),
        )
    return out


_autocorr_inflation = autocorr_inflation  # the definition lives in analysis.py


def run_trial(
    cfg: Config,
    experiment: str,
    axis: str,
    control: str,
    seed: int,
    duration_s: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> TrialResult:
    """Run one trial and compute its metrics (module docstring)."""
    if experiment not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {experiment!r}")
    if axis not in ("pitch", "linear"):
        raise ValueError(f"axis must be pitch or linear, got {axis!r}")
    if control not in ("on", "off"):
        raise ValueError(f"control must be on or off, got {control!r}")
    if experiment == "friction" and axis != "linear":
        raise ValueError("friction identification is done on the linear axis (paper 2.2)")
    prot = cfg.protocol
    settle = float(prot["settle_s"])
    duration = float(duration_s if duration_s is not None else prot[experiment]["duration_s"])
    if duration <= settle + 1.0:
        raise ValueError(f"duration {duration} s must exceed settle_s + 1 s = {settle + 1.0} s")
    sim = _trial_sim(cfg, experiment, axis)
    if experiment == "friction":
        controller = (
            InteractionController(cfg.controller.with_changes(mode="on"))
            if control == "on"
            else None
        )
        trace = run_closed_loop(
            sim, duration, seed, ve=None, controller=controller, progress=progress
        )
        metrics, extra = _friction_metrics(cfg, sim, trace, settle)
    else:
        ve = _trial_ve(cfg, experiment, axis)
        controller = InteractionController(cfg.controller.with_changes(mode=control))
        trace = run_closed_loop(
            sim, duration, seed, ve=ve, controller=controller, progress=progress
        )
        metrics, extra = _field_metrics(trace, axis, settle)
    metrics.update(
        experiment=experiment,
        axis=axis,
        control=control,
        seed=int(seed),
        duration_s=duration,
        settle_s=settle,
        counters=trace.counters,
    )
    return TrialResult(experiment, axis, control, metrics, trace, settle, extra)


def _field_metrics(trace: Trace, axis: str, settle: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """analysis.field_metrics on the trace (one definition with bag analysis)."""
    return field_metrics(
        trace.t,
        trace.q_meas,
        trace.qd_meas,
        trace.f_u,
        trace.f_ve,
        axis,
        settle,
        free=trace.free,
        f_u_base=trace.f_u_base,
        pd=trace.pd,
    )


def _friction_metrics(
    cfg: Config, sim: SimParams, trace: Trace, settle: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """analysis.friction_metrics on the trace plus the simulated truth."""
    bins = [float(x) for x in cfg.protocol["friction"]["speed_bins"]]
    metrics, extra = friction_metrics(
        trace.t,
        trace.q_meas[:, 2],
        trace.f_u[:, 0],
        trace.q_meas[:, 1],
        settle,
        cfg.controller.mass_kg,
        cfg.controller.gravity_mps2,
        bins,
        motor_mode=trace.motor_mode,
    )
    truth = plant_friction_truth(sim, trace.qd[trace.window(settle), 2])
    metrics.update(
        truth_fc=truth["fc"],
        truth_fc_plant_only=truth["fc_plant_only"],
        truth_brake_drag_n=truth["brake_drag_n"],
        truth_b=truth["b"],
        truth_alpha=truth["alpha"],
        truth_sigma2=truth["sigma2"],
        truth_fc_fit=truth["fc_fit"],
        truth_b_fit=truth["b_fit"],
        truth_alpha_fit=truth["alpha_fit"],
        truth_sigma2_fit=truth["sigma2_fit"],
        truth_fs=truth["fs"],
    )
    return metrics, extra
