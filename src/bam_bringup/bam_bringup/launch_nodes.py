"""What both launch files build (a ROS shell: imports launch and launch_ros): a Node action per
executable, the optional recorder, and the description that declares the arguments of
:mod:`bam_bringup.launch_args` and builds the nodes from their checked values."""

from __future__ import annotations

from collections.abc import Callable

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from bam_bringup.launch_args import ARGUMENTS, LaunchSettings, resolve
from bam_msgs_py.names import Executables


def node(executable: tuple[str, str], **kwargs: object) -> Node:
    """A Node action for one of ``Executables`` (package, executable), its output on screen."""
    return Node(package=executable[0], executable=executable[1], output="screen", **kwargs)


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
