"""The bam graph as separate processes: driver, controller, one VE, task, optionally the recorder.

    ros2 launch bam_bringup graph.launch.py [ve:=viscous|coulomb|wall|free|none] [backend:=sim|can]
        [lockstep:=false] [seed:=0] [driver_params:=FILE] [controller_params:=FILE]
        [ve_params:=FILE] [record:=false] [record_out:=DIR]

``ros2 launch bam_bringup graph.launch.py --show-args`` describes each argument
(:mod:`bam_bringup.launch_args`). Topic names are the nodes' own (``bam_msgs_py.names``): nothing
is remapped. SIGINT (Ctrl-C) stops every process cleanly; the driver applies its safe command.
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from bam_bringup.launch_args import ARGUMENTS, resolve
from bam_msgs_py.names import Executables


def _node(executable: tuple[str, str], **kwargs: object) -> Node:
    """A Node action for one of ``Executables`` (package, executable)."""
    return Node(package=executable[0], executable=executable[1], **kwargs)


def _graph(context: LaunchContext) -> list[Node]:
    s = resolve({a.name: LaunchConfiguration(a.name).perform(context) for a in ARGUMENTS})
    sim_time = {"use_sim_time": s.lockstep}
    nodes = [
        _node(
            Executables.DRIVER,
            output="screen",
            parameters=[
                str(s.driver_params),
                {"backend": s.backend, "lockstep": s.lockstep, "seed": s.seed},
            ],
        ),
        _node(
            Executables.CONTROLLER, output="screen", parameters=[str(s.controller_params), sim_time]
        ),
        _node(Executables.TASK, output="screen", parameters=[sim_time]),
    ]
    if s.ve != "none":
        nodes.append(
            _node(
                Executables.virtual_env(s.ve),
                output="screen",
                parameters=[str(s.ve_params), sim_time],
            )
        )
    if s.record:
        nodes.append(
            _node(
                Executables.RECORDER,
                output="screen",
                arguments=["--out", str(s.record_out)],
                parameters=[sim_time],
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the nodes built from their values."""
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
                for a in ARGUMENTS
            ),
            OpaqueFunction(function=_graph),
        ]
    )
