"""VE swap while the graph runs, the two watchdogs, the driver's tare service (real processes)."""

from __future__ import annotations

import signal
import time

import pytest
from geometry_msgs.msg import WrenchStamped
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import wait_for
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from bam_driver.driver_core import DriverParams
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS

pytestmark = pytest.mark.ros


def test_ve_swap_free_motion_in_between(launch, ros_context):
    diag = Diagnostics(ros_context)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    ves = ros_context.subscribe(WrenchStamped, Topics.VE_WRENCH, SENSOR_QOS)
    launch(["controller", *CONTROLLER_ARGS])
    viscous = launch(["viscous", *VE_ARGS])
    launch(["driver", *DRIVER_ARGS])
    ves.wait_for_count(100)
    diag.wait("bam_controller: state", lambda v: v["ve_publishers"] == "1")

    assert viscous.stop() == 0  # stop the VE while the graph runs
    before = diag.wait("bam_controller: state", lambda v: v["ve_publishers"] == "0")
    cmds.clear()
    msgs = cmds.wait_for_count(200)
    # free motion: the controller commands no yaw/pitch brake without a VE
    assert all(m.effort[0] == 0.0 and m.effort[1] == 0.0 for m in msgs[-100:])
    after = diag.wait(
        "bam_controller: state",
        lambda v: int(v["ve_absent_steps"]) > int(before["ve_absent_steps"]) + 200,
    )
    assert after["free_yaw"] == "true" and after["free_pitch"] == "true"

    ves.clear()
    coulomb = launch(["coulomb", *VE_ARGS])
    ves.wait_for_count(100)
    diag.wait("bam_ve_coulomb: state", lambda v: int(v["published"]) > 100)
    diag.wait("bam_controller: state", lambda v: v["ve_publishers"] == "1")
    assert coulomb.alive


def test_driver_watchdog_when_controller_dies(launch, ros_context):
    diag = Diagnostics(ros_context)
    acts = ros_context.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
    ctrl = launch(["controller", *CONTROLLER_ARGS])
    launch(["driver", *DRIVER_ARGS])
    diag.wait("bam_driver: state", lambda v: v["watchdog"] == "commanding")
    ctrl.signal(signal.SIGKILL)
    ctrl.popen.wait(10)
    d = diag.wait(
        "bam_driver: state",
        lambda v: v["watchdog"] == "stale (safe command)" and int(v["watchdog_trips"]) >= 1,
    )
    assert d["safe"] == "true"
    # the safe command reaches the device: motor current decays to 0 (3257 current loop, 0.3 ms)
    acts.clear()
    wait_for(
        lambda: acts.latest is not None and abs(acts.latest.effort[3]) < 1e-6,
        what="motor current 0 after the watchdog",
    )
    # and it stays applied: every later cycle is a stale one, with no new trip
    stale = int(d["stale"])
    later = diag.wait("bam_driver: state", lambda v: int(v["stale"]) > stale + 500)
    assert later["watchdog"] == "stale (safe command)"
    assert int(later["watchdog_trips"]) == int(d["watchdog_trips"])


def test_controller_stops_when_driver_stops(launch, ros_context):
    diag = Diagnostics(ros_context)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    launch(["controller", *CONTROLLER_ARGS])
    driver = launch(["driver", *DRIVER_ARGS])
    cmds.wait_for_count(100)
    assert driver.stop() == 0  # SIGINT: clean exit 0
    assert "safe command applied" in driver.output()
    c = diag.wait("bam_controller: state", lambda v: v["stale"] == "true")
    assert int(c["stale_events"]) >= 1 and c["_level"] == 2  # ERROR
    # let time pass: what was on the way arrives, then a window in which nothing may come
    time.sleep(0.3)
    n = len(cmds)
    time.sleep(0.5)
    assert len(cmds) == n  # no commands without sensor data


def test_tare_at_rest_and_refused_while_moving(launch, ros_context):
    rest = launch(["driver", *DRIVER_ARGS, "-p", "operator_enabled:=false"])
    rest.wait_for_output("ready")
    resp = ros_context.call(Trigger, "/bam_driver/tare", Trigger.Request())
    assert resp.success, resp.message
    assert "tare done" in resp.message
    assert rest.stop() == 0

    joints = ros_context.subscribe(JointState, Topics.JOINT_STATES, SENSOR_QOS, keep=1)
    moving = launch(["driver", *DRIVER_ARGS, "-p", "operator_enabled:=true"])
    moving.wait_for_output("ready")
    # the operator drags the free device along the target: a joint faster than the tare allows
    vmax = DriverParams().tare_max_speed
    wait_for(
        lambda: (
            joints.latest is not None
            and any(abs(v) > 2 * m for v, m in zip(joints.latest.velocity, vmax, strict=True))
        ),
        what=lambda: f"a moving device (latest {joints.latest})",
    )
    resp = ros_context.call(Trigger, "/bam_driver/tare", Trigger.Request())
    assert not resp.success and "moving" in resp.message, resp.message
