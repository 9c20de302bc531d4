"""Robustness sweep (``bam sweep``): the paper's protocol on plants that deviate from the
calibrated one, control off against control on, cell by cell.

A *cell* is the calibrated plant (``config/sim.yaml``) with one deviation (:data:`GRID`):
friction ±30 % (revolute capped below the paper's 2 N·m), brake lag 15/25/30 ms, hysteresis
×0.5/×2/×3, LUT drift ±15 % (every brake renders that much more or less than its table), moving
mass +25 %, F/T noise ×2, operator stiffness ×0.5/×2 and reaction delay 80/200 ms. In each cell
the viscous and Coulomb trials run on both axes with control off and on (8 trials); per (field,
axis) control on must beat control off on the RMS force error, the ITAE and — viscous — the
damping error |B̂ − 44 N·s/m|, and every trial must be passive at the user's port.

Passivity at the user's port, from the plant's exact energy ledger (bam_sim.plant): the energy
the device gives the user, −W_hand, must never exceed the decrease of what it stores (kinetic
energy, the balancer residual's and the end stops' potential) plus the work the gravity field
does. By the ledger's identity that is ``W_motor + W_brakes + W_friction + W_numerical +
(W_balance + ΔV_b) + (W_stops + V_stops) ≤ 0`` at every instant: the motor may never put in
more than brakes and friction take out. :func:`port_excess_J` is the largest value of that sum
over the trial; a cell is passive when every trial's excess is ≤ :data:`PASSIVE_TOL_J`.

Every trial runs with the same seed (common random numbers: cells differ only by their
deviation), in worker processes or on a Dask cluster (bam_experiments.executors); results are
kept by index, so the tables do not depend on the executor, the number of workers or on which
finishes first.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.executors import PROCESSES, open_executor

__all__ = [
    "GRID",
    "PASSIVE_TOL_J",
    "QUICK_GRID",
    "Cell",
    "SweepResult",
    "port_excess_J",
    "run_sweep",
]

TRIALS = [(e, a) for e in ("viscous", "coulomb") for a in ("pitch", "linear")]
PASSIVE_TOL_J = 1e-3
"""Largest port excess (J) a passive trial may show (rounding of the ledger's sums)."""


@dataclass(frozen=True)
class Cell:
    """One plant deviation: a label, its group and the changes (``plant``/``operator`` fields
    as factors ``"×"`` or values ``"="``) it makes to the calibrated plant."""

    label: str
    group: str
    changes: tuple[tuple[str, str, str, Any], ...] = ()
    """(section, field, how, value) in order: "×" scales (every element of a tuple field), "="
    sets, "min" caps a tuple field element by element (value: a tuple)."""


_REVOLUTE_CAP = (1.99, 1.99, 500.0)
"""Revolute Coulomb friction stays below the paper's 2 N·m (section 2.1) in a +30 % cell."""


def _cells() -> tuple[Cell, ...]:
    out = [Cell("calibrated", "nominal")]
    for f in (0.7, 1.3):
        out.append(
            Cell(
                f"friction ×{f}",
                "friction",
                (
                    ("plant", "coulomb_friction", "×", f),
                    ("plant", "coulomb_friction", "min", _REVOLUTE_CAP),
                    ("plant", "viscous_friction", "×", f),
                ),
            )
        )
    for tau in (0.015, 0.025, 0.03):
        out.append(
            Cell(f"brake lag {1000 * tau:.0f} ms", "lag", (("brake", "time_constant_s", "=", tau),))
        )
    for f in (0.5, 2.0, 3.0):
        out.append(Cell(f"hysteresis ×{f}", "hysteresis", (("brake", "hysteresis_A", "×", f),)))
    for f in (0.85, 1.15):
        out.append(
            Cell(f"LUT drift {100 * (f - 1):+.0f} %", "lut", (("brake", "torque_scale", "×", f),))
        )
    out.append(
        Cell(
            "mass +25 %",
            "mass",
            (("plant", "linear_mass_kg", "×", 1.25), ("plant", "moving_mass_kg", "×", 1.25)),
        )
    )
    out.append(
        Cell(
            "F/T noise ×2",
            "ft_noise",
            (
                ("sensors", "ft_force_noise_std_N", "×", 2.0),
                ("sensors", "ft_torque_noise_std_nm", "×", 2.0),
            ),
        )
    )
    for f in (0.5, 2.0):
        out.append(
            Cell(f"operator stiffness ×{f}", "operator", (("operator", "stiffness_Npm", "×", f),))
        )
    for d in (0.08, 0.2):
        out.append(
            Cell(
                f"reaction delay {1000 * d:.0f} ms",
                "delay",
                (("operator", "reaction_delay_s", "=", d),),
            )
        )
    return tuple(out)


GRID: tuple[Cell, ...] = _cells()
"""The sweep's cells (module docstring)."""

QUICK_GRID: tuple[Cell, ...] = tuple(
    c for c in GRID if c.label in ("calibrated", "brake lag 25 ms", "LUT drift -15 %")
)
"""Three cells for ``bam sweep --quick`` (the tests)."""


def _new_value(old: Any, how: str, value: Any) -> Any:
    if how == "=":
        return value
    if how == "min":
        return tuple(min(o, c) for o, c in zip(old, value, strict=True))
    if isinstance(old, tuple):
        return tuple(v * value for v in old)
    return old * value


def apply_cell(cfg: Any, cell: Cell) -> Any:
    """``cfg`` (a protocols.Config) with ``cell``'s deviation applied (every change of a field
    first, then one validated replace per settings object)."""
    plant, operator = cfg.sim.plant, cfg.sim.operator
    objects = {
        "plant": plant,
        "brake": plant.brake,
        "sensors": plant.sensors,
        "operator": operator,
    }
    new: dict[str, dict[str, Any]] = {k: {} for k in objects}
    for section, name, how, value in cell.changes:
        if section not in objects:
            raise ValueError(f"unknown section {section!r} in cell {cell.label!r}")
        fields = new[section]
        fields[name] = _new_value(fields.get(name, getattr(objects[section], name)), how, value)
    brake = dataclasses.replace(plant.brake, **new["brake"])
    sensors = dataclasses.replace(plant.sensors, **new["sensors"])
    plant = dataclasses.replace(plant, brake=brake, sensors=sensors, **new["plant"])
    operator = dataclasses.replace(operator, **new["operator"])
    sim = dataclasses.replace(cfg.sim, plant=plant, operator=operator)
    return dataclasses.replace(cfg, sim=sim)


def port_excess_J(energy: np.ndarray) -> float:
    """Largest excess (J) of the energy the device gave the user over what it stored and the
    dissipation took out, over a trial's ledger rows (closed_loop.Trace.energy; module
    docstring); ≤ 0 for a passive device."""
    from bam_experiments.closed_loop import Trace

    col = {name: i for i, name in enumerate(Trace.ENERGY_COLUMNS)}
    parts = ("motor", "brakes", "friction", "numerical", "balance", "end_stops", "potential")
    return float(np.max(sum(energy[:, col[p]] for p in parts)))


def _trial(task: tuple[Any, str, str, str, int, float | None]) -> dict[str, float]:
    """Worker: one trial → the metrics the sweep compares (module-level for pickling)."""
    from bam_experiments.protocols import run_trial

    cfg, experiment, axis, control, seed, duration = task
    r = run_trial(cfg, experiment, axis, control, seed, duration)
    m = r.metrics
    g = r.trace.guard
    return {
        "rms": float(m["rms_error_joint"]),
        "itae": float(m["itae_joint"]),
        "damping_error": abs(float(m["damping_estimate"]) - 44.0),
        "slope": float(m["damping_estimate"]),
        "r2": float(m["damping_r2"]),
        "free_fraction": float(m.get("free_fraction") or 0.0),
        "port_excess_J": port_excess_J(r.trace.energy),
        "tank_min_J": float(g.tank_min_j) if g is not None else float("nan"),
        "tank_clamps": float(g.tank_limited) if g is not None else float("nan"),
        "tank_withheld_J": float(g.withheld_j) if g is not None else float("nan"),
    }


@dataclass
class SweepResult:
    """Per cell, per (field, axis, control): the metrics; plus the comparisons."""

    cells: list[Cell]
    metrics: list[dict[tuple[str, str, str], dict[str, float]]]
    seed: int
    duration_s: float | None
    wall_s: float
    workers: int
    executor: str = PROCESSES

    def comparisons(self, i: int) -> dict[str, float]:
        """Cell ``i``'s on/off ratios per criterion (``"rms coulomb pitch"``, ...; < 1: control
        on is better)."""
        m = self.metrics[i]
        out = {}
        for e, a in TRIALS:
            names = ("rms", "itae", "damping_error") if e == "viscous" else ("rms", "itae")
            for n in names:
                off, on = m[(e, a, "off")][n], m[(e, a, "on")][n]
                out[f"{n} {e} {a}"] = on / off if off > 0.0 else float("inf")
        return out

    def passive(self, i: int) -> bool:
        """Every trial of cell ``i`` passive at the user's port."""
        return all(v["port_excess_J"] <= PASSIVE_TOL_J for v in self.metrics[i].values())

    def tank(self, i: int) -> tuple[float, int]:
        """Cell ``i``'s driver tank over its trials: the lowest level (J; never below 0) and the
        commands the tank clamped (its soft landing below ``tank_low_j`` or its cap)."""
        trials = self.metrics[i].values()
        return (
            min(v["tank_min_J"] for v in trials),
            int(sum(v["tank_clamps"] for v in trials)),
        )

    def failures(self) -> list[tuple[str, str, float, str]]:
        """(cell, criterion, ratio, cause) where control on is not better than off."""
        out = []
        for i, cell in enumerate(self.cells):
            for crit, ratio in self.comparisons(i).items():
                if not ratio < 1.0:
                    _, e, a = crit.split()
                    on = self.metrics[i][(e, a, "on")]
                    cause = (
                        f"free mode {100 * on['free_fraction']:.0f} % of the trial; "
                        f"slope on {on['slope']:.1f} N·s/m, R² {on['r2']:.3f}"
                    )
                    out.append((cell.label, crit, ratio, cause))
            if not self.passive(i):
                worst = max(v["port_excess_J"] for v in self.metrics[i].values())
                out.append(
                    (cell.label, "passive at the port", worst, "motor work exceeded dissipation")
                )
            low, _ = self.tank(i)
            if low < 0.0:
                out.append((cell.label, "tank never below 0", low, "the driver tank overdrew"))
        return out


def run_sweep(
    cfg: Any,
    cells: Sequence[Cell] = GRID,
    seed: int = 0,
    duration_s: float | None = None,
    workers: int = 2,
    progress: Callable[[float], None] | None = None,
    executor: str = PROCESSES,
) -> SweepResult:
    """Run the sweep (module docstring) on ``cfg`` (a protocols.Config: the calibrated plant
    and the controller under test), its trials on ``executor`` (bam_experiments.executors)."""
    t0 = time.perf_counter()
    tasks, keys = [], []
    for i, cell in enumerate(cells):
        c = apply_cell(cfg, cell)
        for e, a in TRIALS:
            for ctl in ("off", "on"):
                tasks.append((c, e, a, ctl, seed, duration_s))
                keys.append((i, (e, a, ctl)))
    metrics: list[dict[tuple[str, str, str], dict[str, float]]] = [{} for _ in cells]
    with open_executor(executor, workers) as pool:
        futures = {pool.submit(_trial, t): k for t, k in zip(tasks, keys, strict=True)}
        for done, fut in enumerate(as_completed(futures), start=1):
            i, key = futures[fut]
            metrics[i][key] = fut.result()
            if progress is not None:
                progress(done / len(tasks))
    wall_s = time.perf_counter() - t0
    return SweepResult(list(cells), metrics, seed, duration_s, wall_s, workers, executor)


def write_outputs(result: SweepResult, out: Path) -> dict[str, Path]:
    """sweep.json, sweep.md and the heat map sweep.png into ``out``."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bam_experiments.jsonable import json_ready

    out.mkdir(parents=True, exist_ok=True)
    crits = list(result.comparisons(0))
    ratios = np.array([[result.comparisons(i)[c] for c in crits] for i in range(len(result.cells))])
    doc = {
        "seed": result.seed,
        "duration_s": result.duration_s,
        "wall_s": result.wall_s,
        "workers": result.workers,
        "executor": result.executor,
        "criteria": crits,
        "cells": [
            {
                "label": cell.label,
                "group": cell.group,
                "ratios": dict(zip(crits, ratios[i].tolist(), strict=True)),
                "passive": result.passive(i),
                "tank_lowest_J": result.tank(i)[0],
                "tank_clamps": result.tank(i)[1],
                "trials": {"/".join(k): v for k, v in result.metrics[i].items()},
            }
            for i, cell in enumerate(result.cells)
        ],
        "failures": [
            {"cell": c, "criterion": k, "ratio": r, "cause": why}
            for c, k, r, why in result.failures()
        ],
    }
    paths = {"json": out / "sweep.json", "md": out / "sweep.md", "png": out / "sweep.png"}
    paths["json"].write_text(json.dumps(json_ready(doc), indent=1) + "\n", encoding="utf-8")
    lines = [
        f"# bam sweep — control on / control off per plant deviation (seed {result.seed})",
        "",
        "Each number is the ratio control on / control off of the criterion (< 1: control on is "
        "better); passive: every trial of the cell passive at the user's port; tank: the "
        "driver tank's lowest level over the cell's trials (J) and the commands it clamped.",
        "",
        "| cell | " + " | ".join(crits) + " | passive | tank lowest (J) | tank clamps |",
        "|---|" + "---|" * (len(crits) + 3),
    ]
    for i, cell in enumerate(result.cells):
        cells = [f"{v:.2f}" if v < 1.0 else f"**{v:.2f}**" for v in ratios[i]]
        low, clamps = result.tank(i)
        lines.append(
            f"| {cell.label} | "
            + " | ".join(cells)
            + f" | {'yes' if result.passive(i) else 'NO'} | {low:.3f} | {clamps} |"
        )
    fails = result.failures()
    lines += ["", f"Cells where control on is not better than off: {len(fails)}", ""]
    lines += [f"- {c}: {k} ratio {r:.2f} ({why})" for c, k, r, why in fails]
    lines.append("")
    paths["md"].write_text("\n".join(lines), encoding="utf-8")

    fig, ax = plt.subplots(
        figsize=(1.0 + 0.75 * len(crits), 2.4 + 0.4 * len(result.cells)), layout="constrained"
    )
    data = np.log2(np.clip(ratios, 1e-3, 1e3))
    lim = max(1.0, float(np.max(np.abs(data))))
    im = ax.imshow(data, cmap="RdYlGn_r", vmin=-lim, vmax=lim, aspect="auto")
    for i in range(ratios.shape[0]):
        for j in range(ratios.shape[1]):
            ax.text(j, i, f"{ratios[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(crits)), crits, rotation=45, ha="right", fontsize=8)
    labels = [
        c.label + ("" if result.passive(i) else " (NOT passive)")
        for i, c in enumerate(result.cells)
    ]
    ax.set_yticks(range(len(result.cells)), labels, fontsize=8)
    ax.set_title("control on / control off (log scale; < 1 = control on better)", fontsize=9)
    fig.colorbar(im, ax=ax, label="log2(on / off)")
    fig.savefig(paths["png"], dpi=120)
    plt.close(fig)
    return paths
