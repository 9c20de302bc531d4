"""Fault drills while the whole graph runs as separate processes (driver, controller, viscous VE,
task, recorder): stall the controller (SIGSTOP, SIGCONT), kill the task, the VE, the controller,
stop the driver, stop the recorder; each ends in the state the README's Safety table documents,
motor 0 where required, and the bag is readable and says what was lost."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import VENV_BIN, child_processes, process_running, wait_for
from sensor_msgs.msg import JointState

from bam_msgs_py.names import Topics
from bam_msgs_py.qos import STATE_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.long]
DRV, CTRL = "bam_driver: state", "bam_controller: state"


def _motor_zero(acts):
    acts.clear()
    wait_for(
        lambda: acts.latest is not None and abs(acts.latest.effort[3]) < 1e-6,
        what="motor current 0",
    )


def _kill(proc, sig=signal.SIGKILL):
    proc.signal(sig)
    if sig in (signal.SIGKILL, signal.SIGTERM):
        proc.popen.wait(15)


def test_fault_drills(launch, ros_context, tmp_path):
    diag = Diagnostics(ros_context)
    acts = ros_context.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
    bag = tmp_path / "drill_bag"
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.5"], name="recorder"
    )
    rec.wait_for_output("recording")
    ctrl = launch(["controller", *CONTROLLER_ARGS])
    ve = launch(["viscous", *VE_ARGS])
    task = launch(["task"])
    drv = launch(["driver", *DRIVER_ARGS])
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")
    diag.wait(CTRL, lambda v: v["ve_publishers"] == "1")

    # 1. stall the controller: driver watchdog -> safe command, motor 0; resumes on SIGCONT
    trips = int(diag.wait(DRV, lambda v: "watchdog_trips" in v)["watchdog_trips"])
    ctrl.signal(signal.SIGSTOP)
    diag.wait(DRV, lambda v: v["safe"] == "true" and int(v["watchdog_trips"]) > trips)
    _motor_zero(acts)
    ctrl.signal(signal.SIGCONT)
    # (once, under a loaded CI run, the driver never saw a command again: the controller's
    # status goes into the message should it time out)
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding", also=(CTRL,))

    # 2. kill the task: nothing else changes
    _kill(task)
    time.sleep(1.5)  # let time pass: the graph runs on without the task
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")

    # 3. kill the VE: the controller renders free motion, keeps commanding
    steps = int(diag.wait(CTRL, lambda v: True)["ve_absent_steps"])
    _kill(ve)
    diag.wait(CTRL, lambda v: v["ve_publishers"] == "0" and int(v["ve_absent_steps"]) > steps + 200)
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")

    # 4. kill the controller: driver safe, motor 0, WARN says why
    _kill(ctrl)
    d = diag.wait(DRV, lambda v: v["watchdog"] == "stale (safe command)")
    assert d["_level"] == 1 and "safe command" in d["_message"]
    _motor_zero(acts)

    # 5. restart the controller, then stop the driver (SIGTERM): safe command applied on the
    #    way out, the controller goes stale (ERROR) and commands nothing
    ctrl2 = launch(["controller", *CONTROLLER_ARGS])
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")
    _kill(drv, signal.SIGTERM)
    assert drv.returncode == 0 and "safe command applied (motor 0)" in drv.output()
    c = diag.wait(CTRL, lambda v: v["stale"] == "true")
    assert c["_level"] == 2
    assert ctrl2.alive

    # 6. stop the recorder: the bag is closed, readable, and its summary says what was lost
    assert rec.stop() in (0, 1)
    summary = json.loads(rec.output().strip().splitlines()[-1])["recording"]
    assert summary is not None
    from bam_experiments.bag_analysis import analyze_bag

    result, _ = analyze_bag(bag, settle_s=0.5)
    assert result["samples"] > 1000
    assert result["passivity"]["verdict"] in ("PASSIVE", "FLAGGED")
    assert result["guard"] is not None and result["guard"]["guard_cycles"] > 1000
    print(json.dumps({"recording": summary, "passivity": result["passivity"]}, default=str))


def _ppid(pid: int) -> int:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("PPid:")))


def test_an_orphaned_graph_stops_safely_on_its_watchdogs(launch, ros_context):
    """The graph started by a parent that is then killed (a launcher of a lab's own ended with
    SIGTERM, as upstream ros2 launch leaves its processes: ros2/launch#666), so every node runs
    on, orphaned: its watchdogs still hold. The controller killed: the driver goes safe, motor
    0; the driver stopped with SIGTERM: safe command on its way out."""
    diag = Diagnostics(ros_context)
    acts = ros_context.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
    bin_ = VENV_BIN
    parent = launch(
        [
            "bash",
            "-c",
            f"{bin_ / 'controller'} {' '.join(CONTROLLER_ARGS)} & "
            f"{bin_ / 'viscous'} {' '.join(VE_ARGS)} & "
            f"{bin_ / 'driver'} {' '.join(DRIVER_ARGS)} & wait",
        ],
        name="graph_parent",
    )
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")
    nodes = {}
    for pid in child_processes(parent.pid):
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[1].decode()
        nodes[Path(cmd).name] = pid
    assert set(nodes) == {"controller", "viscous", "driver"}, nodes
    os.kill(parent.pid, signal.SIGKILL)  # the parent alone: its children are orphaned
    parent.popen.wait(10)
    wait_for(lambda: all(_ppid(p) != parent.pid for p in nodes.values()), what="reparenting")
    diag.wait(DRV, lambda v: v["watchdog"] == "commanding")  # orphaned, still commanding

    os.kill(nodes["controller"], signal.SIGKILL)
    d = diag.wait(DRV, lambda v: v["watchdog"] == "stale (safe command)")
    assert d["_level"] == 1 and "safe command" in d["_message"]
    _motor_zero(acts)

    os.kill(nodes["driver"], signal.SIGTERM)
    wait_for(lambda: not process_running(nodes["driver"]), what="the driver to end")
    assert "stopped: safe command applied (motor 0), backend closed" in parent.output()
