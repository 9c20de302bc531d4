"""``bam study STUDY.yaml``: a study on the live graph (see :mod:`bam_bringup.study_runner`)."""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
from pathlib import Path
from typing import Any

from bam_experiments.commands import add_namespace_argument, error, out_dir


def register(subparsers: Any) -> None:
    """Add ``study`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "study",
        help="run a study file on the live graph: trials, VEs swapped as nodes, one bag",
        description="Run the trials of STUDY.yaml (conditions, repetitions, order, pauses, "
        "session) on the node graph: each trial's VE as its own node process, control and "
        "parameters through the parameter services, the trial marks in the bag; then analyse "
        "it per trial and per condition. Ctrl-C stops safely; --resume continues.",
    )
    p.add_argument("study", type=Path, help="the study file (e.g. config/studies/paper.yaml)")
    p.add_argument(
        "--out", type=out_dir, default=None, help="output folder (default out/study-<UTC>)"
    )
    p.add_argument("--seed", type=int, default=0, help="simulation seed (sim backend)")
    p.add_argument("--session", default=None, help="participant or session id (overrides the file)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in --out from its first unfinished trial",
    )
    p.add_argument(
        "--attach",
        action="store_true",
        help="use the graph already running (ros2 launch ... ve:=none): start only the VEs "
        "and the recorder",
    )
    p.add_argument(
        "--no-wait",
        action="store_true",
        help="do not wait for the operator's Enter before each trial",
    )
    p.add_argument(
        "--max-speed",
        type=float,
        default=1.0,
        help="lockstep at most this many times real time (0 = unlimited; default 1)",
    )
    p.add_argument("--sim-config", default=None, help="YAML overriding config/sim.yaml sections")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="run the graph on the wall clock, not in lockstep (overrides graph.lockstep)",
    )
    p.add_argument(
        "--layout",
        choices=("composed", "separate"),
        default=None,
        help="driver, controller and task in one process or in three (overrides graph.layout)",
    )
    p.add_argument(
        "--prio",
        type=int,
        default=0,
        help="SCHED_FIFO priority of the driver's loop thread (every other process: PRIO - 10) "
        "where the machine grants it (default 0: normal scheduling)",
    )
    add_namespace_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_bringup.study_runner import StudyOptions, run_study
    from bam_experiments.commands import checked_out_dir
    from bam_experiments.study import StudyError, load_study

    try:
        study = load_study(args.study, session=args.session, sim_config=args.sim_config)
    except StudyError as exc:
        return error(str(exc), "bam study")
    if args.realtime:
        study = dataclasses.replace(study, lockstep=False)
    if args.layout is not None:
        study = dataclasses.replace(study, layout=args.layout)
    if args.resume and args.out is None:
        return error("--resume needs --out (the folder of the run to continue)", "bam study")
    if not args.resume and args.out is not None and (args.out / "progress.json").exists():
        return error(
            f"{args.out} holds a study run already: --resume it, or choose another --out",
            "bam study",
        )
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
    out = args.out or checked_out_dir(Path("out") / f"study-{stamp}", "bam study")
    if isinstance(out, int):
        return out
    if not (args.prio == 0 or 11 <= args.prio <= 99):
        return error(f"--prio must be 0 or 11..99, got {args.prio}", "bam study")
    if not args.max_speed >= 0.0:
        return error(f"--max-speed must be >= 0, got {args.max_speed}", "bam study")
    try:
        return run_study(
            study,
            StudyOptions(
                out=out,
                seed=args.seed,
                attach=args.attach,
                resume=args.resume,
                no_wait=args.no_wait,
                max_speed=args.max_speed,
                sim_config=args.sim_config,
                prio=args.prio,
                namespace=args.namespace,
            ),
        )
    except StudyError as exc:
        return error(str(exc), "bam study")
