"""Namespaces in the contract: relative topics resolved per graph, status and parameter-event
labels, and a bag's topics mapped back to the contract's names (no ROS)."""

from __future__ import annotations

import pytest

from bam_msgs_py.names import (
    ContractError,
    Topics,
    bag_topic_keys,
    label_in,
    namespace_of,
    node_label,
    resolve,
)


def test_topics_resolve_in_the_namespace_and_global_ones_stay():
    assert resolve(Topics.COMMAND) == "/bam/command"
    assert resolve(Topics.COMMAND, "left") == "/left/bam/command"
    assert resolve(Topics.JOINT_STATES, "/lab/left/") == "/lab/left/bam/joint_states"
    for glob in (Topics.DIAGNOSTICS, Topics.CLOCK, Topics.PARAMETER_EVENTS):
        assert resolve(glob, "/left") == glob


@pytest.mark.parametrize("bad", ["1left", "le ft", "left-arm", "a//b/ü"])
def test_a_namespace_ros_would_refuse_is_refused(bad):
    with pytest.raises(ContractError, match="namespace"):
        namespace_of(bad)


def test_status_labels_name_the_namespace():
    assert node_label("/", "bam_driver") == "bam_driver"
    assert node_label("/left", "bam_driver") == "left/bam_driver"
    assert label_in("left/bam_driver: state", "/left") == "bam_driver: state"
    assert label_in("left/bam_driver: state", "/") is None
    assert label_in("bam_driver: state", "/left") is None
    assert label_in("/right/bam_controller", "right") == "bam_controller"  # a parameter event


def test_a_bag_of_two_graphs_must_be_told_which():
    topics = ["/left/bam/joint_states", "/right/bam/joint_states", "/diagnostics"]
    with pytest.raises(ContractError, match="namespaces /left, /right"):
        bag_topic_keys(topics)
    ns, keys = bag_topic_keys(topics, "right")
    assert ns == "/right"
    assert keys == {"/right/bam/joint_states": Topics.JOINT_STATES, "/diagnostics": "/diagnostics"}
    assert bag_topic_keys(["/bam/joint_states"]) == ("/", {"/bam/joint_states": "bam/joint_states"})
