"""What both launch files build (a ROS shell: imports launch and launch_ros): a Node action per
executable, the optional recorder, and the description that declares the arguments of
:mod:`bam_bringup.launch_args` and builds the nodes from their checked values.

SIGINT (Ctrl-C) to ``ros2 launch`` stops every node (launch sends SIGINT, then SIGTERM). SIGTERM
or SIGKILL to it would leave them running, orphaned (launch on SIGTERM only cancels itself:
ros2/launch#666); so each node is told the launch process's pid and asks the kernel for SIGTERM
when its parent ends (:func:`bam_msgs_py.run_node.stop_with_launcher`): the graph stops as
cleanly as on Ctrl-C, the driver applying its safe command."""

from __future__ import annotations

import os
from collections.abc import Callable

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from bam_bringup.launch_args import ARGUMENTS, LaunchSettings, resolve
from bam_msgs_py.names import Executables
from bam_msgs_py.run_node import LAUNCHER_ENV


def node(executable: tuple[str, str], **kwargs: object) -> Node:
    """A Node action for one of ``Executables`` (package, executable), its output on screen,
    stopping when the launch process ends, however it ends (:data:`LAUNCHER_ENV` = this
    process's pid: :func:`bam_msgs_py.run_node.stop_with_launcher`)."""
    return Node(
        package=executable[0],
        executable=executable[1],
        output="screen",
        additional_env={LAUNCHER_ENV: str(os.getpid())},
        **kwargs,
    )


def recorder(s: LaunchSettings) -> list[Node]:
    """The session recorder when ``record`` is true (on sim time in lockstep), else nothing."""
    if not s.record:
        return []
    return [
        node(
            Executables.RECORDER,
            arguments=["--out", str(s.record_out)],
            parameters=[{"use_sim_time": s.lockstep}],
        )
    ]


def description(nodes: Callable[[LaunchSettings], list[Node]]) -> LaunchDescription:
    """The launch arguments, then the nodes ``nodes`` builds from their resolved values."""

    def build(context: LaunchContext) -> list[Node]:
        return nodes(
            resolve({a.name: LaunchConfiguration(a.name).perform(context) for a in ARGUMENTS})
        )

    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
                for a in ARGUMENTS
            ),
            OpaqueFunction(function=build),
        ]
    )
