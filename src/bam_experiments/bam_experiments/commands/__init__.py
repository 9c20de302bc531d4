"""Subcommands of the ``bam`` CLI: each module exposes ``register(subparsers)``, which adds one
subcommand whose handler (``set_defaults(func=...)``) returns the process exit code. A package
contributes its modules under the entry-point group ``bam.commands`` in its setup.py
(:mod:`bam_experiments.cli`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any


def error(msg: str, prog: str) -> int:
    """Report bad input as one line on stderr (``PROG: error: MSG``); the exit code 2."""
    print(f"{prog}: error: {' '.join(str(msg).split())}", file=sys.stderr)
    return 2


def add_trial_options(parser: Any, duration_s: float, seed: int, outputs: str) -> None:
    """The options of a simulated-trial command: ``--duration`` (s), ``--seed``, ``--json`` and
    ``--out DIR`` (the folder for ``outputs``)."""
    parser.add_argument("--duration", type=float, default=duration_s, help="trial length (s)")
    parser.add_argument("--seed", type=int, default=seed, help="simulation seed")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", type=Path, default=None, help=f"directory for {outputs}")
