"""The ``bam`` command line.

Its subcommands come from the packages that are installed, like ``ros2``'s verbs: each package
lists its command modules under the entry-point group ``bam.commands`` in its setup.py
(``name = package.commands.module``), and each module's ``register(subparsers)`` adds one
subcommand. bam_experiments brings the batch tools (``experiment``, ``reproduce``, ``identify``,
``analyze``, ...), bam_session ``record``, bam_bringup ``demo`` and ``config-doc``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import entry_points

from bam_experiments.commands import OneLineParser

GROUP = "bam.commands"
"""The entry-point group of the subcommand modules."""


def command_modules() -> list[str]:
    """The installed subcommand modules, ordered by command name."""
    return [ep.value for ep in sorted(entry_points(group=GROUP), key=lambda ep: ep.name)]


def build_parser() -> argparse.ArgumentParser:
    """The ``bam`` parser: one subparser per installed command module; bad input is one line
    (:class:`bam_experiments.commands.OneLineParser`)."""
    parser = OneLineParser(prog="bam", description=__doc__.split("\n\n")[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in command_modules():
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
