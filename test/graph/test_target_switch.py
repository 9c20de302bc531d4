"""The dot switched at a device-time instant (a study's trial change): the task node publishes
the new trajectory and its instant, the sim backend's simulated operator follows it from there;
a VE node's time origin moves to a given device time."""

from __future__ import annotations

import re

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_helpers import DRIVER_ARGS, VE_ARGS
from ros_helpers import wait_for

from bam_msgs_py.names import Topics
from bam_msgs_py.qos import SWITCH_QOS
from bam_msgs_py.target_switch import STATUS_NAME, TargetSwitch

pytestmark = pytest.mark.ros


def test_the_simulated_operator_follows_the_dot_from_its_switch(launch, ros_context):
    switches = ros_context.subscribe(DiagnosticArray, Topics.TARGET_TRAJECTORY, SWITCH_QOS)
    drv = launch(["driver", *DRIVER_ARGS])
    task = launch(["task"])
    ve = launch(["coulomb", *VE_ARGS])
    drv.wait_for_output("ready")
    task.wait_for_output("ready")
    ros_context.wait_for_node("bam_task")
    now_s = ros_context.node.get_clock().now().nanoseconds * 1e-9
    at = round(now_s + 2.0, 3)
    res = ros_context.set_parameters_atomically(
        "bam_task", {"axis": "linear", "amplitude": 0.2, "switch_after_s": at}
    )
    assert res.successful, res.reason
    msg = switches.wait_for_count(1)[-1]
    (status,) = [s for s in msg.status if s.name == STATUS_NAME]
    switch = TargetSwitch.from_values({kv.key: kv.value for kv in status.values})
    assert switch.from_ns == round(at * 1e9)
    assert switch.trajectory["axis"] == "linear" and switch.trajectory["amplitude"] == 0.2
    drv.wait_for_output(
        re.escape(f"simulated operator follows the linear dot from device time {at:.3f} s")
    )
    task.wait_for_output(re.escape(f"trajectory: linear dot from device time {at:.3f} s"))
    # a refused trajectory changes nothing and publishes nothing
    [bad] = ros_context.set_parameters("bam_task", {"axis": "roll"})
    assert not bad.successful
    # the VE's time origin at a device time: accepted at runtime
    ros_context.wait_for_node("bam_ve_coulomb")
    [ok] = ros_context.set_parameters("bam_ve_coulomb", {"time_origin_s": at})
    assert ok.successful, ok.reason
    wait_for(lambda: len(switches.messages) == 1, what="no second switch")
    assert ve.alive
