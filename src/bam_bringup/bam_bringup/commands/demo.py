"""``bam demo``: the main job on the simulated BAM (see :mod:`bam_bringup.demo`)."""

from __future__ import annotations

import argparse
from typing import Any

from bam_experiments.commands import (
    BAG_ANALYSIS_BYTES_PER_PERIOD,
    Duration,
    add_namespace_argument,
    out_dir,
)
from bam_sim.firmware.loopback import add_transport_argument, first_port

MIN_DURATION_S = 5.0
"""The shortest phase (s of device time): the 3 s settle and some data."""

PHASE_DURATION = Duration(
    BAG_ANALYSIS_BYTES_PER_PERIOD,
    "the analysis of the demo's bag (both phases)",
    copies=2,
    minimum_s=MIN_DURATION_S,
    minimum_why="3 s settle + data",
)
"""``--duration`` of ``bam demo``: per phase (control off, then on), both in the one bag that
the analysis reads at the end."""


def register(subparsers: Any) -> None:
    """Add ``demo`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "demo",
        help="run the whole graph on the simulated BAM: viscous trial, control off/on",
        description="Start the recorder and the node graph (lockstep sim), run the paper's "
        "viscous trial with control off then on, stop cleanly (motor 0), analyse "
        "the bag, print the metrics and write report.md, metrics.json, figures.",
    )
    p.add_argument(
        "--out",
        type=out_dir,
        default=None,
        help="output folder (default out/demo-<UTC>)",
    )
    p.add_argument(
        "--axis",
        choices=("linear", "pitch"),
        default="linear",
        help="the axis of the trial (default linear)",
    )
    p.add_argument(
        "--duration",
        type=PHASE_DURATION,
        default=20.0,
        help="seconds of device time per phase (default 20, at least 5)",
    )
    p.add_argument("--seed", type=int, default=0, help="simulation seed")
    p.add_argument(
        "--max-speed",
        type=float,
        default=1.0,
        help="lockstep at most this many times real time (0 = unlimited; default 1)",
    )
    p.add_argument(
        "--layout",
        choices=("composed", "separate"),
        default="composed",
        help="one container process (default) or one process per node",
    )
    p.add_argument(
        "--backend",
        choices=("sim", "can"),
        default="sim",
        help="sim (default) or can: sim_firmware in its own process over CAN frames "
        "(python-can-remote on 127.0.0.1), SYNC-clocked in lockstep",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="real time instead of lockstep (with --backend can: the firmware on "
        "the wall clock, relaxed frame ages)",
    )
    add_transport_argument(
        p,
        "backend can: sim_firmware's loopback transport (default remote: "
        "python-can-remote; socketcand is lighter)",
    )
    p.add_argument(
        "--can-port",
        type=first_port,
        default=54721,
        help="backend can: sim_firmware's first port on 127.0.0.1 (default 54721)",
    )
    add_namespace_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_bringup.demo import DemoOptions, default_out, run_demo
    from bam_experiments.commands import checked_out_dir

    out = args.out or checked_out_dir(default_out(), "bam demo")
    if isinstance(out, int):
        return out
    return run_demo(
        DemoOptions(
            out=out,
            axis=args.axis,
            duration_s=args.duration,
            seed=args.seed,
            layout=args.layout,
            max_speed=args.max_speed,
            backend=args.backend,
            realtime=args.realtime,
            can_port=args.can_port,
            transport=args.transport,
            namespace=args.namespace,
        )
    )
