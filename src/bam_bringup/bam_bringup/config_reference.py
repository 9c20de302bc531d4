"""``bam config-doc``: print, write or check docs/CONFIG.md (no ROS import).

The reference is rendered by :mod:`bam_bringup.config_render` from the registry
:mod:`bam_bringup.config_registry` (which spec makes which section of which config file); the
files are checked against it by :mod:`bam_bringup.config_lint`. Regenerate with ``bam
config-doc --out docs/CONFIG.md`` (or ``python -m bam_bringup.config_reference >
docs/CONFIG.md``); ``bam config-doc --check docs/CONFIG.md`` exits 1 when the file is stale.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from bam_bringup.config_render import render

__all__ = ["add_arguments", "main", "run"]


def main(argv: list[str] | None = None) -> int:
    """Print the reference (``--out FILE`` writes it, ``--check FILE`` exits 1 if stale)."""
    import argparse

    parser = argparse.ArgumentParser(prog="config_reference", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: Any) -> None:
    """``--out FILE`` / ``--check FILE`` (shared with ``bam config-doc``)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--out", type=Path, help="write the reference to FILE")
    group.add_argument("--check", type=Path, help="exit 1 if FILE differs from the reference")


def run(args: Any) -> int:
    """Print, write or check the reference."""
    text = render()
    if args.check is not None:
        current = args.check.read_text(encoding="utf-8") if args.check.is_file() else ""
        if current != text:
            print(f"{args.check} is stale: run bam config-doc --out {args.check}", file=sys.stderr)
            return 1
        return 0
    if args.out is not None:
        try:
            args.out.write_text(text, encoding="utf-8")
        except OSError as exc:
            from bam_experiments.commands import error

            return error(f"cannot write {args.out}: {exc.strerror or exc}", "bam config-doc")
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
