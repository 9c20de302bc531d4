"""``bam analyze BAG``: metrics, report.md, metrics.json and figures of a recorded session."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bam_experiments.commands import checked_out_dir, error, namespace_arg, out_dir


def register(subparsers: Any) -> None:
    """Add ``analyze`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "analyze",
        help="analyse a session bag (VE, axis, §4 metrics, loop timing, figures)",
        description="Detect the VE kind and the tested axis, split by controller mode, compute "
        "the damping regression, RMS error, ITAE, free-motion residual, motor energy "
        "and loop timing; write report.md, metrics.json and Fig. 4/5 analogs.",
    )
    p.add_argument("bag", help="rosbag2 folder (or its .mcap/.db3 file)")
    p.add_argument(
        "--out", type=out_dir, default=None, help="output folder (default out/analysis-<bag name>)"
    )
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.add_argument(
        "--settle",
        type=float,
        default=None,
        help="seconds discarded at the start of each segment (default: "
        "config/sim.yaml protocol.settle_s)",
    )
    p.add_argument(
        "--axis",
        choices=("yaw", "pitch", "linear"),
        default=None,
        help="tested axis (default: detected)",
    )
    p.add_argument(
        "--namespace",
        type=namespace_arg,
        default=None,
        help="the graph to analyse in a bag of several (namespace:=left graphs recorded "
        "together; default: the one graph the bag holds)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.bag_analysis import analyze_bag, write_report
    from bam_experiments.commands.progress import Progress
    from bam_session.session_bag import BagError

    out = args.out or checked_out_dir(
        Path("out") / f"analysis-{Path(args.bag).stem}", "bam analyze"
    )
    if isinstance(out, int):
        return out
    bar = Progress(f"reading {Path(args.bag).name}")
    try:
        result, extras = analyze_bag(
            args.bag, settle_s=args.settle, axis=args.axis, progress=bar, namespace=args.namespace
        )
    except (BagError, ValueError, OSError) as exc:
        bar.done()
        return error(str(exc), "bam analyze")
    finally:
        bar.done()
    try:
        if args.no_figures:
            extras = []
        paths = write_report(result, extras, out)
    except OSError as exc:
        return error(f"cannot write {out}: {exc}", "bam analyze")
    result = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    if args.json:
        print(json.dumps(result))
        return 0
    sys.stdout.write((out / "report.md").read_text(encoding="utf-8"))
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
