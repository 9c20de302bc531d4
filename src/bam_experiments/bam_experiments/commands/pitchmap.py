"""``bam pitchmap``: the pitch goals over the assumptions the paper does not give.

The pitch viscous and Coulomb trials, control off and on, at each point of
:data:`bam_experiments.pitch_goals.GRID`: the calibrated simulation with one assumption
overridden at a time (pitch inertia at r = 0, the dot's frequency and amplitude, the Coulomb
trial's C_ve level scale, the operator's stiffness and reaction delay) and 2-D slices where they
interact (inertia × frequency, inertia × C_ve level, stiffness × delay). The calibrated plant
(config/sim.yaml) is not changed: the overrides hold for the map only. Writes DIR/pitchmap.md and
pitchmap.json (per point the control-on goals, met or not, the worst shortfall and whether the
control-off rows stay within tolerance of the paper's) and the figures DIR/pitchmap.png (curves)
and pitchmap_slices.png. Deterministic for a seed whatever the number of workers. ``--set
NAME=VALUE`` runs one point instead; ``--quick``: two points, 8 s trials (the tests).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from bam_experiments.commands import BATCH_TRIAL, add_workers_argument, error, out_dir


def _assignment(raw: str) -> tuple[str, str]:
    name, sep, value = raw.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {raw!r}")
    return name.strip(), value.strip()


def register(subparsers: Any) -> None:
    """Add ``pitchmap`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "pitchmap",
        help="the pitch goals over the unstated assumptions (inertia, dot, C_ve, operator)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out", type=out_dir, default="out/pitchmap", help="output folder (default out/pitchmap)"
    )
    p.add_argument("--seed", type=int, default=0)
    add_workers_argument(p)
    p.add_argument(
        "--duration",
        type=BATCH_TRIAL,
        default=None,
        help="trial length (s; default the protocol's)",
    )
    p.add_argument(
        "--set",
        type=_assignment,
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="run one point with these assumptions overridden (repeatable; names: "
        "bam_experiments.pitch_goals.ASSUMPTIONS)",
    )
    p.add_argument("--quick", action="store_true", help="two points, 8 s trials")
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.commands.progress import Progress
    from bam_experiments.pitch_goals import (
        GRID,
        QUICK_GRID,
        MapPoint,
        check_overrides,
        run_pitch_map,
    )
    from bam_experiments.pitch_goals import _label as label
    from bam_experiments.pitch_map_outputs import report_lines, write_outputs
    from bam_experiments.protocols import load_config

    prog = "bam pitchmap"
    if args.duration is not None:
        try:  # one trial in each worker at a time
            BATCH_TRIAL.check(args.duration, parallel=args.workers)
        except argparse.ArgumentTypeError as exc:
            return error(f"argument --duration: {exc}", prog)
    points = QUICK_GRID if args.quick else GRID
    if args.set:
        try:
            ov = check_overrides(dict(args.set))
        except ValueError as exc:
            return error(f"argument --set: {exc}", prog)
        points = (MapPoint(label(list(ov.items())), "set", tuple(ov.items())),)
    try:
        cfg = load_config(args.sim_config)
    except (ValueError, OSError) as exc:
        return error(str(exc), prog)
    duration = args.duration if args.duration is not None else (8.0 if args.quick else None)
    bar = Progress(prog)
    try:
        result = run_pitch_map(
            cfg, points, seed=args.seed, duration_s=duration, workers=args.workers, progress=bar
        )
    except ValueError as exc:
        bar.done()
        return error(str(exc), prog)
    bar.done()
    paths = write_outputs(result, Path(args.out))
    sys.stdout.write("\n".join(report_lines(result)))
    print(
        f"{len(result.points)} points × 4 trials in {result.wall_s:.0f} s on {result.workers} "
        f"worker(s); wrote {', '.join(str(p) for p in paths.values())}"
    )
    return 0
