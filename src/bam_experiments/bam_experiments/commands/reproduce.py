"""``bam reproduce``: the whole validation protocol → DIR/report.md, metrics.json, figures."""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any, TypedDict

from bam_experiments.calibration import METRIC_KEYS
from bam_experiments.commands import error, out_dir
from bam_experiments.figures import FIG2, FIG4, FIG5
from bam_experiments.jsonable import json_ready
from bam_experiments.paper import (
    ANALYSED_S,
    COULOMB_RMS,
    ITAE,
    OFF_TARGETS,
    TABLE1,
    TABLE2,
    TOLERANCES,
    VISCOUS,
)

TRIALS = [("friction", "linear", "off"), ("friction", "linear", "on")] + [
    (e, a, c) for e in ("viscous", "coulomb") for a in ("pitch", "linear") for c in ("off", "on")
]


def register(subparsers: Any) -> None:
    """Add ``reproduce`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "reproduce", help="run the whole validation protocol in simulation", description=__doc__
    )
    p.add_argument(
        "--out", type=out_dir, default="out/reproduce", help="output folder (default out/reproduce)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="shorter trials (protocol.quick_factor)")
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.set_defaults(func=run)


class _Bar:
    """Plain-text progress bar on stderr."""

    def __init__(self, total: float) -> None:
        self.total, self.done, self.t0, self._last = total, 0.0, time.perf_counter(), -1

    def show(self, label: str, frac: float, weight: float) -> None:
        x = (self.done + frac * weight) / self.total
        pct = int(100 * x)
        if pct == self._last and frac < 1.0:
            return
        self._last = pct
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        sys.stderr.write(f"\r[{bar}] {pct:3d}% {label:<24} {time.perf_counter() - self.t0:5.0f} s")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from bam_experiments.protocols import load_config, run_trial

    try:
        cfg = load_config(args.sim_config)
    except (ValueError, OSError) as exc:
        return error(str(exc), "bam reproduce")
    factor = float(cfg.protocol.get("quick_factor", 0.34)) if args.quick else 1.0
    durations = {e: float(cfg.protocol[e]["duration_s"]) * factor for e, _, _ in TRIALS}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bar = _Bar(sum(durations[e] for e, _, _ in TRIALS))
    results = {}
    for exp, axis, control in TRIALS:
        label = f"{exp} {axis} {control}"
        w = durations[exp]
        results[(exp, axis, control)] = run_trial(
            cfg,
            exp,
            axis,
            control,
            args.seed,
            durations[exp],
            progress=partial(_show, bar, label, w),
        )
        bar.done += w
    sys.stderr.write("\n")
    metrics = {f"{e}/{a}/{c}": json_ready(r.metrics) for (e, a, c), r in results.items()}
    metrics["_meta"] = {
        "seed": args.seed,
        "quick": args.quick,
        "wall_s": time.perf_counter() - bar.t0,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n", encoding="utf-8")
    report = _report(results, args)
    (out / "report.md").write_text(report, encoding="utf-8")
    _figures(results, cfg, out)
    print(report)
    print(f"wrote {out / 'report.md'}, {out / 'metrics.json'} and 3 figures")
    return 0


def _show(bar: _Bar, label: str, weight: float, frac: float) -> None:
    bar.show(label, frac, weight)


def _drop(off: float, on: float) -> str:
    return f"{100.0 * (off - on) / off:.0f} %" if off else "n/a"


class Goals(TypedDict):
    """The control-on goals' thresholds (fractions)."""

    slope_within: float
    r2_min: float
    coulomb_rms_drop: float
    itae_drop: dict[str, float]


_ITAE_UNIT = {"pitch": "N·m·s²", "linear": "N·s²"}

GOALS: Goals = {
    "slope_within": 0.01,
    "r2_min": 0.98,
    "coulomb_rms_drop": 0.50,
    "itae_drop": {"viscous": 0.79, "coulomb": 0.67},
}
"""The control-on goals of the reproduction: viscous slope within 1 % of 44 N·s/m and R² ≥ 0.98
on both axes, Coulomb RMS drop ≥ 50 %, ITAE drop ≥ 79 % (viscous) and ≥ 67 % (Coulomb) on both
axes (the paper's own drops); drops are compared in whole percent, as they are stated."""


def _within(name: str, ours: float, paper: float) -> bool:
    kind, tol = TOLERANCES[name]
    return abs(ours - paper) <= (tol * abs(paper) if kind == "relative" else tol)


def goal_rows(r: dict) -> list[tuple[str, str, bool]]:
    """(goal, ours, met) rows: the calibrated control-off numbers within their tolerances
    (bam_experiments.paper.TOLERANCES; our ITAE on the paper's trial length,
    ``itae_paper_length``) and the control-on goals (:data:`GOALS`)."""
    rows: list[tuple[str, str, bool]] = []
    for (exp, axis), targets in OFF_TARGETS.items():
        m = r[(exp, axis, "off")]
        for name, paper in targets.items():
            ours = float(m[METRIC_KEYS[name]])
            kind, tol = TOLERANCES[name]
            band = f"±{100 * tol:.0f} %" if kind == "relative" else f"±{tol}"
            rows.append(
                (
                    f"off {exp} {axis} {name} within {band} of {paper:.4g}",
                    f"{ours:.4g}",
                    _within(name, ours, paper),
                )
            )
    for axis in ("pitch", "linear"):
        m = r[("viscous", axis, "on")]
        slope, r2 = float(m["damping_estimate"]), float(m["damping_r2"])
        rows.append(
            (
                f"on viscous {axis} slope within 1 % of 44 N·s/m",
                f"{slope:.2f}",
                abs(slope - 44.0) <= GOALS["slope_within"] * 44.0,
            )
        )
        rows.append((f"on viscous {axis} R² ≥ 0.98", f"{r2:.3f}", r2 >= GOALS["r2_min"]))
    for axis in ("pitch", "linear"):
        off, on = (float(r[("coulomb", axis, c)]["rms_error_joint"]) for c in ("off", "on"))
        drop = (off - on) / off
        rows.append(
            (
                f"Coulomb {axis} RMS drop ≥ 50 %",
                f"{100 * drop:.0f} %",
                round(100 * drop) >= round(100 * GOALS["coulomb_rms_drop"]),
            )
        )
    for exp in ("viscous", "coulomb"):
        need = GOALS["itae_drop"][exp]
        for axis in ("pitch", "linear"):
            off, on = (float(r[(exp, axis, c)]["itae_paper_length"]) for c in ("off", "on"))
            drop = (off - on) / off
            rows.append(
                (
                    f"{exp} {axis} ITAE drop ≥ {100 * need:.0f} %",
                    f"{100 * drop:.0f} %",
                    round(100 * drop) >= round(100 * need),
                )
            )
    return rows


def side_by_side(r: dict) -> list[str]:
    """The main table: ours beside the paper's for every number of §4.2 and Table IV, control off
    and on (markdown lines); RMS and ITAE in joint units (N·m pitch, N linear), our ITAE on the
    paper's trial length (``itae_paper_length``)."""
    lines = [
        "| quantity | control off: ours | paper | control on: ours | paper |",
        "|---|---|---|---|---|",
    ]

    on_off = ("off", "on")

    def row(label: str, ours: list[str], paper: list[str]) -> str:
        """One table line: ours and the paper's, control off then on."""
        cells = [ours[0], paper[0], ours[1], paper[1]]
        return f"| {label} | " + " | ".join(cells) + " |"

    for axis in ("pitch", "linear"):
        ms = [r[("viscous", axis, c)] for c in on_off]
        lines.append(
            row(
                f"viscous 44 N·s/m, {axis}: slope (N·s/m)",
                [
                    f"{m['damping_estimate']:.2f} ± {m['damping_se']:.2f} "
                    f"(R² {m['damping_r2']:.3f})"
                    for m in ms
                ],
                ["{} ± {} (R² {})".format(*VISCOUS[(axis, c)]) for c in on_off],
            )
        )
    for axis, unit in (("pitch", "N·m"), ("linear", "N")):
        lines.append(
            row(
                f"Coulomb, {axis}: RMS error ({unit})",
                [f"{r[('coulomb', axis, c)]['rms_error_joint']:.2f}" for c in on_off],
                [f"{COULOMB_RMS[(axis, c)]}" for c in on_off],
            )
        )
    for exp in ("viscous", "coulomb"):
        for axis in ("pitch", "linear"):
            lines.append(
                row(
                    f"Table IV ITAE, {exp} {axis} ({_ITAE_UNIT[axis]}, on {ANALYSED_S:g} s)",
                    [f"{r[(exp, axis, c)]['itae_paper_length']:.0f}" for c in on_off],
                    [f"{ITAE[(exp, axis, c)]:.0f}" for c in on_off],
                )
            )
    for exp, what in (
        ("coulomb", "rms_error_joint"),
        ("viscous", "itae_paper_length"),
        ("coulomb", "itae_paper_length"),
    ):
        for axis in ("pitch", "linear"):
            off, on = (float(r[(exp, axis, c)][what]) for c in ("off", "on"))
            if what == "rms_error_joint":
                po, pn = COULOMB_RMS[(axis, "off")], COULOMB_RMS[(axis, "on")]
                label = f"Coulomb {axis} RMS drop"
            else:
                po, pn = ITAE[(exp, axis, "off")], ITAE[(exp, axis, "on")]
                label = f"{exp} {axis} ITAE drop"
            lines.append(f"| {label} | | | {_drop(off, on)} | {_drop(po, pn)} |")
    for axis in ("pitch", "linear"):
        cells = [
            f"{100 * (r[(e, axis, 'on')].get('free_fraction') or 0.0):.0f} %"
            for e in ("viscous", "coulomb")
        ]
        lines.append(
            f"| free mode, control on, {axis}: viscous / Coulomb | | | {' / '.join(cells)} | |"
        )
    return lines


def _breakaway_row(f0: dict[str, Any]) -> list[str]:
    """Table I's extra rows: the breakaway force at rest (beyond the paper, which has none) that
    the static-friction assist is set from, and its gain bound."""
    if f0.get("fs") is None:
        return []
    return [
        f"| F̂s breakaway at rest (N), beyond the paper | {f0['fs']:.2f} | {f0['fs_sd']:.2f} | | | "
        f"{f0['truth_fs']:.2f} (= s·F_c + drag) |",
        f"| static gain bound 1 − 2σ_s/F̂s | {f0['fs_gain_bound']:.3f} | | | | |",
    ]


def _report(results: dict, args: argparse.Namespace) -> str:
    r = {k: v.metrics for k, v in results.items()}
    f0, f1 = r[("friction", "linear", "off")], r[("friction", "linear", "on")]
    t1, t2 = TABLE1, TABLE2
    analysed = r[("viscous", "pitch", "on")]["analysed_s"]
    goals = goal_rows(r)
    lines = [
        "# bam reproduce — simulated validation protocol",
        "",
        f"seed {args.seed}{', quick' if args.quick else ''}; settle interval "
        f"{f0['settle_s']} s discarded; every number is from the simulated BAM "
        "(config/sim.yaml, calibrated on the control-off trials only: `bam calibrate`), "
        "the paper's beside it.",
        "",
        "## §4.2 and Table IV, control off and on",
        "",
        *side_by_side(r),
        "",
        f"ITAE grows with the trial length (∝ T²), so ours is reported on the paper's trial "
        f"length, the {ANALYSED_S:g} s its Coulomb RMS and ITAE imply (bam_experiments.paper): "
        f"ours integrate over {analysed:.1f} s after settling, × ({ANALYSED_S:g} s / "
        f"{analysed:.1f} s)² = {(ANALYSED_S / analysed) ** 2:.3g}.",
        "",
        "## Goals of the reproduction",
        "",
        "| goal | ours | met |",
        "|---|---|---|",
        *[f"| {g} | {o} | {'yes' if ok else 'NO'} |" for g, o, ok in goals],
        "",
        "## Table I — friction, no compensation (linear axis)",
        "",
        "| parameter | ours | ours SD | paper | paper SD | simulated truth |",
        "|---|---|---|---|---|---|",
        f"| F̂c (N) | {f0['fc']:.2f} | {f0['fc_sd']:.2f} | {t1['fc']} | {t1['fc_sd']} | "
        f"{f0['truth_fc']:.2f} (= {f0['truth_fc_plant_only']} + brake drag "
        f"{f0['truth_brake_drag_n']:.2f}) |",
        f"| B̂ (N·s/m) | {f0['b']:.2f} | {f0['b_sd']:.2f} | {t1['b']} | {t1['b_sd']} | "
        f"{f0['truth_b']} |",
        f"| α (s/m) | {f0['alpha']:.1f} | {f0['alpha_sd']:.1f} | {t1['alpha']} | {t1['alpha_sd']}"
        f" | {f0['truth_alpha']} (fit to the plant's mean friction: {f0['truth_alpha_fit']:.1f}) |",
        f"| σ² (N²) | {f0['sigma2']:.2f} | | {t1['sigma2']} | | {f0['truth_sigma2']} (noise w) |",
        f"| Kc bound (6) | {f0['kc_bound']:.3f} | | {t1['kc_bound']} | | |",
        f"| cancelled ratio | {f0['cancelled_ratio']:.2f} | | {t1['cancelled_ratio']} | | |",
        *_breakaway_row(f0),
        "",
        f"F̂c − truth = {(f0['fc'] - f0['truth_fc']):+.2f} N = "
        f"{(f0['fc'] - f0['truth_fc']) / f0['fc_sd']:+.1f} SD; "
        f"B̂ − truth = {(f0['b'] - f0['truth_b']):+.2f} N·s/m = "
        f"{(f0['b'] - f0['truth_b']) / f0['b_sd']:+.1f} SD. SDs are corrected for the "
        "correlation of the band-limited friction noise (1 kHz residuals are not independent). "
        f"σ² includes the {100 * f0.get('rest_fraction', 0.0):.0f} % of samples at rest at "
        f"reversals; moving samples alone: {f0.get('sigma2_moving', float('nan')):.2f} N².",
        "",
        "## Table II — friction with compensation at Kc = controller kc (linear axis)",
        "",
        "| parameter | ours | ours SD | paper | paper SD |",
        "|---|---|---|---|---|",
        f"| F̂c (N) | {f1['fc']:.2f} | {f1['fc_sd']:.2f} | {t2['fc']} | {t2['fc_sd']} |",
        f"| B̂ (N·s/m) | {f1['b']:.2f} | {f1['b_sd']:.2f} | {t2['b']} | {t2['b_sd']} |",
        f"| α (s/m) | {f1['alpha']:.1f} | {f1['alpha_sd']:.1f} | {t2['alpha']} | "
        f"{t2['alpha_sd']} |",
        "",
        f"Motor mode {100 * f1['motor_fraction']:.0f} % of the time. Free-motion residual "
        f"(mean |f_u,x|, N) per speed bin {f1['residual_edges']} m/s: off +"
        f"{_fmt(f0['residual_pos'])} / −{_fmt(f0['residual_neg'])}; on +"
        f"{_fmt(f1['residual_pos'])} / −{_fmt(f1['residual_neg'])}.",
        "",
        f"Figures: {FIG2}, {FIG4} (viscous trials), {FIG5} (Coulomb trials).",
        "",
    ]
    return "\n".join(lines)


def _fmt(xs: list) -> str:
    return "[" + ", ".join("–" if x is None else f"{x:.1f}" for x in xs) + "]"


def _figures(results: dict, cfg: Any, out: Path) -> None:
    """Figs. 2, 4, 5 of the batch trials (:mod:`bam_experiments.figures`)."""
    from bam_experiments import figures as fg
    from bam_experiments.analysis import JOINT_INDEX
    from bam_experiments.protocols import _trial_ve

    cp = cfg.controller

    def friction(c: str, title: str, comp: fg.Compensator | None = None) -> fg.FrictionPanel:
        ex = results[("friction", "linear", c)].extra
        return fg.FrictionPanel(
            title, ex["velocity"], ex["friction"], ex["fit"], "simulated data", comp
        )

    def field(exp: str, axis: str, **kw: Any) -> fg.FieldPanel:
        series = [
            fg.FieldSeries(f"control {c}", fg.mode_colour(c), results[(exp, axis, c)].extra)
            for c in ("off", "on")
        ]
        return fg.FieldPanel(f"{exp} field, {axis} axis", axis, series, **kw)

    def commanded_nspm(axis: str) -> float:
        return float(_trial_ve(cfg, "viscous", axis).params.damping_ns_per_m[JOINT_INDEX[axis]])

    comp = fg.Compensator(
        cp.fc_hat_n, cp.b_hat_nspm, cp.alpha_spm, cp.kc, f"compensator (2), Kc = {cp.kc}"
    )
    fg.fig2_friction(
        [friction("off", "A) no compensation", comp), friction("on", f"B) Kc = {cp.kc:.3f}")], out
    )
    axes = ("pitch", "linear")
    fg.fig4_force_velocity(
        [field("viscous", a, commanded_nspm=commanded_nspm(a)) for a in axes], out
    )
    fg.fig5_force_tracking(
        [field("coulomb", "pitch"), field("coulomb", "linear", coulomb_n=cp.fc_hat_n)], out
    )
