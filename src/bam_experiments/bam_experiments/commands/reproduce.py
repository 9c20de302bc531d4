"""``bam reproduce``: the whole validation protocol → DIR/report.md, metrics.json, figures."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bam_experiments.commands.experiment import error
from bam_experiments.figures import FIG2, FIG4, FIG5
from bam_experiments.jsonable import json_ready

PAPER = {
    "table1": {
        "fc": 15.81,
        "fc_sd": 0.05,
        "b": 7.59,
        "b_sd": 0.04,
        "alpha": 19.72,
        "alpha_sd": 0.20,
        "sigma2": 5.47,
        "kc_bound": 0.704,
        "cancelled_ratio": 0.54,
    },
    "table2": {
        "fc": 5.75,
        "fc_sd": 0.06,
        "b": 0.0013,
        "b_sd": 0.10,
        "alpha": 13.83,
        "alpha_sd": 0.29,
    },
    "viscous": {
        ("pitch", "off"): (33.94, 0.085, 0.92),
        ("pitch", "on"): (45.69, 0.56, 0.98),
        ("linear", "off"): (49.33, 0.24, 0.83),
        ("linear", "on"): (44.77, 0.081, 0.98),
    },
    "coulomb_rms": {
        ("pitch", "off"): 3.93,
        ("pitch", "on"): 2.07,
        ("linear", "off"): 8.15,
        ("linear", "on"): 3.94,
    },
    "itae": {
        ("viscous", "pitch", "on"): 456,
        ("viscous", "pitch", "off"): 2160,
        ("coulomb", "pitch", "on"): 620,
        ("coulomb", "pitch", "off"): 1900,
        ("viscous", "linear", "on"): 436,
        ("viscous", "linear", "off"): 2630,
        ("coulomb", "linear", "on"): 1180,
        ("coulomb", "linear", "off"): 3940,
    },
}

TRIALS = [("friction", "linear", "off"), ("friction", "linear", "on")] + [
    (e, a, c) for e in ("viscous", "coulomb") for a in ("pitch", "linear") for c in ("off", "on")
]


def register(subparsers: Any) -> None:
    """Add ``reproduce`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "reproduce", help="run the whole validation protocol in simulation", description=__doc__
    )
    p.add_argument("--out", default="out/reproduce", help="output folder (default out/reproduce)")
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
            progress=lambda f, label=label, w=w: bar.show(label, f, w),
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
    (out / "report.md").write_text(_report(results, args), encoding="utf-8")
    _figures(results, cfg, out)
    print(f"wrote {out / 'report.md'}, {out / 'metrics.json'} and 3 figures")
    return 0


def _drop(off: float, on: float) -> str:
    return f"{100.0 * (off - on) / off:.0f} %" if off else "n/a"


def _report(results: dict, args: argparse.Namespace) -> str:
    r = {k: v.metrics for k, v in results.items()}
    f0, f1 = r[("friction", "linear", "off")], r[("friction", "linear", "on")]
    t1, t2 = PAPER["table1"], PAPER["table2"]
    lines = [
        "# bam reproduce — simulated validation protocol",
        "",
        f"seed {args.seed}{', quick' if args.quick else ''}; settle interval "
        f"{f0['settle_s']} s discarded; every number is from the simulated BAM "
        "(config/sim.yaml), the paper's beside it.",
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
        "## §4.2 — viscous field 44 N·s/m (Fig. 4)",
        "",
        "| axis | control | ours B̂ve ± SE (N·s/m) | ours R² | paper | paper R² | ours RMS (N) |",
        "|---|---|---|---|---|---|---|",
    ]
    for axis in ("pitch", "linear"):
        for c in ("off", "on"):
            m = r[("viscous", axis, c)]
            pb, pse, pr2 = PAPER["viscous"][(axis, c)]
            lines.append(
                f"| {axis} | {c} | {m['damping_estimate']:.2f} ± {m['damping_se']:.3f}"
                f" | {m['damping_r2']:.3f} | {pb} ± {pse} | {pr2} | "
                f"{m['rms_error']:.2f} |"
            )
    lines += [
        "",
        "## §4.2 — non-linear Coulomb field (Fig. 5): RMS force error",
        "",
        "| axis | off (ours) | on (ours) | drop | paper off | paper on | paper drop |",
        "|---|---|---|---|---|---|---|",
    ]
    for axis in ("pitch", "linear"):
        off, on = (r[("coulomb", axis, c)]["rms_error_joint"] for c in ("off", "on"))
        po, pn = PAPER["coulomb_rms"][(axis, "off")], PAPER["coulomb_rms"][(axis, "on")]
        unit = r[("coulomb", axis, "on")]["joint_unit"]
        lines.append(
            f"| {axis} ({unit}) | {off:.2f} | {on:.2f} | {_drop(off, on)} | {po} | "
            f"{pn} | {_drop(po, pn)} |"
        )
    lines += [
        "",
        "## Table IV — ITAE (joint units: N·m·s² pitch, N·s² linear)",
        "",
        "| VE | axis | on (ours) | off (ours) | drop | paper on | paper off | paper drop |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for exp in ("viscous", "coulomb"):
        for axis in ("pitch", "linear"):
            on, off = (r[(exp, axis, c)]["itae_joint"] for c in ("on", "off"))
            pn, po = PAPER["itae"][(exp, axis, "on")], PAPER["itae"][(exp, axis, "off")]
            lines.append(
                f"| {exp} | {axis} | {on:.0f} | {off:.0f} | {_drop(off, on)} | {pn} | "
                f"{po} | {_drop(po, pn)} |"
            )
    lines += [
        "",
        "ITAE grows with the trial length (∝ T²); ours integrate over "
        f"{r[('viscous', 'pitch', 'on')]['duration_s'] - f0['settle_s']:.0f} s after "
        "settling; the paper's trial lengths are not given, so compare the drops.",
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

    comp = fg.Compensator(cp.fc_hat, cp.b_hat, cp.alpha, cp.kc, f"compensator (2), Kc = {cp.kc}")
    fg.fig2_friction(
        [friction("off", "A) no compensation", comp), friction("on", f"B) Kc = {cp.kc:.3f}")], out
    )
    axes = ("pitch", "linear")
    fg.fig4_force_velocity(
        [field("viscous", a, commanded_nspm=commanded_nspm(a)) for a in axes], out
    )
    fg.fig5_force_tracking(
        [field("coulomb", "pitch"), field("coulomb", "linear", coulomb_n=cp.fc_hat)], out
    )
