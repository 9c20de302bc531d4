"""The Fast DDS profile every bam node process uses (node_process.use_bam_dds_profile)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from bam_msgs_py.config import config_file
from bam_msgs_py.node_process import DDS_PROFILE_FILE, use_bam_dds_profile

pytestmark = pytest.mark.ros  # the module imports rclpy (through node_process)

NS = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_profile_shortens_the_lease_and_announces_often_enough() -> None:
    root = ET.parse(config_file(DDS_PROFILE_FILE)).getroot()
    part = root.find("d:profiles/d:participant", NS)
    assert part is not None and part.get("is_default_profile") == "true"
    disc = part.find("d:rtps/d:builtin/d:discovery_config", NS)
    lease = float(disc.find("d:leaseDuration/d:sec", NS).text)
    announce = float(disc.find("d:leaseAnnouncement/d:sec", NS).text)
    assert 2.0 <= lease < 20.0  # faster than Fast DDS's default 20 s, not twitchy
    assert announce * 3 <= lease  # three announcements may be lost before a peer is dropped
    # nothing else is overridden: transports and discovery range stay rmw_fastrtps's
    assert [c.tag.split("}")[1] for c in part.find("d:rtps", NS)] == ["builtin"]


@pytest.mark.parametrize(
    "env, expect_set",
    [
        ({}, True),
        ({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, True),
        ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, False),
        ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/lab/own.xml"}, False),
        ({"FASTDDS_DEFAULT_PROFILES_FILE": "/lab/own.xml"}, False),
    ],
)
def test_profile_env_respects_the_users_choice(monkeypatch, env, expect_set) -> None:
    for k in (
        "RMW_IMPLEMENTATION",
        "FASTRTPS_DEFAULT_PROFILES_FILE",
        "FASTDDS_DEFAULT_PROFILES_FILE",
    ):
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    import os

    got = use_bam_dds_profile()
    if expect_set:
        assert got == str(config_file(DDS_PROFILE_FILE))
        assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == got
    else:
        assert got is None
        assert os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") == env.get(
            "FASTRTPS_DEFAULT_PROFILES_FILE"
        )
