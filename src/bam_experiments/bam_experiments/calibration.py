"""Calibration of the simulated BAM on the paper's control-off trials (``bam calibrate``).

What is fitted, and why these (each is uncertain: no datasheet or paper value pins it):

* ``torque_scale_revolute`` (``plant.brake.torque_scale`` yaw = pitch): the revolute brakes' torque
  relative to the unit the driver's table was measured on (unit spread, drift, the cable drive's
  efficiency; the paper: yaw and pitch "share similar transmission construction");
* ``torque_scale_linear`` (``plant.brake.torque_scale`` linear): the same for the linear brake (the
  belt pulley's radius Kb is "confirm" too; a larger true radius acts the same way);
* ``pitch_balance_moment_kgm`` and ``pitch_balance_stiffness_Nmprad``: the pitch spring balancer's
  residual V_b (paper 4.2: the pitch open-loop error is larger "due to the effects of gravity";
  nothing says by how much);
* ``revolute_coulomb_nm`` (``plant.coulomb_friction`` yaw = pitch): the paper only says "<2 N·m";
* ``linear_static_friction_ratio`` (``plant.linear_static_friction_ratio``): the linear joint's
  breakaway force at a reversal, as a fraction of F_c + w. Model (1) has no friction at rest, so
  the paper gives none; it shows in the friction trial (paper 2.2, brakes off, no control) as the
  residual variance σ² of the model-(1) fit (Table I: 5.47 N²), since samples at rest carry the
  whole push the joint resists. The friction noise w keeps the paper's variance σ² ("the
  variance, σ², of the process noise", paper 2.2): freed as well, it trades off against the
  breakaway ratio along one valley of the same σ² (a fit with both ran w's variance to 0 and the
  ratio to 1), so the control-off rows cannot tell the two apart.

Everything else keeps its source (paper, datasheet, or an assumption stated in config/sim.yaml):
Table I friction on r (F̂c, B̂, α: reproduced by the friction trial, so not free), the trial
conditions (``protocol``), the operator model, the brake curve's shape. Each axis' parameters only
act on that axis' trials, so the two groups are fitted separately (pitch: 4 parameters on the
viscous and Coulomb pitch trials; linear: 2 on the viscous, Coulomb and friction trials of r).

The fit: :func:`scipy.optimize.least_squares` (trust region, bounds) on the residuals
``(ours − paper) / tolerance`` of :data:`bam_experiments.paper.OFF_TARGETS` (tolerances
:data:`bam_experiments.paper.TOLERANCES`), control off only — nothing here ever runs a control-on
trial. The Jacobian is a forward difference of ``diff_step`` of each parameter's range, its
trials run in parallel worker processes or on a Dask cluster (bam_experiments.executors). Every
trial uses the same ``seed``, so the objective is a deterministic function of the parameters and
the calibration reproduces exactly for a seed (neither the executor nor the number of workers
changes any number).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.executors import PROCESSES, open_executor
from bam_experiments.paper import OFF_TARGETS, TOLERANCES

__all__ = [
    "PARAMETERS",
    "CalibrationResult",
    "FitParameter",
    "calibrate",
    "evaluate",
    "plant_override",
    "write_sim_yaml",
]

Trial = tuple[str, str]  # (experiment, axis)

METRIC_KEYS = {
    "slope": "damping_estimate",
    "r2": "damping_r2",
    "rms": "rms_error_joint",
    "itae": "itae_paper_length",
    "sigma2": "sigma2",
}
"""Target name → key of the trial metrics (bam_experiments.analysis.field_metrics)."""


@dataclass(frozen=True)
class FitParameter:
    """One fitted plant parameter: its name, the axis whose trials it acts on, bounds, the
    sim.yaml key it is written to and why it is uncertain."""

    name: str
    axis: str
    lo: float
    hi: float
    yaml_key: str
    why: str


PARAMETERS: tuple[FitParameter, ...] = (
    FitParameter(
        "torque_scale_revolute",
        "pitch",
        0.2,
        1.5,
        "plant.brake.torque_scale",
        "revolute brakes' torque relative to the table's unit (spread, drift, transmission)",
    ),
    FitParameter(
        "pitch_balance_moment_kgm",
        "pitch",
        -1.0,
        1.0,
        "plant.pitch_balance_moment_kgm",
        "unbalanced mass moment of the pitch spring balancer",
    ),
    FitParameter(
        "pitch_balance_stiffness_Nmprad",
        "pitch",
        -20.0,
        20.0,
        "plant.pitch_balance_stiffness_Nmprad",
        "stiffness error of the balancer springs",
    ),
    FitParameter(
        "revolute_coulomb_nm",
        "pitch",
        0.0,
        1.99,
        "plant.coulomb_friction",
        'revolute joint friction, "<2 N·m" (paper 2.1)',
    ),
    FitParameter(
        "linear_static_friction_ratio",
        "linear",
        0.0,
        1.0,
        "plant.linear_static_friction_ratio",
        "linear joint's breakaway force at rest / (F_c + w): model (1) gives none (Table I σ²)",
    ),
    FitParameter(
        "torque_scale_linear",
        "linear",
        0.05,
        1.5,
        "plant.brake.torque_scale",
        "linear brake's torque relative to the table's unit (spread, drift, pulley radius)",
    ),
)
"""The fitted parameters (module docstring)."""


def current_values(plant: Any) -> dict[str, float]:
    """The :data:`PARAMETERS` as ``plant`` (a PlantParams) has them."""
    ts, fc = plant.brake.torque_scale, plant.coulomb_friction
    return {
        "torque_scale_revolute": float(ts[1]),
        "torque_scale_linear": float(ts[2]),
        "pitch_balance_moment_kgm": float(plant.pitch_balance_moment_kgm),
        "pitch_balance_stiffness_Nmprad": float(plant.pitch_balance_stiffness_Nmprad),
        "revolute_coulomb_nm": float(fc[1]),
        "linear_static_friction_ratio": float(plant.linear_static_friction_ratio),
    }


def plant_override(values: Mapping[str, float], plant: Any) -> dict[str, Any]:
    """The ``plant`` override mapping (config/sim.yaml keys) that sets ``values`` (names of
    :data:`PARAMETERS`; the others keep ``plant``'s)."""
    v = {**current_values(plant), **values}
    return {
        "brake": {
            "torque_scale": [
                v["torque_scale_revolute"],
                v["torque_scale_revolute"],
                v["torque_scale_linear"],
            ]
        },
        "coulomb_friction": [
            v["revolute_coulomb_nm"],
            v["revolute_coulomb_nm"],
            float(plant.coulomb_friction[2]),
        ],
        "pitch_balance_moment_kgm": v["pitch_balance_moment_kgm"],
        "pitch_balance_stiffness_Nmprad": v["pitch_balance_stiffness_Nmprad"],
        "linear_static_friction_ratio": v["linear_static_friction_ratio"],
    }


def _trial_metrics(task: tuple[Any, str, str, int, float]) -> dict[str, float]:
    """Worker: one control-off trial of a loaded Config → its calibrated metrics (module-level
    for pickling; the Config travels whole, so files edited meanwhile change nothing).
    ``duration`` is the field trials' length; the friction trial runs its own protocol length
    scaled by the same factor."""
    from bam_experiments.protocols import run_trial

    cfg, experiment, axis, seed, duration = task
    if experiment == "friction":
        prot = cfg.protocol
        duration *= float(prot["friction"]["duration_s"]) / float(prot["viscous"]["duration_s"])
    r = run_trial(cfg, experiment, axis, "off", seed, duration)
    return {name: float(r.metrics[key]) for name, key in METRIC_KEYS.items() if key in r.metrics}


def with_values(cfg: Any, values: Mapping[str, float]) -> Any:
    """``cfg`` (a protocols.Config) with its plant set to ``values`` (:data:`PARAMETERS`)."""
    from bam_msgs_py.settings import merge

    plant = merge(cfg.sim.plant, plant_override(values, cfg.sim.plant))
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, plant=plant))


def residual(name: str, ours: float, paper: float) -> float:
    """(ours − paper) / tolerance (:data:`TOLERANCES`): |r| ≤ 1 is inside the tolerance."""
    kind, tol = TOLERANCES[name]
    return (ours - paper) / (tol * abs(paper) if kind == "relative" else tol)


@dataclass
class CalibrationResult:
    """Fitted values, the control-off metrics before and after, and the run's figures."""

    values: dict[str, float]
    start: dict[str, float]
    before: dict[Trial, dict[str, float]]
    after: dict[Trial, dict[str, float]]
    targets: dict[Trial, dict[str, float]]
    seed: int
    duration_s: float
    evaluations: int = 0
    wall_s: float = 0.0
    messages: list[str] = field(default_factory=list)

    def rows(self) -> list[dict[str, Any]]:
        """One row per calibrated number: trial, metric, paper, before, after, residual, ok."""
        out = []
        for trial, row in self.targets.items():
            for name, paper in row.items():
                after = self.after[trial][name]
                r = residual(name, after, paper)
                out.append(
                    {
                        "experiment": trial[0],
                        "axis": trial[1],
                        "metric": name,
                        "paper": paper,
                        "before": self.before[trial][name],
                        "after": after,
                        "residual": r,
                        "ok": abs(r) <= 1.0,
                    }
                )
        return out


def evaluate(
    values: Mapping[str, float] | Sequence[Mapping[str, float]],
    trials: Sequence[Trial],
    seed: int,
    duration_s: float,
    pool: Executor,
    cfg: Any,
) -> list[dict[Trial, dict[str, float]]]:
    """Control-off metrics of ``trials`` for each parameter set of ``values`` (a mapping, or a
    sequence of mappings: all trials of all sets run at once in ``pool``) on ``cfg`` (a loaded
    protocols.Config)."""
    sets = [values] if isinstance(values, Mapping) else list(values)
    tasks = [(with_values(cfg, v), e, a, seed, duration_s) for v in sets for e, a in trials]
    flat = list(pool.map(_trial_metrics, tasks))
    n = len(trials)
    return [dict(zip(trials, flat[i * n : (i + 1) * n], strict=True)) for i in range(len(sets))]


class _Runner:
    """Evaluations of parameter sets in a pool, counted, with a progress callback."""

    def __init__(
        self,
        cfg: Any,
        seed: int,
        duration_s: float,
        pool: Executor,
        budget: int,
        progress: Callable[[float], None] | None,
    ) -> None:
        self.cfg, self.seed, self.duration_s, self.pool = cfg, seed, duration_s, pool
        self.budget, self.progress, self.count = budget, progress, 0

    def __call__(
        self, sets: list[dict[str, float]], trials: Sequence[Trial]
    ) -> list[dict[Trial, dict[str, float]]]:
        out = evaluate(sets, trials, self.seed, self.duration_s, self.pool, self.cfg)
        self.count += len(sets)
        if self.progress is not None:
            self.progress(min(1.0, self.count / self.budget))
        return out


class _AxisFit:
    """The least-squares problem of one axis group: residuals and their forward-difference
    Jacobian, each evaluation's trials run at once."""

    def __init__(
        self,
        group: list[FitParameter],
        trials: list[Trial],
        targets: dict[Trial, dict[str, float]],
        values: dict[str, float],
        run: _Runner,
        diff_step: float,
    ) -> None:
        self.group, self.trials, self.targets, self.values = group, trials, targets, values
        self.run = run
        self.cache: dict[bytes, np.ndarray] = {}
        self.lo = np.array([p.lo for p in group])
        self.hi = np.array([p.hi for p in group])
        self.steps = diff_step * (self.hi - self.lo)

    def at(self, x: np.ndarray) -> dict[str, float]:
        """All parameter values with this group's set to ``x``."""
        return {**self.values, **{p.name: float(v) for p, v in zip(self.group, x, strict=True)}}

    def _vec(self, metrics: dict[Trial, dict[str, float]]) -> np.ndarray:
        t = self.targets
        return np.array([residual(n, metrics[k][n], t[k][n]) for k in self.trials for n in t[k]])

    def fun(self, x: np.ndarray) -> np.ndarray:
        """Residuals (ours − paper) / tolerance at ``x`` (cached)."""
        key = x.tobytes()
        if key not in self.cache:
            self.cache[key] = self._vec(self.run([self.at(x)], self.trials)[0])
        return self.cache[key]

    def jac(self, x: np.ndarray) -> np.ndarray:
        """Forward differences, one step per parameter (inwards at an upper bound)."""
        f0 = self.fun(x)
        points = []
        for j in range(len(x)):
            xj = x.copy()
            up = x[j] + self.steps[j]
            xj[j] = up if up <= self.hi[j] else x[j] - self.steps[j]
            points.append(xj)
        fs = self.run([self.at(p) for p in points], self.trials)
        cols = [
            (self._vec(f) - f0) / (p[j] - x[j])
            for j, (f, p) in enumerate(zip(fs, points, strict=True))
        ]
        return np.column_stack(cols)


def calibrate(
    seed: int = 0,
    duration_s: float | None = None,
    workers: int = 2,
    max_nfev: int = 12,
    diff_step: float = 0.05,
    base: Mapping[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
    executor: str = PROCESSES,
) -> CalibrationResult:
    """Fit :data:`PARAMETERS` to the control-off rows (module docstring). ``duration_s``: trial
    length (default the protocol's); ``max_nfev``: least-squares iterations per axis group;
    ``diff_step``: forward-difference step as a fraction of each parameter's range;
    ``executor``: where the trials run (bam_experiments.executors, ``workers`` processes)."""
    from scipy.optimize import least_squares

    from bam_experiments.protocols import load_config

    t0 = time.perf_counter()
    cfg = load_config(base)
    if duration_s is None:
        duration_s = float(cfg.protocol["viscous"]["duration_s"])
    # the paper's numbers as printed: our ITAE is taken on its trial length (METRIC_KEYS)
    targets = {trial: dict(row) for trial, row in OFF_TARGETS.items()}
    start = current_values(cfg.sim.plant)
    values = dict(start)
    all_trials = list(targets)
    budget = sum(
        1 + max_nfev * (1 + sum(p.axis == ax for p in PARAMETERS)) for ax in ("pitch", "linear")
    )
    result = CalibrationResult(values, start, {}, {}, targets, seed, duration_s)

    with open_executor(executor, workers) as pool:
        run = _Runner(cfg, seed, duration_s, pool, budget, progress)
        result.before = run([values], all_trials)[0]
        for axis in ("pitch", "linear"):
            group = [p for p in PARAMETERS if p.axis == axis]
            trials = [t for t in all_trials if t[1] == axis]
            fit = _AxisFit(group, trials, targets, values, run, diff_step)
            x0 = np.clip([values[p.name] for p in group], fit.lo, fit.hi)
            sol = least_squares(
                fit.fun,
                x0,
                jac=fit.jac,
                bounds=(fit.lo, fit.hi),
                x_scale=fit.hi - fit.lo,
                max_nfev=max_nfev,
            )
            values.update(fit.at(sol.x))
            result.messages.append(
                f"{axis}: {sol.message} ({sol.nfev} evaluations, cost {sol.cost:.3f})"
            )
        result.values = values
        result.after = run([values], all_trials)[0]
        result.evaluations = run.count
    result.wall_s = time.perf_counter() - t0
    return result


def write_sim_yaml(result: CalibrationResult, path: str | Path, plant: Any) -> dict[str, Any]:
    """Write the fitted values into ``path`` (config/sim.yaml) with their source in the comment;
    returns the written {dotted key: value}."""
    from bam_msgs_py.config_edit import set_values

    ov = plant_override(_rounded(result.values), plant)
    src = f"fitted to the control-off trials (bam calibrate, seed {result.seed})"
    values = {
        "plant.brake.torque_scale": ov["brake"]["torque_scale"],
        "plant.coulomb_friction": ov["coulomb_friction"],
        "plant.pitch_balance_moment_kgm": ov["pitch_balance_moment_kgm"],
        "plant.pitch_balance_stiffness_Nmprad": ov["pitch_balance_stiffness_Nmprad"],
        "plant.linear_static_friction_ratio": ov["linear_static_friction_ratio"],
    }
    comments = {
        "plant.brake.torque_scale": "per unit yaw, pitch, linear: torque relative to the unit "
        f"the table was measured on; {src}, yaw = pitch",
        "plant.coulomb_friction": "N·m, N·m, N; linear = Table I F_c; revolute "
        f'"<2 N·m" (paper 2.1): {src}, yaw = pitch',
        "plant.pitch_balance_moment_kgm": "kg·m; mu0 of the balancer residual V_b = g (mu0 + "
        f"mu1 r) sin(phi) + kappa phi²/2 (bam_sim.plant); {src}",
        "plant.pitch_balance_stiffness_Nmprad": f"N·m/rad; kappa of V_b; {src}",
        "plant.linear_static_friction_ratio": "1; breakaway capacity at rest s·(F_c + w) + "
        f"brake, model (1) has none at v = 0: {src}, Table I σ²",
    }
    set_values(path, values, comments)
    return values


def _rounded(values: Mapping[str, float]) -> dict[str, float]:
    """Fitted values to 3 significant digits (the fit is not more precise than that)."""
    return {k: float(f"{v:.3g}") if v and math.isfinite(v) else v for k, v in values.items()}
