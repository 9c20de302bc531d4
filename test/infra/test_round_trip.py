"""Two real rclpy processes over the contract: JointState published by a child, validated here."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.qos import ReliabilityPolicy
from ros_helpers import wait_for
from sensor_msgs.msg import JointState

from bam_msgs_py import BASE_FRAME, JOINT_NAMES
from bam_msgs_py.convert import joint_state_from_msg
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import SENSOR_QOS

pytestmark = pytest.mark.ros  # the module imports rclpy


def test_joint_state_round_trip(launch, ros_context, ros_domain_id):
    got = ros_context.subscribe(JointState, Topics.JOINT_STATES, SENSOR_QOS)
    proc = launch.talker("joint_states", "--rate", "100")
    proc.wait_for_output("READY")
    ros_context.wait_for_publishers(Topics.JOINT_STATES)

    def talker_info():  # the node name arrives with the participant data, maybe a bit later
        infos = ros_context.node.get_publishers_info_by_topic(Topics.JOINT_STATES)
        return [i for i in infos if i.node_name == "bam_test_talker"]

    [info] = wait_for(talker_info, what="the talker's publisher info")
    assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT  # the contract QoS

    msgs = got.wait_for_count(30)
    indices = []
    for msg in msgs:
        sample = joint_state_from_msg(msg)  # validates names, lengths, finiteness
        assert tuple(msg.name) == JOINT_NAMES and msg.header.frame_id == BASE_FRAME
        i = round(sample.velocity[0])
        assert sample.stamp_ns == i * 1_000_000 + 1
        np.testing.assert_allclose(sample.position, (0.001 * i, -0.002 * i, 0.3))
        np.testing.assert_allclose(sample.velocity, (i, -i, 0.5))
        indices.append(i)
    assert indices == sorted(set(indices))  # best effort may drop, never duplicates or reorders
    assert proc.alive
    assert proc.stop() == 0
    assert "published" in proc.output()
    assert 1 <= ros_domain_id <= 100
