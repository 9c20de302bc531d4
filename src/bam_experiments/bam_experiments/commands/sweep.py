"""``bam sweep``: the protocol over a grid of plant deviations, control on against off.

Each cell of :data:`bam_experiments.sweep.GRID` is the calibrated plant with one deviation
(friction ±30 %, brake lag 15/25/30 ms, hysteresis ×0.5/×2/×3, LUT drift ±15 %, mass +25 %, F/T
noise ×2, operator stiffness ×0.5/×2, reaction delay 80/200 ms); in each the viscous and Coulomb
trials run on both axes with control off and on, in parallel worker processes. Writes DIR/sweep.md
and sweep.json (on/off ratios of RMS, ITAE and damping error, passivity at the user's port) and the
heat map DIR/sweep.png; lists every cell where control on is not better than off. Deterministic
for a seed whatever the number of workers. ``--quick``: three cells, short trials (the tests).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from bam_experiments.commands import BATCH_TRIAL, error, out_dir, workers


def register(subparsers: Any) -> None:
    """Add ``sweep`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "sweep",
        help="robustness sweep: the protocol over plant deviations, control on vs off",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out", type=out_dir, default="out/sweep", help="output folder (default out/sweep)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--workers",
        type=workers,
        default=os.cpu_count() or 1,
        help="worker processes (default: cores)",
    )
    p.add_argument(
        "--duration",
        type=BATCH_TRIAL,
        default=None,
        help="trial length (s; default the protocol's)",
    )
    p.add_argument("--quick", action="store_true", help="three cells, 8 s trials")
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.commands.progress import Progress
    from bam_experiments.protocols import load_config
    from bam_experiments.sweep import GRID, QUICK_GRID, run_sweep, write_outputs

    if args.duration is not None:
        try:  # one trial in each worker at a time
            BATCH_TRIAL.check(args.duration, parallel=args.workers)
        except argparse.ArgumentTypeError as exc:
            return error(f"argument --duration: {exc}", "bam sweep")
    try:
        cfg = load_config(args.sim_config)
    except (ValueError, OSError) as exc:
        return error(str(exc), "bam sweep")
    duration = args.duration if args.duration is not None else (8.0 if args.quick else None)
    bar = Progress("bam sweep")
    try:
        result = run_sweep(
            cfg,
            QUICK_GRID if args.quick else GRID,
            seed=args.seed,
            duration_s=duration,
            workers=args.workers,
            progress=bar,
        )
    except ValueError as exc:
        bar.done()
        return error(str(exc), "bam sweep")
    bar.done()
    paths = write_outputs(result, Path(args.out))
    sys.stdout.write(paths["md"].read_text(encoding="utf-8"))
    print(
        f"{len(result.cells)} cells × 8 trials in {result.wall_s:.0f} s on {result.workers} "
        f"worker(s); wrote {paths['md']}, {paths['json']} and {paths['png']}"
    )
    return 0
