"""The managed driver and namespaced graphs, from the colcon workspace through the real ``ros2``
command line (as in test_ros2_launch.py: the lab shell, a folder outside the repository, the
session's loopback-only namespace and ROS domain).

- ``ros2 lifecycle get /bam_driver`` says active after ``ros2 launch``; ``ros2 lifecycle set
  /bam_driver deactivate`` in the middle of a recorded trial is the software stop (the safe
  command from the next cycle on, commands refused), ``activate`` resumes; the bag shows the stop
  and ``bam analyze`` reports it as a segment of its own. The session is recorded in real time
  and ended with Ctrl-C: the bag is complete and every process finishes cleanly.
- Two graphs, ``namespace:=left`` and ``namespace:=right``, on the simulated BAM in one domain:
  each streams at about 1 kHz on its own topics, neither driver sees the other's controller, and
  a hostile command publisher on ``/left/bam/command`` is refused by the left driver only.
"""

from __future__ import annotations

import contextlib
import json
import re

import pytest
from ros_helpers import wait_for

from bam_session.bag_arrays import load_bag

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)

GRAPH_NODES = ("bam_driver", "bam_controller", "bam_ve_viscous", "bam_task")
HZ_MIN_TWO_GRAPHS, HZ_MAX = 250.0, 1100.0
"""``ros2 topic hz`` of one graph's joint states while two graphs (ten processes) share the two
cores: its Python subscriber is a lower bound of the driver's 1 kHz (test_ros2_launch.py); the
band says "about 1 kHz, not 100 Hz, not doubled"."""


def _ready(proc, nodes=GRAPH_NODES, namespace: str = "") -> None:
    prefix = f"{namespace}." if namespace else ""
    for node in nodes:
        proc.wait_for_output(rf"\[{re.escape(prefix + node)}\]: ready")


def _recorded(proc) -> int:
    return max((int(n) for n in re.findall(r"recorded (\d+) messages", proc.output())), default=0)


@pytest.mark.ros
@pytest.mark.slow
def test_software_stop_through_ros2_lifecycle(colcon_ws, launch):
    cwd = colcon_ws.new_cwd("lifecycle")
    graph = colcon_ws.start(
        launch,
        "ros2 launch bam_bringup graph.launch.py record:=true record_out:=bag",
        cwd,
        name="lifecycle",
    )
    try:
        _ready(graph, (*GRAPH_NODES, "bam_recorder"))
        colcon_ws.run_until("ros2 lifecycle get /bam_driver", cwd, r"active \[3\]")
        nodes = colcon_ws.run_until("ros2 lifecycle nodes", cwd, r"/bam_driver").stdout
        assert nodes.split() == ["/bam_driver"], nodes  # the one managed node (README)
        wait_for(lambda: _recorded(graph) >= 6000, what=graph.describe)
        out = colcon_ws.run_until(
            "ros2 lifecycle set /bam_driver deactivate", cwd, r"Transition"
        ).stdout
        assert "Transitioning successful" in out, out
        colcon_ws.run_until("ros2 lifecycle get /bam_driver", cwd, r"inactive \[2\]")
        at_stop = _recorded(graph)
        wait_for(lambda: _recorded(graph) >= at_stop + 8000, what=graph.describe)
        out = colcon_ws.run_until(
            "ros2 lifecycle set /bam_driver activate", cwd, r"Transition"
        ).stdout
        assert "Transitioning successful" in out, out
        at_resume = _recorded(graph)
        wait_for(lambda: _recorded(graph) >= at_resume + 6000, what=graph.describe)
        assert graph.stop() == 0, graph.describe()
        log = graph.output()
        # A real-time session with a stop in it, ended with Ctrl-C: the driver skips cycles on a
        # loaded machine and the VE's answers come and go; neither is a loss. The bag is
        # complete (nothing published is missing), the recorder finishes cleanly (exit 0) and
        # launch reports no "process has died".
        summary = json.loads(re.findall(r'(\{"recording": .*\})\s*$', log, re.M)[-1])
        summary = summary["recording"]
        assert summary["complete"] and summary["lost"] == 0, summary
        assert re.search(r"\[recorder-\d+\]: process has finished cleanly", log), log[-3000:]
        assert "process has died" not in log, log[-3000:]
        assert "inactive (software stop): safe command applied (motor 0)" in log
        assert "active: accepting commands" in log
        # the controller's PI integrated against an unbraked device meanwhile: reset once
        assert log.count("[bam_controller]: driver active again: integrators reset") == 1, log

        # The bag: the driver's state says the stop took one cycle and applied motor 0, and
        # that commands were refused meanwhile.
        bag = load_bag(cwd / "bag")
        states = [
            v
            for _, statuses in bag.diagnostics
            if (v := statuses.get("bam_driver: state")) is not None
        ]
        assert {v["lifecycle"] for v in states} >= {"active", "inactive"}
        last = states[-1]
        assert int(last["last_stop_cycles"]) == 1, last
        assert float(last["last_stop_motor_nm"]) == 0.0, last
        assert int(last["commands_refused_inactive"]) > 500, last
        print(
            "driver state: "
            + json.dumps({k: last[k] for k in ("last_stop_cycles", "last_stop_motor_nm")})
            + f", commands refused while inactive: {last['commands_refused_inactive']}"
        )

        # bam analyze: the stop is a segment of its own, between two commanded ones.
        report = colcon_ws.run(
            "ros2 run bam_experiments bam analyze bag --json --no-figures --out analysis",
            cwd=cwd,
            timeout=300,
        )
        assert report.returncode == 0, report.stdout[-3000:]
        doc = json.loads(next(ln for ln in report.stdout.splitlines()[::-1] if ln[:1] == "{"))
        segs = doc["segments"]
        controls = [s["control"] for s in segs]
        # (the samples between configure and activate at the start are a stopped segment too)
        stops = [i for i, s in enumerate(segs) if any("software stop" in w for w in s["starts"])]
        assert len(stops) == 1, [(s["control"], s["starts"]) for s in segs]
        k = stops[0]
        stop = segs[k]
        assert stop["control"] == "stopped", stop
        assert stop["driver"] == "inactive", stop
        assert any("software stop" in why for why in stop["starts"]), stop
        assert 0 < k < len(segs) - 1, controls
        assert segs[k + 1]["driver"] == "active", segs[k + 1]
        assert any("commands resumed" in why for why in segs[k + 1]["starts"]), segs[k + 1]
        # 8000 recorded messages at most ~4.3 k/s (four 1 kHz streams and the slow ones): ≥ 1.8 s
        assert 1.5 <= stop["duration_s"] <= 60.0, stop
        print(f"segments: {[(s['control'], round(s['duration_s'], 2)) for s in segs]}")
    finally:
        with contextlib.suppress(Exception):
            colcon_ws.run("ros2 daemon stop", cwd=cwd)


@pytest.mark.ros
@pytest.mark.slow
def test_two_namespaced_graphs_share_a_domain(colcon_ws, launch):
    cwd = colcon_ws.new_cwd("namespaces")
    graphs = {
        ns: colcon_ws.start(
            launch, f"ros2 launch bam_bringup graph.launch.py namespace:={ns}", cwd, name=ns
        )
        for ns in ("left", "right")
    }
    try:
        for ns, proc in graphs.items():
            _ready(proc, namespace=ns)
        for ns in graphs:
            colcon_ws.run_until(f"ros2 lifecycle get /{ns}/bam_driver", cwd, r"active \[3\]")
        topics = colcon_ws.run_until("ros2 topic list", cwd, r"/right/bam/joint_states").stdout
        assert "/left/bam/joint_states" in topics.split(), topics
        assert "/bam/joint_states" not in topics.split(), topics  # nothing left in the root

        rates = {}
        for ns in graphs:
            hz = colcon_ws.start(launch, f"ros2 topic hz /{ns}/bam/joint_states", cwd, f"hz_{ns}")
            rates[ns] = wait_for(
                lambda hz=hz: (
                    (r := [float(x) for x in re.findall(r"average rate: ([\d.]+)", hz.output())])
                    and len(r) >= 3
                    and r
                ),
                what=hz.describe,
            )
            hz.stop()
        print(f"ros2 topic hz: {rates}")
        for ns, r in rates.items():
            assert max(r) >= HZ_MIN_TWO_GRAPHS and all(x <= HZ_MAX for x in r), (ns, r)
        # Neither driver saw the other's controller: the one-commander rule never broke.
        for proc in graphs.values():
            assert "one-commander rule broken" not in proc.output(), proc.tail()

        # A hostile command on the left: the left driver refuses it, the right one is untouched.
        hostile = colcon_ws.start(
            launch,
            "ros2 topic pub -r 50 /left/bam/command sensor_msgs/msg/JointState "
            "'{name: [brake_yaw, brake_pitch, brake_linear, motor_linear], "
            "effort: [0.0, 0.0, 0.0, 0.5]}'",
            cwd,
            name="hostile",
        )
        graphs["left"].wait_for_output(
            r"\[left\.bam_driver\]: one-commander rule broken: 2 publishers on "
            r"/left/bam/command: .*refusing commands, safe command applied \(motor 0\)"
        )
        hostile.stop()
        graphs["left"].wait_for_output(r"\[left\.bam_driver\]: one commander again")
        assert "one-commander rule broken" not in graphs["right"].output()
    finally:
        for proc in graphs.values():
            proc.stop()
        with contextlib.suppress(Exception):
            colcon_ws.run("ros2 daemon stop", cwd=cwd)
