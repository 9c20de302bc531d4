"""``bam sweep``: the protocol over a grid of plant deviations, control on against off.

Each cell of :data:`bam_experiments.sweep.GRID` is the calibrated plant with one deviation
(friction ±30 %, brake lag 15/25/30 ms, hysteresis ×0.5/×2/×3, LUT drift ±15 %, mass +25 %, F/T
noise ×2, operator stiffness ×0.5/×2, reaction delay 80/200 ms); in each the viscous and Coulomb
trials run on both axes with control off and on, in parallel worker processes. Writes DIR/sweep.md
and sweep.json (on/off ratios of RMS, ITAE and damping error, passivity at the user's port) and the
heat map DIR/sweep.png; lists every cell where control on is not better than off. Deterministic
for a seed whatever the executor and the number of workers. ``--quick``: three cells, short
trials (the tests).

``--monte-carlo N``: instead of the grid, N random plants drawn under ``--seed``, each with every
deviation at once within the grid's ranges (:mod:`bam_experiments.monte_carlo`); writes DIR/mc.md
and mc.json (per criterion the fraction of plants where control on beats off, the worst plants
and their deviations, the port excess of every plant). ``--executor``: local processes (default),
a Dask cluster on 127.0.0.1 for this run, or a running Dask scheduler
(:mod:`bam_experiments.executors`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from bam_experiments.commands import (
    BATCH_TRIAL,
    add_workers_argument,
    error,
    out_dir,
    whole_number,
)
from bam_experiments.executors import add_executor_argument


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
    add_workers_argument(p)
    p.add_argument(
        "--duration",
        type=BATCH_TRIAL,
        default=None,
        help="trial length (s; default the protocol's)",
    )
    add_executor_argument(p)
    p.add_argument("--quick", action="store_true", help="three cells, 8 s trials")
    p.add_argument(
        "--monte-carlo",
        type=whole_number("plant", "plants"),
        default=None,
        metavar="N",
        help="N random plants, every deviation at once within the grid's ranges, instead of the "
        "grid (mc.md, mc.json; --quick: 8 s trials)",
    )
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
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
    if args.monte_carlo is not None:
        return _monte_carlo(args, cfg, duration)
    grid = QUICK_GRID if args.quick else GRID
    done = _run_and_report(
        args, "bam sweep", partial(run_sweep, cfg, grid, duration_s=duration), write_outputs
    )
    if isinstance(done, int):
        return done
    result, paths = done
    print(
        f"{len(result.cells)} cells × 8 trials in {result.wall_s:.0f} s on {_where(result)}; "
        f"wrote {paths['md']}, {paths['json']} and {paths['png']}"
    )
    return 0


def _where(result: Any) -> str:
    """Where a sweep's trials ran, for its closing line."""
    from bam_experiments.executors import PROCESSES

    if result.executor == PROCESSES:
        return f"{result.workers} worker(s)"
    if result.executor.startswith("dask://"):
        return result.executor
    return f"{result.executor} ({result.workers} worker(s))"


def _run_and_report(
    args: argparse.Namespace,
    title: str,
    run: Callable[..., Any],
    write: Callable[[Any, Path], dict[str, Path]],
) -> tuple[Any, dict[str, Path]] | int:
    """``run(seed=, workers=, progress=, executor=)`` (a sweep or a Monte-Carlo) under a
    progress bar titled ``title``, its outputs written to ``--out`` and its table printed: the
    result and the paths, or the exit code of a refused input."""
    from bam_experiments.commands.progress import Progress

    bar = Progress(title)
    try:
        result = run(seed=args.seed, workers=args.workers, progress=bar, executor=args.executor)
    except ValueError as exc:
        bar.done()
        return error(str(exc), "bam sweep")
    bar.done()
    paths = write(result, Path(args.out))
    sys.stdout.write(paths["md"].read_text(encoding="utf-8"))
    return result, paths


def _monte_carlo(args: argparse.Namespace, cfg: Any, duration: float | None) -> int:
    from bam_experiments import monte_carlo

    if args.seed < 0:
        return error(f"--monte-carlo needs a seed ≥ 0 (got {args.seed})", "bam sweep")
    run = partial(monte_carlo.run_monte_carlo, cfg, args.monte_carlo, duration_s=duration)
    done = _run_and_report(args, "bam sweep --monte-carlo", run, monte_carlo.write_outputs)
    if isinstance(done, int):
        return done
    result, paths = done
    sw = result.sweep
    print(
        f"{len(sw.cells)} random plants × 8 trials in {sw.wall_s:.0f} s on {_where(sw)}; "
        f"wrote {paths['md']} and {paths['json']}"
    )
    return 0
