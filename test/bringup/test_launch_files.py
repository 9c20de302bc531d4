"""bam_bringup's launch files and their arguments, evaluated without starting anything.

Each launch file is loaded the way ``ros2 launch`` loads it, its arguments are set in a launch
context, and the node actions it returns are checked (which executables, of which packages).
test/labpc/ starts them for real from a colcon workspace.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bam_bringup.launch_args import ARGUMENTS, resolve
from bam_msgs_py.config import config_file

pytestmark = pytest.mark.ros  # the launch files import launch_ros, which imports rclpy

LAUNCH = Path(__file__).resolve().parents[2] / "src/bam_bringup/launch"


def nodes(launch_file: str, **args: str) -> list[tuple[str, str]]:
    """(package, executable) of every node the launch file starts with these arguments."""
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    context = LaunchContext()
    context.launch_configurations.update(args)
    description = PythonLaunchDescriptionSource(str(LAUNCH / launch_file)).get_launch_description(
        context
    )
    found = []
    for entity in description.entities:
        if isinstance(entity, DeclareLaunchArgument):
            entity.visit(context)  # sets the default of an argument not given
        elif isinstance(entity, OpaqueFunction):
            found += [(n.node_package, n.node_executable) for n in entity.visit(context)]
    return found


def test_defaults_are_the_installed_config_files():
    s = resolve({})
    assert (s.backend, s.lockstep, s.seed, s.ve, s.record) == ("sim", False, 0, "viscous", False)
    assert s.driver_params == config_file("driver.yaml")
    assert s.controller_params == config_file("controller.yaml")
    assert s.ve_params == config_file("ve.yaml")


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"ve": "spring"}, "ve"),
        ({"backend": "serial"}, "backend"),
        ({"lockstep": "maybe"}, "lockstep"),
        ({"seed": "x"}, "seed"),
        ({"driver_params": "/no/such.yaml"}, "driver_params"),
        ({"kp": "3"}, "unknown"),
    ],
)
def test_bad_values_are_refused_with_the_argument_named(values, message):
    with pytest.raises(ValueError, match=message):
        resolve(values)


def test_every_argument_is_declared_by_both_files():
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    for launch_file in ("graph.launch.py", "composed.launch.py"):
        source = PythonLaunchDescriptionSource(str(LAUNCH / launch_file))
        declared = {
            e.name: e.default_value
            for e in source.get_launch_description(LaunchContext()).entities
            if isinstance(e, DeclareLaunchArgument)
        }
        assert (
            set(declared)
            == {a.name for a in ARGUMENTS}
            == {
                "backend",
                "lockstep",
                "seed",
                "ve",
                "driver_params",
                "controller_params",
                "ve_params",
                "record",
                "record_out",
            }
        ), launch_file


def test_graph_is_one_process_per_node():
    assert sorted(nodes("graph.launch.py")) == [
        ("bam_bringup", "task"),
        ("bam_control", "controller"),
        ("bam_driver", "driver"),
        ("bam_virtual_env", "viscous"),
    ]
    assert ("bam_virtual_env", "coulomb") in nodes("graph.launch.py", ve="coulomb")
    assert not [n for n in nodes("graph.launch.py", ve="none") if n[0] == "bam_virtual_env"]
    assert ("bam_session", "recorder") in nodes("graph.launch.py", record="true")


def test_composed_is_the_container():
    assert nodes("composed.launch.py") == [("bam_bringup", "container")]
    assert nodes("composed.launch.py", record="true", lockstep="true") == [
        ("bam_bringup", "container"),
        ("bam_session", "recorder"),
    ]
