"""The bam graph as separate processes: driver, controller, one VE, task, optionally the recorder.

    ros2 launch bam_bringup graph.launch.py [ve:=viscous|coulomb|wall|free|none] [backend:=sim|can]
        [lockstep:=false] [seed:=0] [namespace:=NS] [autostart:=true] [rviz:=false]
        [driver_params:=FILE] [controller_params:=FILE] [ve_params:=FILE] [record:=false]
        [record_out:=DIR] [can_interface:=socketcan] [can_channel_main:=can0]
        [can_channel_ft:=can1] [can_map:=FILE]

``ros2 launch bam_bringup graph.launch.py --show-args`` describes each argument
(:mod:`bam_bringup.launch_args`). Topic names are the nodes' own (``bam_msgs_py.names``),
relative, so ``namespace:=left`` moves the whole graph under ``/left``. The driver is a managed
node, configured and activated by launch events unless ``autostart:=false``
(:func:`bam_bringup.launch_nodes.driver`); ``robot_state_publisher`` joins when installed.
SIGINT (Ctrl-C) stops every process cleanly; the driver applies its safe command.
Ended otherwise (SIGTERM, SIGKILL) launch leaves its processes running; bam's nodes then stop by
themselves (:mod:`bam_bringup.launch_nodes`).
"""

from launch import LaunchDescription

from bam_bringup.launch_args import LaunchSettings
from bam_bringup.launch_nodes import (
    description,
    driver,
    node,
    params_file,
    recorder,
    visualisation,
)
from bam_msgs_py.names import Executables


def _graph(s: LaunchSettings) -> list[object]:
    sim_time = {"use_sim_time": s.lockstep}
    nodes = [
        *driver(s, [params_file(s, s.driver_params), s.driver_parameters()]),
        node(Executables.CONTROLLER, s, parameters=[params_file(s, s.controller_params), sim_time]),
        node(Executables.TASK, s, parameters=[sim_time]),
    ]
    if s.ve != "none":
        nodes.append(
            node(
                Executables.virtual_env(s.ve),
                s,
                parameters=[params_file(s, s.ve_params), sim_time],
            )
        )
    return [*nodes, *recorder(s), *visualisation(s)]


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the nodes (and the recorder) built from their values."""
    return description(_graph)
