"""What the ``container`` executable composes, without ROS: its command line, the nodes and each
node's parameter overrides (no ROS import; ``bam_bringup.container`` builds the nodes).

``--lockstep`` sets the driver's ``lockstep`` and ``use_sim_time`` on every other node;
``--seed``/``--no-operator`` set the driver's ``seed``/``operator_enabled``; ``--ve none`` and
``--no-task`` leave the VE and the task node out. ``--params-file`` (repeatable) becomes
``--ros-args --params-file FILE``: each node reads its own section. Flags win over params files.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass

from bam_bringup.launch_args import VE_KINDS

__all__ = ["Composition", "compose", "parse_args", "split_argv"]

Overrides = list[tuple[str, object]]


def parse_args(args: Sequence[str], description: str = "") -> argparse.Namespace:
    """The container's own flags (those before the first ``--ros-args``)."""
    parser = argparse.ArgumentParser(prog="container", description=description)
    parser.add_argument(
        "--ve",
        choices=VE_KINDS,
        default="viscous",
        help="virtual environment to render (none: free motion, no VE node)",
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="driver in lockstep (sim time on /clock); other nodes use_sim_time",
    )
    parser.add_argument("--seed", type=int, default=None, help="simulation seed")
    parser.add_argument(
        "--no-operator", action="store_true", help="sim operator off (device at rest)"
    )
    parser.add_argument("--no-task", action="store_true", help="do not start the task node")
    parser.add_argument(
        "--params-file",
        action="append",
        default=[],
        help="ROS 2 params file (repeatable), passed through to every node",
    )
    return parser.parse_args(list(args))


@dataclass(frozen=True)
class Composition:
    """The nodes to build and their (name, value) parameter overrides."""

    ve: str | None
    """The VE kind, None for no VE node."""
    task: bool
    driver: Overrides
    others: Overrides
    """Overrides of the controller, VE and task nodes."""


def compose(opts: argparse.Namespace) -> Composition:
    """The composition the flags ask for (module docstring)."""
    driver: Overrides = []
    if opts.lockstep:
        driver.append(("lockstep", True))
    if opts.seed is not None:
        driver.append(("seed", int(opts.seed)))
    if opts.no_operator:
        driver.append(("operator_enabled", False))
    others: Overrides = [("use_sim_time", True)] if opts.lockstep else []
    return Composition(None if opts.ve == "none" else opts.ve, not opts.no_task, driver, others)


def split_argv(argv: Sequence[str], description: str = "") -> tuple[argparse.Namespace, list[str]]:
    """The container's flags (those before the first ``--ros-args`` of ``argv``, after the
    program name) and the arguments for rclpy: the program name, the ``--ros-args`` part and one
    ``--ros-args --params-file FILE`` per ``--params-file``."""
    argv = list(argv)
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    opts = parse_args(argv[1:cut], description)
    ros = [argv[0], *argv[cut:]]
    for f in opts.params_file:
        ros += ["--ros-args", "--params-file", f]
    return opts, ros
