"""The graph started with ``ros2 launch`` from the colcon workspace, driven with the ROS 2 CLI.

As on the lab PC (see test_ros2_run.py): the session's workspace, ``source install/setup.bash``,
the real ``ros2`` command line, a current folder outside the repository and the workspace, all
in the test session's loopback-only namespace and ROS domain.

``ros2 topic hz`` counts what its own single-threaded Python subscriber receives (best effort,
depth 5): on two cores shared with the five graph processes it misses samples, so its figure is a
lower bound of the driver's 1 kHz (measured 450-880 Hz here); the test checks the order of
magnitude (not the 100 Hz topics, not a doubled stream), not the exact rate.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
from pathlib import Path

import pytest
import yaml
from ros_helpers import child_processes, process_command, process_running, wait_for

from bam_bringup.launch_args import ARGUMENTS

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)

REPO = Path(__file__).resolve().parents[2]

GRAPH_NODES = ("bam_driver", "bam_controller", "bam_ve_viscous", "bam_task")
HZ_MIN, HZ_MAX = 400.0, 1100.0
"""Band for ``ros2 topic hz /bam/joint_states`` (module doc): about 1 kHz."""


def _ready(proc, nodes=GRAPH_NODES) -> None:
    for node in nodes:
        proc.wait_for_output(rf"\[{node}\]: ready")
    if "bam_driver" in nodes:  # the launch's lifecycle events: configured, then activated
        proc.wait_for_output(r"\[bam_driver\]: active: accepting commands")


@pytest.mark.slow
def test_launch_files_show_their_arguments(colcon_ws):
    cwd = colcon_ws.new_cwd("show_args")
    for launch_file in ("graph.launch.py", "composed.launch.py"):
        proc = colcon_ws.run(f"ros2 launch bam_bringup {launch_file} --show-args", cwd=cwd)
        assert proc.returncode == 0, proc.stdout
        for arg in ARGUMENTS:
            assert f"'{arg.name}':" in proc.stdout, (launch_file, arg.name, proc.stdout)


@pytest.mark.ros
@pytest.mark.slow
def test_separate_graph_with_ros2_launch(colcon_ws, launch):
    cwd = colcon_ws.new_cwd("graph")
    graph = colcon_ws.start(launch, "ros2 launch bam_bringup graph.launch.py", cwd, name="graph")
    try:
        _ready(graph)
        for exe in ("driver", "controller", "task", "viscous"):
            assert re.search(rf"\[{exe}-\d+\]: process started", graph.output()), exe

        # Joint states at about 1 kHz.
        hz = colcon_ws.start(launch, "ros2 topic hz /bam/joint_states", cwd, name="hz")
        rates = wait_for(
            lambda: (
                (r := [float(x) for x in re.findall(r"average rate: ([\d.]+)", hz.output())])
                and len(r) >= 4
                and r
            ),
            what=lambda: hz.describe(),
        )
        hz.stop()
        print(f"ros2 topic hz /bam/joint_states: {rates} Hz")
        assert max(rates) >= HZ_MIN and all(r <= HZ_MAX for r in rates), rates

        # Kc above the passivity bound (6) is refused, with the bound as the reason.
        refused = colcon_ws.run_until(
            "ros2 param set /bam_controller kc 0.9", cwd, until=r"Setting parameter"
        )
        assert "Setting parameter failed" in refused.stdout, refused.stdout
        assert "passivity bound" in refused.stdout, refused.stdout
        kept = colcon_ws.run_until("ros2 param get /bam_controller kc", cwd, until=r"value is")
        value = float(re.search(r"value is: ([\d.]+)", kept.stdout).group(1))
        config = yaml.safe_load((REPO / "config/controller.yaml").read_text())
        assert value == config["bam_controller"]["ros__parameters"]["kc"], kept.stdout

        # The descriptors carry the spec's range and read-only flag (bam_msgs_py.param_spec).
        described = colcon_ws.run_until(
            "ros2 param describe /bam_controller kc", cwd, until=r"Parameter name"
        )
        assert re.search(r"Min value: 0\.0\s+Max value: 1\.0", described.stdout), described.stdout
        assert "passivity bound" in described.stdout, described.stdout
        assert "Read only: true" not in described.stdout, described.stdout
        structural = colcon_ws.run_until(
            "ros2 param describe /bam_driver backend", cwd, until=r"Parameter name"
        )
        assert "Read only: true" in structural.stdout, structural.stdout
        print(f"ros2 param describe /bam_controller kc:\n{described.stdout}")

        # The driver's tare service answers (refused while the simulated hand moves the arm).
        answer = colcon_ws.run_until("ros2 service call /bam_driver/tare std_srvs/srv/Trigger", cwd)
        assert answer.returncode == 0, answer.stdout
        m = re.search(r"Trigger_Response\(success=(True|False), message='([^']+)'\)", answer.stdout)
        assert m, answer.stdout

        # Ctrl-C: every process of the graph ends cleanly, the driver after its safe command.
        assert graph.stop() == 0, graph.describe()
        out = graph.output()
        for exe in ("driver", "controller", "task", "viscous"):
            assert re.search(rf"\[{exe}-\d+\]: process has finished cleanly", out), exe
        assert "safe command applied (motor 0)" in out
    finally:
        with contextlib.suppress(Exception):
            colcon_ws.run("ros2 daemon stop", cwd=cwd)  # started by ros2 param


@pytest.mark.ros
@pytest.mark.slow
def test_composed_graph_with_recorder_in_lockstep(colcon_ws, launch):
    cwd = colcon_ws.new_cwd("composed")
    graph = colcon_ws.start(
        launch,
        "ros2 launch bam_bringup composed.launch.py lockstep:=true record:=true record_out:=bag",
        cwd,
        name="composed",
    )
    _ready(graph, (*GRAPH_NODES, "bam_recorder"))
    assert len(re.findall(r"\[(container|recorder)-\d+\]: process started", graph.output())) == 2
    wait_for(
        lambda: any(int(n) >= 5000 for n in re.findall(r"recorded (\d+) messages", graph.output())),
        what=lambda: graph.describe(),
    )
    assert graph.stop() == 0, graph.describe()
    out = graph.output()
    assert re.search(r"\[container-\d+\]: process has finished cleanly", out), out[-3000:]
    assert re.search(r"\[recorder-\d+\]: process has finished cleanly", out), out[-3000:]
    summary = json.loads(re.findall(r'(\{"recording": .*\})\s*$', out, re.M)[-1])["recording"]
    assert summary["streams"]["bam/joint_states"]["received"] >= 1000, summary
    assert list((cwd / "bag").glob("*.mcap")), "no bag in the current folder"


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize(
    ("launch_file", "process"), [("graph.launch.py", "driver"), ("composed.launch.py", "container")]
)
def test_can_arguments_reach_the_driver(colcon_ws, launch, launch_file, process):
    """The lab PC's bring-up line without a params file of one's own, where no CAN device exists
    (the test's loopback-only namespace): the driver names exactly the interface and channel of
    the command line, in one line; the container (autostart) ends with exit code 2, the managed
    driver of graph.launch.py stays unconfigured (a lifecycle manager's configure failed)."""
    cwd = colcon_ws.new_cwd(f"can_{process}")
    graph = colcon_ws.start(
        launch,
        f"ros2 launch bam_bringup {launch_file} backend:=can can_interface:=socketcan "
        "can_channel_main:=can0 can_channel_ft:=can1 ve:=none",
        cwd,
        name=f"can_{process}",
    )
    why = r"cannot open CAN channel main \(interface socketcan, channel can0\): \[Errno \d+\]"
    if process == "container":  # autostart in the process: asked to come up, it cannot
        graph.wait_for_output(rf"\[bam_driver\]: cannot start: {why}")
        graph.wait_for_output(
            rf"\[ERROR\] \[{process}-\d+\]: process has died \[pid \d+, exit code 2"
        )
        said = r"\[bam_driver\]: cannot start"
    else:  # the managed driver: the launch's configure fails, the node waits unconfigured
        graph.wait_for_output(rf"\[bam_driver\]: configure failed: {why}.*; unconfigured \(retry")
        said = r"\[bam_driver\]: configure failed"
        assert "process has died" not in graph.output()  # it waits, unconfigured
    out = graph.output()
    assert "Traceback" not in out, out[-3000:]
    assert len(re.findall(said, out)) == 1, out[-3000:]
    graph.stop()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize(
    ("launch_file", "sig"),
    [("graph.launch.py", signal.SIGTERM), ("composed.launch.py", signal.SIGKILL)],
    ids=["graph-SIGTERM", "composed-SIGKILL"],
)
def test_ending_ros2_launch_stops_every_node(colcon_ws, launch, launch_file, sig):
    """Issue #19: SIGTERM to ``ros2 launch`` left the driver, controller, VE and task running
    (PPID 1; launch on SIGTERM only cancels itself, ros2/launch#666). Now each node asks for
    SIGTERM when its parent ends, so however the launch process ends (SIGTERM, even SIGKILL)
    every node stops cleanly: the driver applies its safe command and the recorder closes its
    bag. Their screen went with launch; the ROS log files keep their last lines."""
    cwd = colcon_ws.new_cwd(f"end_{launch_file}_{sig.name}")
    graph = colcon_ws.start(
        launch,
        f"ros2 launch bam_bringup {launch_file} record:=true record_out:=bag",
        cwd,
        name=f"end_{sig.name}",
    )
    _ready(graph, (*GRAPH_NODES, "bam_recorder"))
    graph.wait_for_output(r"recorded [1-9]\d* messages")
    nodes = {pid: process_command(pid, 2) for pid in child_processes(graph.pid)}
    assert len(nodes) == (5 if launch_file == "graph.launch.py" else 2), nodes
    os.kill(graph.pid, sig)  # the launch process alone, not its process group
    graph.wait()
    # The recorder ends after its drain (at most 20 s: RecorderNode.drain), the parameter round
    # and the bag's close; under a loaded CI machine that has taken more than 30 s.
    wait_for(
        lambda: not any(process_running(pid) for pid in nodes),
        timeout=60.0,
        what=lambda: (
            "every node to end; still running: "
            + str({p: c for p, c in nodes.items() if process_running(p)})
        ),
    )
    driver = next(p for p, c in nodes.items() if re.search(r"/(driver|container)$", c))
    log = next((colcon_ws.home / "ros_log").glob(f"python_{driver}_*.log")).read_text()
    assert "stopped: safe command applied (motor 0), backend closed" in log, log[-3000:]
    assert (cwd / "bag" / "metadata.yaml").is_file(), list((cwd / "bag").iterdir())
