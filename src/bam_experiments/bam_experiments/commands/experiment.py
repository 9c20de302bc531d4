"""``bam experiment {friction,viscous,coulomb}``: one validation trial on the simulated BAM."""

from __future__ import annotations

import argparse
import json
from typing import Any

from bam_experiments.commands import BATCH_TRIAL, error
from bam_experiments.jsonable import json_ready
from bam_experiments.protocols import EXPERIMENTS


def register(subparsers: Any) -> None:
    """Add ``experiment`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "experiment",
        help="run one validation trial (paper Sec. 2.2, 4) in simulation",
        description="Closed-loop batch trial: plant + operator + VE + controller at 1 kHz.",
    )
    p.add_argument("experiment", choices=EXPERIMENTS)
    p.add_argument(
        "--axis",
        choices=("pitch", "linear"),
        default=None,
        help="tested axis (friction: linear only; default pitch, friction linear)",
    )
    p.add_argument("--control", choices=("on", "off"), default="on")
    p.add_argument("--duration", type=BATCH_TRIAL, default=None, help="simulated seconds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--sim-config",
        default=None,
        help="YAML overriding any of plant, operator, trajectory, ve, controller, protocol",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.protocols import load_config, run_trial

    axis = args.axis or ("linear" if args.experiment == "friction" else "pitch")
    try:
        cfg = load_config(args.sim_config)
        res = run_trial(cfg, args.experiment, axis, args.control, args.seed, args.duration)
    except (ValueError, OSError) as exc:
        return error(str(exc), "bam experiment")
    m = json_ready(res.metrics)
    if args.json:
        print(json.dumps(m))
        return 0
    for k, v in m.items():
        print(f"{k:>22}: {v:.4g}" if isinstance(v, float) else f"{k:>22}: {v}")
    return 0
