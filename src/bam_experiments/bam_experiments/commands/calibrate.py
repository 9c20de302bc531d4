"""``bam calibrate``: fit the uncertain plant parameters to the paper's control-off trials.

Runs only control-off trials (viscous and Coulomb, pitch and linear: the paper's section 4.2 and
Table IV "off" numbers; the friction trial of r: Table I's σ²) and fits the parameters of
:mod:`bam_experiments.calibration` by least squares, in parallel worker processes (or on a Dask
cluster: ``--executor``, :mod:`bam_experiments.executors`); prints the
fitted values and every calibrated number beside the paper's with its tolerance; ``--write`` puts
the values into config/sim.yaml with their source.
Deterministic for a seed. ``--quick``: short trials and two iterations (the test's smoke run).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from bam_experiments.commands import add_workers_argument, error
from bam_experiments.executors import add_executor_argument
from bam_experiments.jsonable import json_ready


def register(subparsers: Any) -> None:
    """Add ``calibrate`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit the uncertain plant parameters to the paper's control-off trials",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--seed", type=int, default=0)
    add_workers_argument(p)
    add_executor_argument(p)
    p.add_argument("--iterations", type=int, default=12, help="least-squares evaluations per axis")
    p.add_argument("--quick", action="store_true", help="short trials, 2 iterations (smoke run)")
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.add_argument(
        "--write",
        nargs="?",
        const="",
        default=None,
        metavar="SIM_YAML",
        help="write the fitted values into this file (default config/sim.yaml)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.calibration import PARAMETERS, calibrate, write_sim_yaml
    from bam_experiments.commands.progress import Progress
    from bam_experiments.protocols import load_config
    from bam_msgs_py.config import config_file

    try:
        cfg = load_config(args.sim_config)
        duration = None
        if args.quick:
            settle = float(cfg.protocol["settle_s"])
            duration = settle + float(cfg.protocol["quick_factor"]) * (
                float(cfg.protocol["viscous"]["duration_s"]) - settle
            )
        bar = Progress("bam calibrate")
        base = None if args.sim_config is None else _mapping(args.sim_config)
        result = calibrate(
            seed=args.seed,
            duration_s=duration,
            workers=args.workers,
            max_nfev=2 if args.quick else args.iterations,
            base=base,
            progress=bar,
            executor=args.executor,
        )
        bar.done()
    except (ValueError, OSError) as exc:
        return error(str(exc), "bam calibrate")
    out: dict[str, Any] = {
        "values": result.values,
        "start": result.start,
        "rows": result.rows(),
        "evaluations": result.evaluations,
        "wall_s": result.wall_s,
        "duration_s": result.duration_s,
        "seed": result.seed,
        "messages": result.messages,
    }
    if args.write is not None:
        path = Path(args.write) if args.write else config_file("sim.yaml")
        try:
            out["written"] = write_sim_yaml(result, path, cfg.sim.plant)
        except (ValueError, OSError) as exc:
            return error(str(exc), "bam calibrate")
        out["path"] = str(path)
    if args.json:
        print(json.dumps(json_ready(out)))
        return 0
    print(f"fitted (seed {result.seed}, {result.duration_s:.1f} s trials, control off only):")
    why = {p.name: p.why for p in PARAMETERS}
    for name, v in result.values.items():
        print(f"  {name:32s} {result.start[name]:8.3f} -> {v:8.3f}   {why[name]}")
    print("| trial | metric | paper | before | after | within tolerance |")
    print("|---|---|---|---|---|---|")
    for row in result.rows():
        print(
            f"| {row['experiment']} {row['axis']} off | {row['metric']} | {row['paper']:.4g} | "
            f"{row['before']:.4g} | {row['after']:.4g} | "
            f"{'yes' if row['ok'] else 'no'} ({row['residual']:+.2f}) |"
        )
    for m in result.messages:
        print(m)
    print(f"{result.evaluations} evaluations in {result.wall_s:.0f} s")
    if "path" in out:
        print(f"wrote the fitted values into {out['path']}")
    return 0


def _mapping(path: str) -> dict[str, Any]:
    from bam_msgs_py.settings import load_yaml

    return load_yaml(path)
