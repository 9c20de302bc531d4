"""What the pitch goals depend on (``bam pitchmap``): the pitch trials of §4.2 and Table IV over
the assumptions the paper does not give, one override at a time and in 2-D slices.

``bam reproduce`` misses the pitch control-on goals (viscous R² ≥ 0.98 and ITAE drop ≥ 79 %,
Coulomb RMS drop ≥ 50 % and ITAE drop ≥ 67 %: :data:`bam_experiments.commands.reproduce.GOALS`).
Most of that error falls while the user accelerates the arm out of a reversal, out of a brake's
reach, and its size depends on :data:`ASSUMPTIONS`: the pitch inertia at r = 0, the dot's
frequency and amplitude, the level of the Coulomb trial's C_ve(t) (eq. (14)), the operator's
stiffness and reaction delay. A *point* (:class:`MapPoint`) overrides some of them; everything
else is the calibrated simulation (``config/sim.yaml``), which the map never writes. At each
point the pitch viscous and Coulomb trials run with control off and on (4 trials, the same seed at
every point: common random numbers); the goals are computed from them as ``bam reproduce`` does,
and beside them whether the control-off rows still land within the calibration's tolerances of
the paper's (:data:`bam_experiments.paper.TOLERANCES`): a point that meets the control-on goals
but moves the control-off rows off the paper is no explanation of the paper's numbers. Nothing is
fitted: the map only runs trials.

The pitch inertia is the device's: the override sets the plant's truth and the controller's
estimate (``schedule_pitch_inertia0_kgm2``, the inertia band and feed-forward) alike, as they are
equal at the calibrated point (a lab would measure it). The dot's frequency and amplitude set
both pitch trials' dot (a pure sinusoid, as the protocol's); the C_ve level scale multiplies the
pitch Coulomb trial's C_ve offset and amplitude (1-6 N·m at scale 1: the range keeps its shape).

ITAE is compared on the paper's trial length (``itae_paper_length``,
:func:`bam_experiments.paper.itae_on_paper_length`), so a map of short trials reads the same
drops as full ones where the error is stationary. Results are kept by index: the map does not
depend on the number of workers or on which trial finishes first.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from bam_experiments.paper import OFF_TARGETS, TOLERANCES

__all__ = [
    "ASSUMPTIONS",
    "GOALS",
    "GRID",
    "QUICK_GRID",
    "TRIALS",
    "Assumption",
    "MapPoint",
    "PitchMap",
    "apply_assumptions",
    "calibrated_point",
    "point_goals",
    "run_pitch_map",
]

TRIALS = (("viscous", "off"), ("viscous", "on"), ("coulomb", "off"), ("coulomb", "on"))
"""The pitch trials run at each point: (field, control)."""

PITCH = 1
"""The pitch joint's index in the (yaw, pitch, linear) vectors."""


@dataclass(frozen=True)
class Assumption:
    """One assumption the map can override: what it is, its unit and the range it may take
    (inclusive; outside it the simulated trial stops meaning the protocol)."""

    what: str
    unit: str
    low: float
    high: float


ASSUMPTIONS: dict[str, Assumption] = {
    "pitch_inertia0_kgm2": Assumption(
        "pitch inertia at r = 0 (plant truth and controller estimate)", "kg·m²", 0.05, 3.0
    ),
    "dot_frequency_hz": Assumption("frequency of the dot the operator follows", "Hz", 0.05, 1.5),
    "dot_amplitude_rad": Assumption(
        "amplitude of the dot about φ = 0 (end stops at ±0.7 rad)", "rad", 0.05, 0.6
    ),
    "coulomb_level_scale": Assumption(
        "scale of the Coulomb trial's C_ve offset and amplitude (1: 1-6 N·m)", "1", 0.1, 3.0
    ),
    "operator_stiffness_Npm": Assumption("operator's hand/arm stiffness", "N/m", 50.0, 5000.0),
    "operator_delay_s": Assumption("operator's visual reaction delay", "s", 0.0, 0.4),
}
"""The six assumptions the pitch goals depend on (module docstring), with their ranges."""


def _goals() -> dict[str, Any]:
    from bam_experiments.commands.reproduce import GOALS as REPRODUCE_GOALS

    return dict(REPRODUCE_GOALS)


GOALS = _goals()
"""``bam reproduce``'s control-on goals (one definition)."""


def _pitch_section(cfg: Any, field: str) -> dict[str, Any]:
    return dict(cfg.protocol[field]["pitch"])


def calibrated_point(cfg: Any) -> dict[str, float]:
    """The six assumptions' values in ``cfg`` (a protocols.Config): the plant's pitch inertia,
    the viscous pitch trial's dot, the Coulomb pitch trial's scale 1 and the operator."""
    from bam_experiments.protocols import _trial_sim

    dot = _trial_sim(cfg, "viscous", "pitch").trajectory
    return {
        "pitch_inertia0_kgm2": float(cfg.sim.plant.pitch_inertia0_kgm2),
        "dot_frequency_hz": float(dot.frequency_hz),
        "dot_amplitude_rad": float(dot.amplitude),
        "coulomb_level_scale": 1.0,
        "operator_stiffness_Npm": float(cfg.sim.operator.stiffness_Npm),
        "operator_delay_s": float(cfg.sim.operator.reaction_delay_s),
    }


def check_overrides(overrides: Mapping[str, float]) -> dict[str, float]:
    """``overrides`` as floats if every name is one of :data:`ASSUMPTIONS` and every value a
    finite number inside its range; else ValueError naming the assumption, the value and what is
    allowed."""
    out: dict[str, float] = {}
    for name, raw in overrides.items():
        if name not in ASSUMPTIONS:
            raise ValueError(
                f"unknown assumption {name!r} (known: {', '.join(sorted(ASSUMPTIONS))})"
            )
        a = ASSUMPTIONS[name]
        try:
            value = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a number ({a.unit}), got {raw!r}") from None
        if not (math.isfinite(value) and a.low <= value <= a.high):
            raise ValueError(
                f"{name} = {raw!r} {a.unit} is out of range: {a.what} must lie in "
                f"[{a.low:g}, {a.high:g}] {a.unit}"
            )
        out[name] = value
    return out


def _scaled_pitch(levels: Any, scale: float) -> list[float]:
    out = [float(x) for x in levels]
    out[PITCH] *= scale
    return out


def apply_assumptions(cfg: Any, overrides: Mapping[str, float]) -> Any:
    """A copy of ``cfg`` (a protocols.Config) with ``overrides`` (names of :data:`ASSUMPTIONS`,
    values in their ranges: :func:`check_overrides`) applied as the module docstring says;
    ``cfg`` itself is left unchanged. Only the pitch trials are meant to run on the result."""
    from bam_experiments.protocols import _trial_sim, _trial_ve

    ov = check_overrides(overrides)
    plant, operator, controller = cfg.sim.plant, cfg.sim.operator, cfg.controller
    protocol = copy.deepcopy(cfg.protocol)
    ve = copy.deepcopy(cfg.ve)
    if "pitch_inertia0_kgm2" in ov:
        inertia = ov["pitch_inertia0_kgm2"]
        plant = dataclasses.replace(plant, pitch_inertia0_kgm2=inertia)
        controller = controller.with_changes(schedule_pitch_inertia0_kgm2=inertia)
    op_changes = {
        field: ov[name]
        for name, field in (
            ("operator_stiffness_Npm", "stiffness_Npm"),
            ("operator_delay_s", "reaction_delay_s"),
        )
        if name in ov
    }
    operator = dataclasses.replace(operator, **op_changes)
    dot: dict[str, float] = {}
    if "dot_frequency_hz" in ov:
        dot.update(frequency_hz=ov["dot_frequency_hz"], sweep_to_hz=ov["dot_frequency_hz"])
    if "dot_amplitude_rad" in ov:
        dot["amplitude"] = ov["dot_amplitude_rad"]
    for field in ("viscous", "coulomb"):
        sec = protocol[field]["pitch"]
        sec["trajectory"] = {**sec.get("trajectory", {}), **dot}
    if "coulomb_level_scale" in ov:
        scale = ov["coulomb_level_scale"]
        for levels in (protocol["coulomb"]["pitch"].setdefault("ve", {}), ve.get("coulomb", {})):
            for key in ("amplitude", "offset"):
                if key in levels:
                    levels[key] = _scaled_pitch(levels[key], scale)
    sim = dataclasses.replace(cfg.sim, plant=plant, operator=operator)
    out = dataclasses.replace(cfg, sim=sim, protocol=protocol, ve=ve, controller=controller)
    for field in ("viscous", "coulomb"):  # validated now, not in a worker
        _trial_sim(out, field, "pitch")
        _trial_ve(out, field, "pitch")
    return out


@dataclass(frozen=True)
class MapPoint:
    """One point of the map: a label, its group (``"calibrated"``, the assumption of a
    one-at-a-time curve, or ``"A × B"`` for a 2-D slice) and its overrides (name, value)."""

    label: str
    group: str
    overrides: tuple[tuple[str, float], ...] = ()


_SHORT = {
    "pitch_inertia0_kgm2": "I0",
    "dot_frequency_hz": "f",
    "dot_amplitude_rad": "A",
    "coulomb_level_scale": "C_ve×",
    "operator_stiffness_Npm": "k",
    "operator_delay_s": "delay",
}


def _label(overrides: Sequence[tuple[str, float]]) -> str:
    return ", ".join(f"{_SHORT[n]} {v:g}" for n, v in overrides) or "calibrated"


CURVES: dict[str, tuple[float, ...]] = {
    "pitch_inertia0_kgm2": (0.1, 0.2, 0.3, 0.4, 0.75, 1.0),
    "dot_frequency_hz": (0.1, 0.15, 0.2, 0.25, 0.4),
    "dot_amplitude_rad": (0.15, 0.25, 0.3, 0.5),
    "coulomb_level_scale": (0.5, 0.75, 1.5, 2.0, 3.0),
    "operator_stiffness_Npm": (200.0, 800.0, 1600.0, 3200.0),
    "operator_delay_s": (0.04, 0.08, 0.16, 0.24),
}
"""The one-at-a-time curves: values beside the calibrated one (config/sim.yaml's)."""

SLICES: tuple[tuple[str, tuple[float, ...], str, tuple[float, ...]], ...] = (
    ("pitch_inertia0_kgm2", (0.1, 0.2, 0.3), "dot_frequency_hz", (0.1, 0.15, 0.2, 0.25)),
    ("pitch_inertia0_kgm2", (0.1, 0.2), "coulomb_level_scale", (1.5, 2.0)),
    ("dot_frequency_hz", (0.15, 0.2), "dot_amplitude_rad", (0.25, 0.5)),
    ("operator_stiffness_Npm", (800.0, 1600.0, 3200.0), "operator_delay_s", (0.04, 0.08)),
)
"""The 2-D slices (A, values, B, values) beyond the curves: where the assumptions interact
(inertia × frequency: the inertia effort ∝ I·A·(2πf)²)."""


def grid(
    curves: Mapping[str, Sequence[float]] = CURVES,
    slices: Sequence[tuple[str, Sequence[float], str, Sequence[float]]] = SLICES,
) -> tuple[MapPoint, ...]:
    """The calibrated point, the one-at-a-time ``curves`` and the 2-D ``slices`` (their inner
    points; a slice's row or column at the calibrated value is a curve's)."""
    points = [MapPoint("calibrated", "calibrated")]
    for name, values in curves.items():
        for v in values:
            check_overrides({name: v})
            points.append(MapPoint(_label([(name, v)]), name, ((name, float(v)),)))
    for a, avals, b, bvals in slices:
        for va in avals:
            for vb in bvals:
                ov = ((a, float(va)), (b, float(vb)))
                check_overrides(dict(ov))
                points.append(MapPoint(_label(ov), f"{a} × {b}", ov))
    return tuple(points)


GRID: tuple[MapPoint, ...] = grid()
"""The map ``bam pitchmap`` runs (:data:`CURVES`, :data:`SLICES`)."""

QUICK_GRID: tuple[MapPoint, ...] = (
    MapPoint("calibrated", "calibrated"),
    MapPoint("I0 0.2, f 0.2", "pitch_inertia0_kgm2 × dot_frequency_hz",
             (("pitch_inertia0_kgm2", 0.2), ("dot_frequency_hz", 0.2))),
)  # fmt: skip
"""Two points for ``bam pitchmap --quick`` (the tests)."""


def _trial(task: tuple[Any, str, str, int, float | None]) -> dict[str, float]:
    """Worker: one pitch trial → the metrics the goals read (module-level for pickling)."""
    from bam_experiments.protocols import run_trial

    cfg, field, control, seed, duration = task
    m = run_trial(cfg, field, "pitch", control, seed, duration).metrics
    return {
        "slope": float(m["damping_estimate"]),
        "r2": float(m["damping_r2"]),
        "rms": float(m["rms_error_joint"]),
        "itae": float(m["itae_paper_length"]),
        "free_fraction": float(m.get("free_fraction") or 0.0),
        "analysed_s": float(m["analysed_s"]),
    }


def point_goals(trials: Mapping[tuple[str, str], Mapping[str, float]]) -> dict[str, Any]:
    """The pitch goals of one point from its four trials (:data:`TRIALS`): the control-on values
    (slope N·s/m, R², the drops as fractions), each goal met or not (drops in whole percent, as
    ``bam reproduce``), the worst shortfall (percentage points below a goal; R² counts in
    hundredths, 0 when every control-on goal is met) and whether every control-off row lies within
    its tolerance of the paper's."""
    von, voff = trials[("viscous", "on")], trials[("viscous", "off")]
    con, coff = trials[("coulomb", "on")], trials[("coulomb", "off")]
    values = {
        "slope": von["slope"],
        "r2": von["r2"],
        "viscous_itae_drop": (voff["itae"] - von["itae"]) / voff["itae"],
        "coulomb_rms_drop": (coff["rms"] - con["rms"]) / coff["rms"],
        "coulomb_itae_drop": (coff["itae"] - con["itae"]) / coff["itae"],
    }
    need = {
        "viscous_itae_drop": GOALS["itae_drop"]["viscous"],
        "coulomb_rms_drop": GOALS["coulomb_rms_drop"],
        "coulomb_itae_drop": GOALS["itae_drop"]["coulomb"],
    }
    met = {
        "slope": abs(values["slope"] - 44.0) <= GOALS["slope_within"] * 44.0,
        "r2": values["r2"] >= GOALS["r2_min"],
        **{k: round(100 * values[k]) >= round(100 * n) for k, n in need.items()},
    }
    shortfall = max(
        [100.0 * (GOALS["r2_min"] - values["r2"])]
        + [100.0 * (n - values[k]) for k, n in need.items()]
    )
    off_ok = {}
    for field, t in (("viscous", voff), ("coulomb", coff)):
        for name, paper in OFF_TARGETS[(field, "pitch")].items():
            kind, tol = TOLERANCES[name]
            band = tol * abs(paper) if kind == "relative" else tol
            off_ok[f"{field} off {name}"] = abs(t[name] - paper) <= band
    return {
        "values": values,
        "met": met,
        "all_met": all(met.values()),
        "shortfall_pp": max(0.0, shortfall),
        "off_within_tolerance": off_ok,
        "off_all_within": all(off_ok.values()),
    }


@dataclass
class PitchMap:
    """The map's result: per point, the four trials' metrics ((field, control) → metrics)."""

    points: list[MapPoint]
    trials: list[dict[tuple[str, str], dict[str, float]]]
    calibrated: dict[str, float]
    seed: int
    duration_s: float | None
    wall_s: float
    workers: int

    def goals(self, i: int) -> dict[str, Any]:
        """:func:`point_goals` of point ``i``."""
        return point_goals(self.trials[i])

    def value(self, i: int, name: str) -> float:
        """The value of assumption ``name`` at point ``i`` (its override or the calibrated)."""
        return dict(self.points[i].overrides).get(name, self.calibrated[name])


def run_pitch_map(
    cfg: Any,
    points: Sequence[MapPoint] = GRID,
    seed: int = 0,
    duration_s: float | None = None,
    workers: int = 2,
    progress: Callable[[float], None] | None = None,
) -> PitchMap:
    """Run the pitch trials at every point (module docstring) on ``cfg`` (a protocols.Config:
    the calibrated simulation), ``workers`` processes at a time; ``duration_s`` None: the
    protocol's trial length. Every point's overrides are checked before any trial runs."""
    t0 = time.perf_counter()
    configs = [apply_assumptions(cfg, dict(p.overrides)) for p in points]
    tasks, keys = [], []
    for i, c in enumerate(configs):
        for field, control in TRIALS:
            tasks.append((c, field, control, seed, duration_s))
            keys.append((i, (field, control)))
    trials: list[dict[tuple[str, str], dict[str, float]]] = [{} for _ in points]
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = {pool.submit(_trial, t): k for t, k in zip(tasks, keys, strict=True)}
        for done, fut in enumerate(as_completed(futures), start=1):
            i, key = futures[fut]
            trials[i][key] = fut.result()
            if progress is not None:
                progress(done / len(tasks))
    return PitchMap(
        list(points),
        [{k: t[k] for k in TRIALS} for t in trials],
        calibrated_point(cfg),
        seed,
        duration_s,
        time.perf_counter() - t0,
        workers,
    )
