"""bam_bringup's launch files and their arguments, evaluated without starting anything.

Each launch file is loaded the way ``ros2 launch`` loads it, its arguments are set in a launch
context, and the node actions it returns are checked (which executables, of which packages).
test/labpc/ starts them for real from a colcon workspace.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from bam_bringup.launch_args import ARGUMENTS, CAN_ARGUMENTS, resolve
from bam_msgs_py.config import config_file

pytestmark = pytest.mark.ros  # the launch files import launch_ros, which imports rclpy

LAUNCH = Path(__file__).resolve().parents[2] / "src/bam_bringup/launch"


def nodes(launch_file: str, **args: str) -> list[tuple[str, str]]:
    """(package, executable) of every node the launch file starts with these arguments."""
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    from launch_ros.actions import Node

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
            found += [
                (n.node_package, n.node_executable)
                for n in entity.visit(context)
                if isinstance(n, Node)  # not the lifecycle events and log lines
            ]
    return found


def test_the_driver_is_managed_and_autostarted_by_events():
    """graph.launch.py: the driver is a LifecycleNode with its own autostart off, configured when
    its process starts and activated only after that configure (not after a later deactivate);
    autostart:=false leaves it waiting; namespace:= moves every node."""
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch_ros.actions import LifecycleNode

    from bam_bringup.launch_nodes import driver

    entities = driver(resolve({"namespace": "left"}), [])
    (action,) = [e for e in entities if isinstance(e, LifecycleNode)]
    given = [{k[0].text: v for k, v in p.items()} for p in action._Node__parameters]
    assert {"autostart": False} in given
    assert action._Node__node_namespace == "/left"
    assert len([e for e in entities if isinstance(e, RegisterEventHandler)]) == 1  # activate
    assert len([e for e in entities if isinstance(e, EmitEvent)]) == 1  # configure
    waiting = driver(resolve({"autostart": "false"}), [])
    assert not [e for e in waiting if isinstance(e, (EmitEvent, RegisterEventHandler))]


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
        ({"can_interface": "socketcan"}, "can_interface:='socketcan': only with backend:=can"),
        ({"backend": "can", "can_interface": "sockcan"}, "not a python-can interface"),
        ({"backend": "can", "can_channel_main": "can 0"}, "can_channel_main"),
        ({"backend": "can", "can_channel_ft": "socketcand://h/ft"}, "can_channel_ft"),
        ({"backend": "can", "can_map": "/no/such_map.yaml"}, "can_map:='/no/such_map.yaml'"),
    ],
)
def test_bad_values_are_refused_with_the_argument_named(values, message):
    with pytest.raises(ValueError, match=message):
        resolve(values)


def test_can_arguments_are_the_drivers_settings():
    from bam_driver.node_settings import DriverNodeSettings

    # The same names as the driver's node settings, so they can be handed over as they are.
    assert set(CAN_ARGUMENTS) <= set(DriverNodeSettings.__dataclass_fields__)
    s = resolve({"backend": "can", "can_interface": "socketcan", "can_channel_main": "can0"})
    # Only what was given: can_channel_ft and can_map stay the params file's (the map's).
    assert s.driver_parameters() == {
        "backend": "can",
        "lockstep": False,
        "seed": 0,
        "can_interface": "socketcan",
        "can_channel_main": "can0",
    }
    lab_map = config_file("can_map.yaml")
    s = resolve({"backend": "can", "can_map": str(lab_map), "can_channel_ft": "can1"})
    assert s.driver_parameters()["can_map"] == str(lab_map.resolve())
    assert s.driver_parameters()["can_channel_ft"] == "can1"
    assert resolve({}).driver_parameters() == {"backend": "sim", "lockstep": False, "seed": 0}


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
                "namespace",
                "autostart",
                "rviz",
                "driver_params",
                "controller_params",
                "ve_params",
                "record",
                "record_out",
                "can_interface",
                "can_channel_main",
                "can_channel_ft",
                "can_map",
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


# ----------------------------------------------------------------- without an ament index


def _ros2_launch(*args: str, ament_prefix_path: str | None) -> subprocess.CompletedProcess[str]:
    """The venv's real ``ros2 launch`` (the vendored CLI) with or without an ament index, from a
    folder outside the repository."""
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    if ament_prefix_path is not None:
        env["AMENT_PREFIX_PATH"] = ament_prefix_path
    return subprocess.run(
        [str(Path(sys.executable).with_name("ros2")), "launch", *args],
        env=env,
        cwd=tempfile.gettempdir(),
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ("bam_bringup", "graph.launch.py"),
        ("bam_bringup", "composed.launch.py", "ve:=coulomb"),
        ("bam_bringup", "graph.launch.py", "--show-args"),
        (str(LAUNCH / "graph.launch.py"),),
    ],
    ids=["graph", "composed", "show-args", "file"],
)
def test_ros2_launch_without_a_workspace_is_one_line_and_exit_2(args):
    """Issue #19: from the venv with no workspace sourced this was ros2launch's traceback
    ("OSError: Environment variable 'AMENT_PREFIX_PATH' is not set or empty")."""
    proc = _ros2_launch(*args, ament_prefix_path=None)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stdout == "", proc.stdout
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("ros2 launch: error: AMENT_PREFIX_PATH is not set"), proc.stderr
    assert "source install/setup.bash" in proc.stderr and ".venv/bin/container" in proc.stderr


@pytest.mark.slow
def test_with_an_ament_index_the_check_stays_out_of_the_way(tmp_path):
    # An index without bam_bringup (the venv's own ROS packages): ros2launch's own one-line
    # answer, not ours.
    proc = _ros2_launch("bam_bringup", "graph.launch.py", ament_prefix_path=sys.prefix)
    assert "Package 'bam_bringup' not found" in proc.stderr, proc.stderr
    assert "AMENT_PREFIX_PATH is not set" not in proc.stderr
    # Another project's launch file of plain processes needs no index: it runs.
    plain = tmp_path / "plain.launch.py"
    plain.write_text(
        "from launch import LaunchDescription\n"
        "from launch.actions import ExecuteProcess\n"
        "def generate_launch_description():\n"
        "    echo = ExecuteProcess(cmd=['echo', 'plain-ran'], output='screen')\n"
        "    return LaunchDescription([echo])\n"
    )
    proc = _ros2_launch(str(plain), ament_prefix_path=None)
    assert proc.returncode == 0 and "plain-ran" in proc.stdout + proc.stderr, proc.stderr


def test_which_arguments_need_an_index(tmp_path):
    from bam_bringup.launch_check import is_bam_launch_file, needs_index

    assert needs_index("bam_bringup")  # a package: always
    assert needs_index(str(LAUNCH / "graph.launch.py")) and is_bam_launch_file(
        str(LAUNCH / "composed.launch.py")
    )
    other = tmp_path / "mine.launch.py"
    other.write_text("")
    assert not needs_index(str(other))


def test_params_files_are_keyed_into_the_namespace(tmp_path):
    """ROS matches a params file's node key against the fully qualified name: under
    namespace:=left a file keyed ``bam_controller`` would not apply (measured: a task node in
    /left kept its default rate_hz). The launch files give each node a copy keyed
    ``/left/bam_controller``; in the root the file itself."""
    import yaml

    from bam_bringup.launch_nodes import params_file

    s = resolve({"namespace": "left"})
    out = Path(params_file(s, s.controller_params))
    doc = yaml.safe_load(out.read_text(encoding="utf-8"))
    original = yaml.safe_load(s.controller_params.read_text(encoding="utf-8"))
    assert doc == {f"/left/{k}": v for k, v in original.items()}
    root = resolve({})
    assert params_file(root, root.controller_params) == str(root.controller_params)


def test_robot_state_publisher_and_rviz_join_when_installed(tmp_path, monkeypatch):
    """With robot_state_publisher and rviz2 in the ament index (the lab PC's apt), the launch
    files start robot_state_publisher with bam_description's URDF on the driver's joint states
    (frames prefixed with the namespace) and, on rviz:=true, RViz with its config; without them
    they say so and start nothing."""
    from launch.actions import LogInfo
    from launch_ros.actions import Node

    from bam_bringup.launch_nodes import visualisation

    index = tmp_path / "share/ament_index/resource_index/packages"
    index.mkdir(parents=True)
    for package in ("robot_state_publisher", "rviz2"):
        (index / package).write_text("")
        (tmp_path / "share" / package).mkdir()
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    rsp, rviz = visualisation(resolve({"namespace": "left", "rviz": "true"}))
    assert isinstance(rsp, Node) and isinstance(rviz, Node)
    assert (rsp.node_package, rsp.node_executable) == (
        "robot_state_publisher",
        "robot_state_publisher",
    )
    import yaml

    (params,) = rsp._Node__parameters
    # launch_ros keeps each value as YAML text, which the node gets loaded
    given = {k[0].text: yaml.safe_load("".join(t.text for t in v)) for k, v in params.items()}
    assert given["frame_prefix"] == "left/"
    urdf = given["robot_description"]
    assert '<joint name="linear"' in urdf and 'link="bam_ft_sensor"' in urdf
    remap = [(a[0].text, b[0].text) for a, b in rsp._Node__remappings]
    assert remap == [("joint_states", "bam/joint_states")]
    assert (rviz.node_package, rviz.node_executable) == ("rviz2", "rviz2")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "nothing"))
    (said,) = visualisation(resolve({}))
    assert isinstance(said, LogInfo)
