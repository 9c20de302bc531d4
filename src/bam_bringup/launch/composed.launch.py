"""The bam graph composed in one process (the ``container`` executable), optionally the recorder.

    ros2 launch bam_bringup composed.launch.py [ve:=viscous|coulomb|wall|free|none]
        [backend:=sim|can] [lockstep:=false] [seed:=0] [driver_params:=FILE]
        [controller_params:=FILE] [ve_params:=FILE] [record:=false] [record_out:=DIR]

Driver, controller, the VE and task share one rclpy context and one executor, as in
``bam demo``. The container is started as an executable (composable-node loading into a
component container is not used). Arguments: :mod:`bam_bringup.launch_args`.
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


def _container(context: LaunchContext) -> list[Node]:
    s = resolve({a.name: LaunchConfiguration(a.name).perform(context) for a in ARGUMENTS})
    flags = ["--ve", s.ve, "--seed", str(s.seed), *(["--lockstep"] if s.lockstep else [])]
    nodes = [
        # Each node reads its own section of the params files; `backend` only the driver declares.
        _node(
            Executables.CONTAINER,
            output="screen",
            arguments=flags,
            parameters=[
                str(s.driver_params),
                str(s.controller_params),
                str(s.ve_params),
                {"backend": s.backend},
            ],
        ),
    ]
    if s.record:
        nodes.append(
            _node(
                Executables.RECORDER,
                output="screen",
                arguments=["--out", str(s.record_out)],
                parameters=[{"use_sim_time": s.lockstep}],
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the container built from their values."""
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
                for a in ARGUMENTS
            ),
            OpaqueFunction(function=_container),
        ]
    )
