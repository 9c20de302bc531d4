"""``container``: driver + controller + one VE + task composed in ONE process on ONE executor.

    container [--ve viscous|coulomb|wall|free|none] [--lockstep] [--seed N] [--no-operator]
              [--no-task] [--params-file FILE ...] [--ros-args ...]

Every node is the same class the per-node executables run (``DriverNode``, ``ControllerNode``,
``VeNode``, ``TaskNode``); they share one rclpy context and one EventsExecutor (the driver's
1 kHz loop still runs in its own thread, its tare service on its helper thread). The flags and
what they set: :mod:`bam_bringup.composition` (``--params-file`` is passed to ROS; each node
reads its own section: ``bam_driver``, ``bam_controller``, ``bam_ve_<kind>``, ``bam_task``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter

from bam_bringup.composition import compose, split_argv
from bam_msgs_py.node_process import run_nodes


def build_nodes(opts: argparse.Namespace) -> list[Node]:
    from bam_bringup.task_node import TaskNode
    from bam_control.controller_node import ControllerNode
    from bam_driver.driver_node import DriverNode
    from bam_virtual_env.ve_node import VeNode

    c = compose(opts)

    def params(overrides: list[tuple[str, object]]) -> list[Parameter]:
        return [Parameter(name, value=value) for name, value in overrides]

    nodes: list[Node] = []
    try:
        nodes.append(ControllerNode(parameter_overrides=params(c.others)))
        if c.ve is not None:
            nodes.append(VeNode(c.ve, parameter_overrides=params(c.others)))
        if c.task:
            nodes.append(TaskNode(parameter_overrides=params(c.others)))
        nodes.append(DriverNode(parameter_overrides=params(c.driver)))
    except Exception:
        for n in nodes:
            n.destroy_node()
        raise
    return nodes


def main(argv: Sequence[str] | None = None) -> int:
    opts, ros_args = split_argv(sys.argv if argv is None else argv, __doc__.split("\n")[0])
    return run_nodes(lambda _args: build_nodes(opts), ros_args)


if __name__ == "__main__":
    sys.exit(main())
