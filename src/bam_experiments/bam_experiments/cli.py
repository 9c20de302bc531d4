"""The ``bam`` command line."""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES: tuple[str, ...] = (
    "bam_experiments.commands.passivity_bound",
    "bam_experiments.commands.identify",
    "bam_experiments.commands.experiment",
    "bam_experiments.commands.reproduce",
    "bam_experiments.commands.record",
    "bam_experiments.commands.analyze",
    "bam_experiments.commands.zwidth",
    "bam_experiments.commands.wall",
    "bam_experiments.commands.demo",
    "bam_experiments.commands.config_doc",
)
"""Modules whose ``register(subparsers)`` adds one subcommand each (append new ones here)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bam", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
