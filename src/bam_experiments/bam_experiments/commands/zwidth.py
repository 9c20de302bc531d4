"""``bam zwidth``: largest Cartesian damping rendered without sustained oscillation, per r, with
and without gain scheduling (paper Sec. 5: 122 N·s/m at r = 1.25 m); see bam_experiments.zwidth."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from bam_driver.velocity import ESTIMATORS
from bam_experiments.commands import add_trial_options, error
from bam_experiments.jsonable import json_ready


def register(subparsers: Any) -> None:
    """Add ``zwidth`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "zwidth",
        help="z-width of damping per r (bisection, simulated BAM), scheduling gain",
        description="Per radius r: a step in commanded Cartesian damping along e_φ while the "
        "operator moves; bisection for the largest damping whose force error has no "
        "sustained oscillation (median 0.5 s-block RMS above 3 Hz, from 1 s after "
        "the step, <= max(2 N, 5 %% of the commanded force RMS)). Runs both "
        "gain_schedule none and inertia in the same sweep.",
    )
    p.add_argument(
        "--r",
        type=float,
        nargs="+",
        default=[0.5, 0.75, 1.0, 1.25],
        help="radii (m), default 0.5 0.75 1.0 1.25",
    )
    p.add_argument("--damping-min", type=float, default=20.0, help="bisection low end (N·s/m)")
    p.add_argument("--damping-max", type=float, default=600.0, help="bisection high end (N·s/m)")
    p.add_argument("--tol", type=float, default=5.0, help="bisection resolution (N·s/m)")
    p.add_argument(
        "--estimator",
        nargs="+",
        choices=ESTIMATORS,
        default=["ls"],
        help="velocity estimator(s): ls (the driver's), deadband, foaw",
    )
    p.add_argument(
        "--schedule",
        nargs="+",
        choices=("none", "inertia"),
        default=["none", "inertia"],
        help="gain schedules to compare",
    )
    add_trial_options(p, 3.5, 1, "zwidth.json and zwidth.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.zwidth import ZWidthConfig, plot, run_trial, zwidth

    try:
        cfg = ZWidthConfig(
            radii_m=tuple(args.r),
            damping_min=args.damping_min,
            damping_max=args.damping_max,
            tol_ns_per_m=args.tol,
            duration_s=args.duration,
            seed=args.seed,
        )
    except ValueError as exc:
        return error(str(exc), "bam zwidth")
    quiet = args.json
    results, runtime = zwidth(
        cfg,
        schedules=args.schedule,
        estimators=args.estimator,
        progress=None if quiet else (lambda s: print(s, file=sys.stderr)),
    )
    table = []
    for est in args.estimator:
        for r in cfg.radii_m:
            row: dict[str, Any] = {"r_m": r, "estimator": est}
            for res in results:
                if res.estimator == est and res.r_m == r:
                    row[res.schedule] = res.zwidth
                    row[res.schedule + "_censored"] = res.censored
            if "none" in row and "inertia" in row:
                row["gain_ns_per_m"] = row["inertia"] - row["none"]
            table.append(row)
    doc = {
        "config": cfg.__dict__ | {"radii_m": list(cfg.radii_m)},
        "table": table,
        "runtime_s": runtime,
        "trials": sum(len(x.trials) for x in results),
        "results": [x.to_dict() for x in results],
        "paper_1p25m_ns_per_m": 122.0,
    }
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "zwidth.json").write_text(json.dumps(json_ready(doc), indent=1))
        examples = []
        r_hi = max(cfg.radii_m)
        none_z = next((x.zwidth for x in results if x.r_m == r_hi and x.schedule == "none"), None)
        if none_z is not None:
            b_ex = min(none_z + 40.0, cfg.damping_max)
            for sched in args.schedule:
                examples.append(
                    run_trial(
                        r_hi,
                        b_ex,
                        cfg,
                        schedule=sched,
                        estimator=args.estimator[0],
                        keep_signals=True,
                    )
                )
        plot(results, cfg, args.out / "zwidth.png", examples)
    if args.json:
        print(json.dumps(json_ready(doc)))
        return 0
    print(f"{'r (m)':>6} {'estimator':>9} {'none':>8} {'inertia':>8} {'gain':>7}   (N·s/m)")
    for row in table:

        def cell(k: str, row: dict[str, Any] = row) -> str:
            if k not in row:
                return "-"
            c = row.get(k + "_censored", "")
            return (">=" if c == "above" else "<" if c == "below" else "") + f"{row[k]:.0f}"

        gain = f"{row['gain_ns_per_m']:+.0f}" if "gain_ns_per_m" in row else "-"
        print(
            f"{row['r_m']:>6.2f} {row['estimator']:>9} {cell('none'):>8} "
            f"{cell('inertia'):>8} {gain:>7}"
        )
    print(
        f"paper (real device): 122 N·s/m at r = 1.25 m; {doc['trials']} trials in {runtime:.1f} s"
    )
    if args.out is not None:
        print(f"wrote {args.out / 'zwidth.json'} and {args.out / 'zwidth.png'}")
    return 0
