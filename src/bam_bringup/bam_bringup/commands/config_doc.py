"""``bam config-doc``: the configuration reference (docs/CONFIG.md) from the parameter specs."""

from __future__ import annotations

import argparse
from typing import Any


def register(subparsers: Any) -> None:
    """Add ``config-doc`` to the ``bam`` subparsers."""
    from bam_bringup.config_reference import add_arguments

    p = subparsers.add_parser(
        "config-doc",
        help="print, write (--out) or check (--check) docs/CONFIG.md from the parameter specs",
        description="The configuration reference: every key of config/*.yaml with its type, "
        "default, unit, range, read-only flag and description (from the settings "
        "dataclasses' specs) and the file's own source comment. Regenerate with "
        "`bam config-doc --out docs/CONFIG.md`.",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print, write or check the reference (exit 1 if ``--check`` finds it stale)."""
    from bam_bringup.config_reference import run as run_reference

    return run_reference(args)
