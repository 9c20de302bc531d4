"""The contract: names, topics and the converters, with real message classes."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from bam_msgs_py import ACTUATOR_NAMES, BASE_FRAME, FT_FRAME, JOINT_NAMES, ContractError, convert
from bam_msgs_py.names import NodeNames, Topics


def test_names_and_order() -> None:
    assert JOINT_NAMES == ("yaw", "pitch", "linear")
    assert ACTUATOR_NAMES == ("brake_yaw", "brake_pitch", "brake_linear", "motor_linear")
    assert (BASE_FRAME, FT_FRAME) == ("bam_base", "bam_ft_sensor")
    topics = [v for k, v in vars(Topics).items() if k.isupper()]
    assert len(topics) == len(set(topics))
    # the device's topics are relative (resolved in the node's namespace); the ROS-wide ones global
    glob = {Topics.DIAGNOSTICS, Topics.CLOCK, Topics.PARAMETER_EVENTS}
    assert glob == {"/diagnostics", "/clock", "/parameter_events"}
    assert all(t.startswith(("bam/", "bam_driver/")) for t in topics if t not in glob)
    assert NodeNames.virtual_env("viscous") == "bam_ve_viscous"


def test_stamp_round_trip() -> None:
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_733_000_000_123_456_789):
        assert convert.stamp_to_ns(convert.ns_to_stamp(ns)) == ns
    with pytest.raises(ContractError, match="negative"):
        convert.ns_to_stamp(-1)


def test_joint_state_round_trip_reuses_message() -> None:
    msg = JointState()
    out = convert.fill_joint_state(msg, 5_000_000, [0.1, -0.2, 0.7], [1.0, 2.0, -0.5])
    assert out is msg
    sample = convert.joint_state_from_msg(msg)
    assert sample.stamp_ns == 5_000_000
    np.testing.assert_allclose(sample.position, [0.1, -0.2, 0.7])
    np.testing.assert_allclose(sample.velocity, [1.0, 2.0, -0.5])
    convert.fill_joint_state(msg, 6_000_000, [0.0, 0.0, 0.5], [0.0, 0.0, 0.0])
    assert convert.joint_state_from_msg(msg).position[2] == 0.5


@pytest.mark.parametrize(
    ("names", "pos", "vel", "match"),
    [
        (["pitch", "yaw", "linear"], [0, 0, 0], [0, 0, 0], "names"),
        (["yaw", "pitch"], [0, 0], [0, 0], "names"),
        (list(JOINT_NAMES), [0, 0], [0, 0, 0], "need 3"),
        (list(JOINT_NAMES), [0, math.nan, 0], [0, 0, 0], "non-finite"),
        (list(JOINT_NAMES), [0, 0, 0], [0, math.inf, 0], "non-finite"),
    ],
)
def test_joint_state_rejections(names, pos, vel, match) -> None:
    msg = JointState(name=names, position=[float(x) for x in pos], velocity=[float(x) for x in vel])
    with pytest.raises(ContractError, match=match):
        convert.joint_state_from_msg(msg)


def test_command_round_trip_and_rejections() -> None:
    msg = convert.fill_command(JointState(), 42, [0.1, 0.2, 0.3, -0.05])
    stamp, effort = convert.command_from_msg(msg)
    assert stamp == 42
    np.testing.assert_allclose(effort, [0.1, 0.2, 0.3, -0.05])
    with pytest.raises(ContractError, match="brake torques"):
        convert.fill_command(JointState(), 0, [-0.1, 0, 0, 0])
    with pytest.raises(ContractError, match="need 4"):
        convert.fill_command(JointState(), 0, [0, 0, 0])
    bad = JointState(name=list(ACTUATOR_NAMES), effort=[0.0, 0.0, math.nan, 0.0])
    with pytest.raises(ContractError, match="non-finite"):
        convert.command_from_msg(bad)
    wrong = JointState(name=[*JOINT_NAMES, "x"], effort=[0.0] * 4)
    with pytest.raises(ContractError, match="names"):
        convert.command_from_msg(wrong)
    neg = JointState(name=list(ACTUATOR_NAMES), effort=[0.0, -1.0, 0.0, 0.0])
    with pytest.raises(ContractError, match="brake torques"):
        convert.command_from_msg(neg)


def test_actuator_state_round_trip() -> None:
    msg = convert.fill_actuator_state(JointState(), 7, [0.5, 0.6, 0.7, -1.2])
    stamp, current = convert.actuator_state_from_msg(msg)
    assert stamp == 7
    np.testing.assert_allclose(current, [0.5, 0.6, 0.7, -1.2])


def test_wrench_round_trip_and_frame_check() -> None:
    msg = convert.fill_wrench(WrenchStamped(), 9, FT_FRAME, [1.0, -2.0, 3.0], [0.1, 0.2, 0.3])
    sample = convert.wrench_from_msg(msg, FT_FRAME)
    assert sample.stamp_ns == 9 and sample.frame_id == FT_FRAME
    np.testing.assert_allclose(sample.force, [1.0, -2.0, 3.0])
    np.testing.assert_allclose(sample.torque, [0.1, 0.2, 0.3])
    with pytest.raises(ContractError, match="frame_id"):
        convert.wrench_from_msg(msg, BASE_FRAME)
    with pytest.raises(ContractError, match="unknown frame_id"):
        convert.fill_wrench(WrenchStamped(), 0, "world", [0, 0, 0])
    with pytest.raises(ContractError, match="non-finite"):
        convert.fill_wrench(WrenchStamped(), 0, BASE_FRAME, [0, math.nan, 0])
    msg.wrench.force.y = math.inf
    with pytest.raises(ContractError, match="non-finite"):
        convert.wrench_from_msg(msg, FT_FRAME)


def test_readme_spells_the_names_a_commander_needs() -> None:
    # Writing a commander or a VE from the README alone: its field table uses the contract's
    # names, in the contract's order, and the frames.
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    rows = {
        m.group(1): m.group(2)
        for m in re.finditer(r"^\| `(/bam/[a-z_/]+)` \| (`[^|]+)\|", readme, re.M)
    }
    assert re.findall(r"`([a-z_]+)`", rows["/bam/joint_states"]) == list(JOINT_NAMES)
    assert re.findall(r"`([a-z_]+)`", rows["/bam/command"]) == list(ACTUATOR_NAMES)
    assert f"`{FT_FRAME}`" in readme and f"`{BASE_FRAME}`" in readme
