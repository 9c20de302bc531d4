"""Exactly one commander: a rogue second /bam/command publisher puts the driver in the safe
state (motor 0), /diagnostics says why, and it recovers when the graph is right again."""

from __future__ import annotations

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, Diagnostics
from sensor_msgs.msg import JointState

from bam_msgs_py.names import Topics
from bam_msgs_py.qos import STATE_QOS

pytestmark = pytest.mark.ros
CMD = "bam_driver: commander"
STATE = "bam_driver: state"


def _motor_currents(acts, n=20):
    """The last n motor currents (A), rounded: the sim motor current decays exponentially."""
    return [round(m.effort[3], 9) for m in acts.messages[-n:]]


def test_second_publisher_and_wrong_commander_are_refused(launch, ros_context):
    diag = Diagnostics(ros_context)
    acts = ros_context.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
    ctrl = launch(["controller", *CONTROLLER_ARGS])
    launch(["driver", *DRIVER_ARGS])
    ok = diag.wait(CMD, lambda v: v["publishers"] == "/bam_controller")
    assert ok["refusing"] == "false" and ok["_level"] == 0
    diag.wait(STATE, lambda v: v["watchdog"] == "commanding")

    # 1. a second publisher (rogue node) while the controller runs
    rogue = launch.talker("commander", "--name", "rogue_commander")
    # (until discovery has its node name the rogue shows as _NODE_NAME_UNKNOWN_: refused too)
    bad = diag.wait(CMD, lambda v: v["refusing"] == "true" and "/rogue_commander" in v["reason"])
    assert bad["_level"] == 2 and "2 publishers" in bad["reason"]
    assert bad["commander_faults"] == "1"
    diag.wait(STATE, lambda v: v["safe"] == "true" and int(v["commands_refused"]) > 0)
    acts.clear()
    acts.wait_for_count(20)
    assert _motor_currents(acts) == [0.0] * 20  # safe state: motor off while refused
    assert rogue.stop() == 0
    back = diag.wait(CMD, lambda v: v["refusing"] == "false")
    assert back["commander_recoveries"] == "1" and back["_level"] == 0
    diag.wait(STATE, lambda v: v["watchdog"] == "commanding")

    # 2. one publisher, but not the expected commander
    ctrl.stop()
    impostor = launch.talker("commander", "--name", "impostor")
    bad = diag.wait(CMD, lambda v: v["refusing"] == "true" and v["publishers"] == "/impostor")
    assert "not the expected commander /bam_controller" in bad["reason"]
    assert bad["commander_faults"] == "2"
    acts.clear()
    acts.wait_for_count(20)
    assert _motor_currents(acts) == [0.0] * 20
    impostor.stop()
    launch(["controller", *CONTROLLER_ARGS])
    back = diag.wait(
        CMD, lambda v: v["refusing"] == "false" and v["publishers"] == "/bam_controller"
    )
    assert back["commander_recoveries"] == "2" and back["commander_faults"] == "2"
    diag.wait(STATE, lambda v: v["watchdog"] == "commanding")
