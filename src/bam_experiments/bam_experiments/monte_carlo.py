"""Monte-Carlo robustness sweep (``bam sweep --monte-carlo N``): N random plants, each with every
deviation of the sweep at once, control off against control on.

The ranges are the sweep's own (:func:`deviation_ranges` of :data:`bam_experiments.sweep.GRID`):
per group of cells, each change's values over the group's cells, a factor ``"×"`` range also
holding the nominal ×1 (friction ×0.7..×1.3 with the revolute cap below 2 N·m and a mass ×1..×1.25
from the grid of this writing; mc.md lists the ranges of a run). A value ``"="`` range is the
cells' own (their nominal is the plant's, which the grid does not hold); a ``"min"`` cap is kept
as the cells have it. Widen a group's cells and its range follows.

Plant k of seed S draws one number u ~ U[0, 1) per group from its own generator
(``numpy.random.default_rng([S, k])``: plant k is the same whatever N) and puts every change of
the group at the same place u of its range, so the changes a cell ties together (Coulomb and
viscous friction, the two masses, the two noise levels) stay tied (:func:`draw_plants`). Each
plant is one :class:`~bam_experiments.sweep.Cell` (``"mc 17"``, its changes the drawn values)
run through the sweep's trial machinery (:func:`~bam_experiments.sweep.run_sweep`: 8 trials,
viscous and Coulomb × pitch and linear, control off and on, every trial on the same seed S).

The report (:func:`summarize`, :func:`write_outputs`: mc.json, mc.md), per criterion of the sweep
(RMS, ITAE and — viscous — the damping error, per field and axis; ratio control on / off, < 1:
control on better): the fraction of plants where control on beats off; the worst plants, each
with its drawn deviations sorted by their distance from the nominal plant, |ln(value /
nominal)| of the group's first drawn change (a factor's |ln f|: ×2 and ×0.5 are equally far);
and per deviation the Pearson correlation, over the plants, of its signed ln(value / nominal)
with ln(ratio) — a linear association of one deviation with the criterion while all others vary
at random, not a cause established by itself (None with fewer than 3 plants or no spread). And
the port excess (J, :func:`bam_experiments.sweep.port_excess_J`) of every plant, the largest of
its 8 trials, with the count of plants that are not passive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.executors import PROCESSES
from bam_experiments.sweep import GRID, PASSIVE_TOL_J, Cell, SweepResult, run_sweep

__all__ = [
    "DeviationRange",
    "MonteCarloResult",
    "deviation_ranges",
    "draw_plants",
    "run_monte_carlo",
    "summarize",
    "write_outputs",
]

WORST = 3
"""Worst plants the report lists per criterion."""


@dataclass(frozen=True)
class DeviationRange:
    """One deviation group's range: per change of its cells (section, field, how, lo, hi);
    ``lo == hi`` for a change the cells share (a ``"min"`` cap: the value, not a number)."""

    group: str
    changes: tuple[tuple[str, str, str, Any, Any], ...]


def deviation_ranges(grid: Sequence[Cell] = GRID) -> tuple[DeviationRange, ...]:
    """The range of every deviation group of ``grid`` (module docstring), in the grid's order;
    the cells without changes (the calibrated plant) are none. ValueError if a group's cells do
    not change the same fields the same way, or a cap differs between them."""
    groups: dict[str, list[Cell]] = {}
    for cell in grid:
        if cell.changes:
            groups.setdefault(cell.group, []).append(cell)
    out = []
    for group, cells in groups.items():
        keys = [tuple(ch[:3] for ch in c.changes) for c in cells]
        if any(k != keys[0] for k in keys):
            raise ValueError(f"the cells of group {group!r} do not change the same fields")
        changes = []
        for j, (section, name, how) in enumerate(keys[0]):
            values = [c.changes[j][3] for c in cells]
            if how == "min":
                if any(v != values[0] for v in values):
                    raise ValueError(f"group {group!r}: the cap on {name} differs between cells")
                changes.append((section, name, how, values[0], values[0]))
                continue
            nums = [float(v) for v in values] + ([1.0] if how == "×" else [])
            changes.append((section, name, how, min(nums), max(nums)))
        out.append(DeviationRange(group, tuple(changes)))
    return tuple(out)


def draw_plants(
    n: int, seed: int, ranges: Sequence[DeviationRange] | None = None
) -> list[tuple[Cell, dict[str, float]]]:
    """``n`` random plants of ``seed`` (module docstring): per plant its Cell (label ``"mc k"``,
    k = 1..n) and the u ∈ [0, 1) it drew per group. Pure: the same for the same arguments."""
    if n < 0 or seed < 0:
        raise ValueError(f"the plant count and the seed must be ≥ 0 (got {n} and {seed})")
    ranges = deviation_ranges() if ranges is None else tuple(ranges)
    out = []
    for k in range(1, n + 1):
        u = np.random.default_rng([seed, k]).random(len(ranges))
        changes: list[tuple[str, str, str, Any]] = []
        for rng_, uk in zip(ranges, u, strict=True):
            for section, name, how, lo, hi in rng_.changes:
                v = lo if how == "min" else min(max(lo + float(uk) * (hi - lo), lo), hi)
                changes.append((section, name, how, v))
        draws = {r.group: float(x) for r, x in zip(ranges, u, strict=True)}
        out.append((Cell(f"mc {k}", "monte-carlo", tuple(changes)), draws))
    return out


@dataclass
class MonteCarloResult:
    """The random plants (cells and draws), their ranges, the nominal value of every drawn
    change and the sweep of the plants."""

    ranges: tuple[DeviationRange, ...]
    draws: list[dict[str, float]]
    nominal: dict[tuple[str, str], float]
    sweep: SweepResult

    @property
    def cells(self) -> list[Cell]:
        """The plants' cells."""
        return self.sweep.cells


def _nominal(cfg: Any, section: str, name: str) -> float:
    """The calibrated plant's value of a drawn ``"="`` change (a scalar field)."""
    plant = cfg.sim.plant
    objects = {
        "plant": plant,
        "brake": plant.brake,
        "sensors": plant.sensors,
        "operator": cfg.sim.operator,
    }
    return float(getattr(objects[section], name))


def run_monte_carlo(
    cfg: Any,
    n: int,
    seed: int = 0,
    duration_s: float | None = None,
    workers: int = 2,
    progress: Callable[[float], None] | None = None,
    executor: str = PROCESSES,
    grid: Sequence[Cell] = GRID,
) -> MonteCarloResult:
    """Draw ``n`` plants of ``seed`` within ``grid``'s ranges and run the sweep's 8 trials on
    each (module docstring), on ``executor`` (bam_experiments.executors)."""
    if n < 1:
        raise ValueError(f"--monte-carlo needs at least 1 plant (got {n})")
    ranges = deviation_ranges(grid)
    plants = draw_plants(n, seed, ranges)
    nominal = {
        (s, f): 1.0 if how == "×" else _nominal(cfg, s, f)
        for r in ranges
        for s, f, how, _, _ in r.changes
        if how != "min"
    }
    sweep = run_sweep(
        cfg, [c for c, _ in plants], seed, duration_s, workers, progress, executor=executor
    )
    return MonteCarloResult(ranges, [d for _, d in plants], nominal, sweep)


def _ln_deviations(result: MonteCarloResult, i: int) -> dict[str, float]:
    """Plant ``i``'s signed ln(value / nominal) per group (its first drawn change)."""
    values = {(s, f): v for s, f, how, v in result.cells[i].changes if how != "min"}
    out = {}
    for r in result.ranges:
        s, f, _, _, _ = next(ch for ch in r.changes if ch[2] != "min")
        nominal = result.nominal[(s, f)]
        out[r.group] = math.log(float(values[(s, f)]) / nominal) if nominal else math.nan
    return out


def _correlation(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Pearson's r of the finite pairs; None with fewer than 3 or no spread."""
    pairs = [(a, b) for a, b in zip(x, y, strict=True) if math.isfinite(a) and math.isfinite(b)]
    if len(pairs) < 3:
        return None
    xa, ya = np.array(pairs).T
    if np.ptp(xa) == 0.0 or np.ptp(ya) == 0.0:
        return None
    return float(np.corrcoef(xa, ya)[0, 1])


def summarize(result: MonteCarloResult) -> dict[str, Any]:
    """The report (module docstring) as one mapping (json_ready makes it JSON: ratios of an
    off trial without error are inf)."""
    sw = result.sweep
    n = len(result.cells)
    ratios = [sw.comparisons(i) for i in range(n)]
    crits = list(ratios[0])
    devs = [_ln_deviations(result, i) for i in range(n)]
    groups = [r.group for r in result.ranges]

    def deviations(i: int) -> list[dict[str, Any]]:
        values = {(s, f): v for s, f, how, v in result.cells[i].changes if how != "min"}
        rows = [
            {
                "group": r.group,
                "ln_from_nominal": devs[i][r.group],
                "values": {
                    f"{s}.{f}": values[(s, f)] for s, f, how, _, _ in r.changes if how != "min"
                },
            }
            for r in result.ranges
        ]
        return sorted(rows, key=lambda row: -abs(row["ln_from_nominal"]))

    summary = {}
    for c in crits:
        col = [r[c] for r in ratios]
        order = sorted(range(n), key=lambda i: (-col[i], i))
        lns = [math.log(v) if 0.0 < v < math.inf else math.nan for v in col]
        summary[c] = {
            "on_better": sum(v < 1.0 for v in col),
            "on_better_fraction": sum(v < 1.0 for v in col) / n,
            "median_ratio": float(np.median(col)),
            "worst": [
                {"plant": result.cells[i].label, "ratio": col[i], "deviations": deviations(i)}
                for i in order[:WORST]
            ],
            "correlation_ln_ratio": {g: _correlation([d[g] for d in devs], lns) for g in groups},
        }
    excess = [max(v["port_excess_J"] for v in sw.metrics[i].values()) for i in range(n)]
    plants = [
        {
            "label": cell.label,
            "draws": result.draws[i],
            "changes": [list(ch) for ch in cell.changes],
            "ratios": ratios[i],
            "port_excess_J": excess[i],
            "passive": sw.passive(i),
            "trials": {"/".join(k): v for k, v in sw.metrics[i].items()},
        }
        for i, cell in enumerate(result.cells)
    ]
    return {
        "plants_n": n,
        "seed": sw.seed,
        "duration_s": sw.duration_s,
        "wall_s": sw.wall_s,
        "workers": sw.workers,
        "executor": sw.executor,
        "passive_tol_J": PASSIVE_TOL_J,
        "ranges": [
            {
                "group": r.group,
                "changes": [
                    {"section": s, "field": f, "how": how, "lo": lo, "hi": hi}
                    for s, f, how, lo, hi in r.changes
                ],
            }
            for r in result.ranges
        ],
        "criteria": crits,
        "summary": summary,
        "non_passive": sum(not p["passive"] for p in plants),
        "largest_port_excess_J": max(excess),
        "plants": plants,
    }


def _range_text(r: DeviationRange) -> str:
    parts = []
    for _, f, how, lo, hi in r.changes:
        if how == "min":
            parts.append(f"{f} capped at {lo}")
        elif how == "×":
            parts.append(f"{f} ×{lo:g}..×{hi:g}")
        else:
            parts.append(f"{f} {lo:g}..{hi:g}")
    return f"{r.group}: " + ", ".join(parts)


def write_outputs(result: MonteCarloResult, out: Path) -> dict[str, Path]:
    """mc.json (:func:`summarize`) and mc.md into ``out``."""
    import json

    from bam_experiments.jsonable import json_ready

    doc = summarize(result)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "mc.json", "md": out / "mc.md"}
    paths["json"].write_text(json.dumps(json_ready(doc), indent=1) + "\n", encoding="utf-8")
    n = doc["plants_n"]
    lines = [
        f"# bam sweep --monte-carlo {n} — control on / control off on random plants "
        f"(seed {doc['seed']})",
        "",
        "Every plant has every deviation at once, each drawn uniformly within the sweep's range:",
        "",
        *[f"- {_range_text(r)}" for r in result.ranges],
        "",
        "Per criterion (ratio control on / control off, < 1: control on better): the plants "
        "where control on beats off, the median ratio, the worst plant with its two deviations "
        "farthest from nominal (ln(value / nominal)), and the deviation whose ln correlates most "
        "with ln(ratio) over the plants (Pearson r; an association, not a proof of cause).",
        "",
        "| criterion | on better | median | worst plant | its farthest deviations | "
        "most correlated |",
        "|---|---|---|---|---|---|",
    ]
    for c in doc["criteria"]:
        s = doc["summary"][c]
        w = s["worst"][0]
        far = ", ".join(f"{d['group']} {d['ln_from_nominal']:+.2f}" for d in w["deviations"][:2])
        corr = {g: r for g, r in s["correlation_ln_ratio"].items() if r is not None}
        top = max(corr, key=lambda g: abs(corr[g])) if corr else None
        lines.append(
            f"| {c} | {s['on_better']}/{n} ({100 * s['on_better_fraction']:.0f} %) | "
            f"{s['median_ratio']:.2f} | {w['plant']} ({w['ratio']:.2f}) | {far} | "
            + (f"{top} (r {corr[top]:+.2f})" if top else "— (too few plants)")
            + " |"
        )
    lines += [
        "",
        f"Passive at the user's port (largest port excess over the 8 trials ≤ "
        f"{PASSIVE_TOL_J:g} J): {n - doc['non_passive']}/{n} plants; largest excess "
        f"{doc['largest_port_excess_J']:.2e} J.",
        "",
    ]
    plants = sorted(doc["plants"], key=lambda p: -p["port_excess_J"])
    shown = plants if n <= 50 else plants[:20]
    if n > 50:
        lines += [f"The 20 largest port excesses (mc.json has all {n}):", ""]
    lines += ["| plant | port excess (J) | passive |", "|---|---|---|"]
    lines += [
        f"| {p['label']} | {p['port_excess_J']:.2e} | {'yes' if p['passive'] else 'NO'} |"
        for p in shown
    ]
    lines.append("")
    paths["md"].write_text("\n".join(lines), encoding="utf-8")
    return paths
