"""The outputs of ``bam pitchmap`` (:mod:`bam_experiments.pitch_goals`): the map as JSON, as a
markdown table, and its figures (one-at-a-time curves per goal; the 2-D slices as heat maps of
the worst goal's shortfall)."""

from __future__ import annotations

import dataclasses
from typing import Any

from bam_experiments.pitch_goals import _SHORT, ASSUMPTIONS, GOALS, PitchMap

__all__ = ["report_lines", "to_json", "write_outputs"]

_METRICS = (
    ("r2", "viscous R² (on)", "r2_min"),
    ("viscous_itae_drop", "viscous ITAE drop", "viscous"),
    ("coulomb_rms_drop", "Coulomb RMS drop", "coulomb_rms_drop"),
    ("coulomb_itae_drop", "Coulomb ITAE drop", "coulomb"),
)


def _goal_of(key: str) -> float:
    if key in ("viscous", "coulomb"):
        return float(GOALS["itae_drop"][key])
    return float(GOALS[key])


def to_json(result: PitchMap) -> dict[str, Any]:
    """The map as a JSON-ready document: settings, the calibrated point, every point's
    overrides, trials and goals."""
    return {
        "seed": result.seed,
        "duration_s": result.duration_s,
        "wall_s": result.wall_s,
        "workers": result.workers,
        "assumptions": {k: dataclasses.asdict(a) for k, a in ASSUMPTIONS.items()},
        "calibrated": result.calibrated,
        "goals": GOALS,
        "points": [
            {
                "label": p.label,
                "group": p.group,
                "overrides": dict(p.overrides),
                "trials": {"/".join(k): v for k, v in result.trials[i].items()},
                **result.goals(i),
            }
            for i, p in enumerate(result.points)
        ],
    }


def _pct(x: float) -> str:
    return f"{100.0 * x:.0f} %"


def report_lines(result: PitchMap) -> list[str]:
    """The map as markdown: one row per point (control-on values, goals met, shortfall,
    control-off rows within tolerance)."""
    length = (
        "the protocol's trial length"
        if result.duration_s is None
        else f"{result.duration_s:g} s trials"
    )
    lines = [
        f"# bam pitchmap — the pitch goals over the unstated assumptions (seed {result.seed}, "
        f"{length})",
        "",
        "Calibrated point: "
        + ", ".join(
            f"{_SHORT[k]} {v:g} {ASSUMPTIONS[k].unit}" for k, v in result.calibrated.items()
        )
        + ". Goals (control on): R² ≥ 0.98, viscous ITAE drop ≥ 79 %, Coulomb RMS drop ≥ 50 %, "
        "Coulomb ITAE drop ≥ 67 %; shortfall: the worst goal's gap in percentage points (R² in "
        "hundredths); off rows: the control-off slope, R², RMS and ITAE within the calibration's "
        "tolerances of the paper's.",
        "",
        "| point | group | slope | R² | visc. ITAE drop | Coul. RMS drop | Coul. ITAE drop | "
        "goals met | shortfall (pp) | off rows within tol. |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, p in enumerate(result.points):
        g = result.goals(i)
        v = g["values"]
        bad_off = [k for k, ok in g["off_within_tolerance"].items() if not ok]
        lines.append(
            f"| {p.label} | {p.group} | {v['slope']:.2f} | {v['r2']:.3f} | "
            f"{_pct(v['viscous_itae_drop'])} | {_pct(v['coulomb_rms_drop'])} | "
            f"{_pct(v['coulomb_itae_drop'])} | {sum(g['met'].values())}/{len(g['met'])} | "
            f"{g['shortfall_pp']:.1f} | {'yes' if not bad_off else 'no: ' + ', '.join(bad_off)} |"
        )
    lines.append("")
    return lines


def write_outputs(result: PitchMap, out: Any) -> dict[str, Any]:
    """pitchmap.json, pitchmap.md, the curves pitchmap.png and (with 2-D slices)
    pitchmap_slices.png into ``out``."""
    import json
    from pathlib import Path

    from bam_experiments.jsonable import json_ready

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "pitchmap.json", "md": out / "pitchmap.md", "png": out / "pitchmap.png"}
    paths["json"].write_text(json.dumps(json_ready(to_json(result)), indent=1) + "\n", "utf-8")
    paths["md"].write_text("\n".join(report_lines(result)), encoding="utf-8")
    _curves_figure(result, paths["png"])
    if any(" × " in p.group for p in result.points):
        paths["slices_png"] = out / "pitchmap_slices.png"
        _slices_figure(result, paths["slices_png"])
    return paths


def _curves_figure(result: PitchMap, path: Any) -> None:
    """One column per assumption (its one-at-a-time curve through the calibrated point), one row
    per goal; the goal as a dashed line, the calibrated value as a dotted one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in ASSUMPTIONS if any(p.group == n for p in result.points)] or list(
        ASSUMPTIONS
    )
    fig, axes = plt.subplots(
        len(_METRICS),
        len(names),
        figsize=(2.3 * len(names), 1.9 * len(_METRICS)),
        sharey="row",
        squeeze=False,
        layout="constrained",
    )
    cal = [i for i, p in enumerate(result.points) if p.group == "calibrated"]
    for j, name in enumerate(names):
        idx = sorted(
            [i for i, p in enumerate(result.points) if p.group == name] + cal,
            key=lambda i: result.value(i, name),
        )
        xs = [result.value(i, name) for i in idx]
        for row, (key, title, goal) in enumerate(_METRICS):
            ax = axes[row][j]
            scale = 1.0 if key == "r2" else 100.0
            ys = [scale * result.goals(i)["values"][key] for i in idx]
            ax.plot(xs, ys, "o-", color="tab:blue", ms=3)
            ax.axhline(scale * _goal_of(goal), color="tab:red", ls="--", lw=1)
            ax.axvline(result.calibrated[name], color="grey", ls=":", lw=1)
            if j == 0:
                ax.set_ylabel(title + ("" if key == "r2" else " (%)"), fontsize=8)
            if row == len(_METRICS) - 1:
                ax.set_xlabel(f"{_SHORT[name]} ({ASSUMPTIONS[name].unit})", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(
        "pitch goals, one assumption at a time (dashed: goal; dotted: calibrated value)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _slices_figure(result: PitchMap, path: Any) -> None:
    """One heat map per 2-D slice: the worst goal's shortfall (pp), each cell annotated with the
    viscous ITAE / Coulomb RMS / Coulomb ITAE drops (%) and R²."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups = list(dict.fromkeys(p.group for p in result.points if " × " in p.group))
    fig, axes = plt.subplots(
        1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False, layout="constrained"
    )
    im = None
    for ax, group in zip(axes[0], groups, strict=True):
        a, b = group.split(" × ")
        members = [
            i
            for i, p in enumerate(result.points)
            if p.group in (group, a, b, "calibrated") and all(n in (a, b) for n, _ in p.overrides)
        ]
        avals = sorted({result.value(i, a) for i in members})
        bvals = sorted({result.value(i, b) for i in members})
        data = np.full((len(avals), len(bvals)), np.nan)
        for i in members:
            ia, ib = avals.index(result.value(i, a)), bvals.index(result.value(i, b))
            g = result.goals(i)
            data[ia, ib] = g["shortfall_pp"]
            v = g["values"]
            ax.text(
                ib,
                ia,
                f"{100 * v['viscous_itae_drop']:.0f}/{100 * v['coulomb_rms_drop']:.0f}/"
                f"{100 * v['coulomb_itae_drop']:.0f}\nR² {v['r2']:.3f}"
                + ("" if g["off_all_within"] else "\noff ✗"),
                ha="center",
                va="center",
                fontsize=6,
            )
        im = ax.imshow(data, cmap="RdYlGn_r", vmin=0.0, vmax=30.0, origin="lower", aspect="auto")
        ax.set_xticks(range(len(bvals)), [f"{x:g}" for x in bvals], fontsize=7)
        ax.set_yticks(range(len(avals)), [f"{x:g}" for x in avals], fontsize=7)
        ax.set_xlabel(f"{_SHORT[b]} ({ASSUMPTIONS[b].unit})", fontsize=8)
        ax.set_ylabel(f"{_SHORT[a]} ({ASSUMPTIONS[a].unit})", fontsize=8)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label="worst shortfall (pp)")
    fig.suptitle(
        "2-D slices: drops visc. ITAE / Coul. RMS / Coul. ITAE (%), R²; "
        "off ✗: a control-off row leaves its tolerance",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
