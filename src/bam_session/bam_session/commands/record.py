"""``bam record``: record every bam topic and /diagnostics to an MCAP rosbag2 bag.

Runs :mod:`bam_session.record_command` in this process (its own process, never inside the
1 kHz container); exit 1 when the bag is incomplete, 2 when it cannot start."""

from __future__ import annotations

import argparse
import datetime as _dt
import sys
from pathlib import Path
from typing import Any


def default_out() -> Path:
    """out/session-<UTC stamp>."""
    return Path("out") / f"session-{_dt.datetime.now(_dt.UTC).strftime('%Y%m%dT%H%M%SZ')}"


def register(subparsers: Any) -> None:
    """Add ``record`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "record",
        help="record a session (all /bam/* topics, /diagnostics)",
        description=__doc__.splitlines()[0],
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="bag folder, must not exist (default out/session-<UTC stamp>)",
    )
    p.add_argument(
        "--duration", type=float, default=None, help="seconds (node clock); default: until Ctrl-C"
    )
    p.add_argument(
        "--compression",
        choices=("zstd", "none"),
        default="zstd",
        help="MCAP chunk compression (default zstd: about 4x smaller bags, +0.4 %% of a core)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = args.out if args.out is not None else default_out()
    if out.exists():
        print(
            f"bam record: error: {out} exists already; bags are never overwritten", file=sys.stderr
        )
        return 2
    if args.duration is not None and not args.duration > 0.0:
        print("bam record: error: --duration must be > 0", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    from bam_session.record_command import record

    return record(out, args.duration, ["bam-record"], compression=args.compression)
