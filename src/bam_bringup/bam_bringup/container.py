"""``container``: driver + controller + one VE + task composed in ONE process on ONE executor.

    container [--ve viscous|coulomb|wall|free|none] [--lockstep] [--seed N] [--no-operator]
              [--no-task] [--params-file FILE ...] [--ros-args ...]

Every node is the same class the per-node executables run (``DriverNode``, ``ControllerNode``,
``VeNode``, ``TaskNode``); they share one rclpy context and one EventsExecutor (the driver's
1 kHz loop still runs in its own thread, its tare service on its helper thread). ``--params-file``
(repeatable) is passed to ROS as ``--ros-args --params-file FILE``: each node reads its own
section (``bam_driver``, ``bam_controller``, ``bam_ve_<kind>``, ``bam_task``). ``--lockstep`` sets
the driver's ``lockstep`` and ``use_sim_time`` on the other nodes; ``--seed``/``--no-operator`` set
the driver's ``seed``/``operator_enabled``. Flags win over params files.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter

from bam_msgs_py.run_node import run_nodes

VE_CHOICES = ("viscous", "coulomb", "wall", "free", "none")


def parse_args(args: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="container", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--ve",
        choices=VE_CHOICES,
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


def build_nodes(opts: argparse.Namespace) -> list[Node]:
    from bam_bringup.task_node import TaskNode
    from bam_control.controller_node import ControllerNode
    from bam_driver.driver_node import DriverNode
    from bam_virtual_env.ve_node import VeNode

    driver_over = []
    if opts.lockstep:
        driver_over.append(Parameter("lockstep", value=True))
    if opts.seed is not None:
        driver_over.append(Parameter("seed", value=int(opts.seed)))
    if opts.no_operator:
        driver_over.append(Parameter("operator_enabled", value=False))
    sim_time = [Parameter("use_sim_time", value=True)] if opts.lockstep else []
    nodes: list[Node] = []
    try:
        nodes.append(ControllerNode(parameter_overrides=list(sim_time)))
        if opts.ve != "none":
            nodes.append(VeNode(opts.ve, parameter_overrides=list(sim_time)))
        if not opts.no_task:
            nodes.append(TaskNode(parameter_overrides=list(sim_time)))
        nodes.append(DriverNode(parameter_overrides=driver_over))
    except Exception:
        for n in nodes:
            n.destroy_node()
        raise
    return nodes


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    # our flags come before the first --ros-args; params files become ROS arguments
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    opts = parse_args(argv[1:cut])
    full = [argv[0], *argv[cut:]]
    for f in opts.params_file:
        full += ["--ros-args", "--params-file", f]
    return run_nodes(lambda _args: build_nodes(opts), full)


if __name__ == "__main__":
    sys.exit(main())
