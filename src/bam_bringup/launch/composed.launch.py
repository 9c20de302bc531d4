"""The bam graph composed in one process (the ``container`` executable), optionally the recorder.

    ros2 launch bam_bringup composed.launch.py [ve:=viscous|coulomb|wall|free|none]
        [backend:=sim|can] [lockstep:=false] [seed:=0] [namespace:=NS] [autostart:=true]
        [rviz:=false] [driver_params:=FILE]
        [controller_params:=FILE] [ve_params:=FILE] [record:=false] [record_out:=DIR]
        [can_interface:=socketcan] [can_channel_main:=can0] [can_channel_ft:=can1] [can_map:=FILE]

Driver, controller, the VE and task share one rclpy context and one executor, as in
``bam demo``. The container is started as an executable (composable-node loading into a
component container is not used). Arguments: :mod:`bam_bringup.launch_args`. The container's
driver drives its own lifecycle (its ``autostart`` parameter, set from the launch argument):
there is no lifecycle node action for a process of several nodes.
"""

from launch import LaunchDescription

from bam_bringup.launch_args import LaunchSettings
from bam_bringup.launch_nodes import description, node, params_file, recorder, visualisation
from bam_msgs_py.names import Executables


def _container(s: LaunchSettings) -> list[object]:
    flags = ["--ve", s.ve, "--seed", str(s.seed), *(["--lockstep"] if s.lockstep else [])]
    # Each node reads its own section of the params files; `backend` and the CAN settings only
    # the driver declares (lockstep and seed: the container's flags).
    driver = {k: v for k, v in s.driver_parameters().items() if k not in ("lockstep", "seed")}
    driver["autostart"] = s.autostart
    container = node(
        Executables.CONTAINER,
        s,
        arguments=flags,
        parameters=[
            *(params_file(s, f) for f in (s.driver_params, s.controller_params, s.ve_params)),
            driver,
        ],
    )
    return [container, *recorder(s), *visualisation(s)]


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the container (and the recorder) built from their values."""
    return description(_container)
