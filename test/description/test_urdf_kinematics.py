"""The generated URDF against the hand-written kinematics (:mod:`bam_control.kinematics`).

Two URDF libraries read the XML of :func:`bam_description.robot_description` independently of
bam's code: yourdfpy (its forward kinematics of ``bam_ft_sensor``) and pinocchio (forward
kinematics and the frame Jacobian, expressed in ``bam_base`` axes). For random q inside the joint
limits both must give p(q) = r e_r (:func:`~bam_control.kinematics.forward`), the attitude
A(q) = [e_r | e_θ | e_φ] (:func:`~bam_control.kinematics.attitude`) and, pinocchio's linear
Jacobian, J(q) (:func:`~bam_control.kinematics.jacobian`), to 1e-9 (yourdfpy: 1e-8). The joints,
frames and limits
are the contract's (:mod:`bam_msgs_py.names`) and the plant's end stops (config/sim.yaml).
"""

from __future__ import annotations

import io
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.kinematics import attitude, forward, jacobian
from bam_description import build_urdf, robot_description, rviz_config
from bam_description.urdf import joint_effort_limits
from bam_msgs_py.config import config_dir
from bam_msgs_py.device import device_description
from bam_msgs_py.names import BASE_FRAME, FT_FRAME, JOINT_NAMES
from bam_sim.params import load_sim_params

TOL = 1e-9
PLANT = load_sim_params().plant
URDF_TEXT = robot_description()
MODEL = pin.buildModelFromXML(URDF_TEXT)
FT_ID = MODEL.getFrameId(FT_FRAME)
YOURDF = yourdfpy.URDF.load(io.StringIO(URDF_TEXT))


def configurations():
    """q within the plant's end stops (rad, rad, m)."""
    return st.tuples(
        *(
            st.floats(lo, hi, allow_nan=False)
            for lo, hi in zip(PLANT.q_min, PLANT.q_max, strict=True)
        )
    ).map(np.array)


def test_joints_frames_and_limits_are_the_contracts():
    assert tuple(MODEL.names)[1:] == JOINT_NAMES
    assert tuple(YOURDF.actuated_joint_names) == JOINT_NAMES
    assert YOURDF.base_link == BASE_FRAME
    assert FT_FRAME in YOURDF.link_map
    np.testing.assert_array_equal(MODEL.lowerPositionLimit, PLANT.q_min)
    np.testing.assert_array_equal(MODEL.upperPositionLimit, PLANT.q_max)
    np.testing.assert_array_equal(MODEL.effortLimit, joint_effort_limits(PLANT))


def test_urdf_follows_the_sim_config_and_the_device_description(tmp_path):
    """Another sim config or device description, another URDF: the numbers are read, not
    copied; the masses are the device's (device.yaml), not the simulated plant's."""
    path = tmp_path / "sim.yaml"
    path.write_text("plant:\n  moving_mass_kg: 2.5\n  q_max: [1.0, 0.5, 1.1]\n")
    device = tmp_path / "device.yaml"
    text = (config_dir() / "device.yaml").read_text(encoding="utf-8")
    device.write_text(text.replace("moving_mass_kg: 3.56", "moving_mass_kg: 2.75"))
    model = pin.buildModelFromXML(robot_description(path, device))
    assert model.inertias[MODEL.getJointId("linear")].mass == 2.75
    np.testing.assert_array_equal(model.upperPositionLimit, [1.0, 0.5, 1.1])
    model = pin.buildModelFromXML(robot_description(path))
    assert model.inertias[MODEL.getJointId("linear")].mass == device_description().moving_mass_kg


def test_no_rigid_body_for_too_small_a_yaw_inertia():
    with pytest.raises(ValueError, match="no rigid body"):
        build_urdf(replace(PLANT, yaw_inertia0_kgm2=0.2, pitch_inertia0_kgm2=0.5))


@pytest.mark.slow  # the urdf script in a process of its own: seconds
def test_urdf_script_prints_the_description(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "bam_description.urdf"], capture_output=True, text=True, check=True
    )
    assert out.stdout == URDF_TEXT
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant:\n  no_such_key: 1\n")
    err = subprocess.run(
        [sys.executable, "-m", "bam_description.urdf", "--sim-config", str(bad)],
        capture_output=True,
        text=True,
    )
    assert err.returncode == 2 and "no_such_key" in err.stderr and err.stdout == ""


def test_rviz_config_shows_the_robot_markers_and_ve_force():
    text = rviz_config().read_text()
    for needed in (
        "Fixed Frame: bam_base",
        "rviz_default_plugins/RobotModel",
        "Value: /robot_description",
        "rviz_default_plugins/MarkerArray",
        "Value: /bam/markers",
        "rviz_default_plugins/Wrench",
        "Value: /bam/ve/wrench",
    ):
        assert needed in text, needed


@settings(max_examples=300, deadline=None)
@given(configurations())
def test_yourdfpy_forward_kinematics_is_p_and_a(q):
    YOURDF.update_cfg(q)
    t = YOURDF.get_transform(frame_to=FT_FRAME, frame_from=BASE_FRAME)
    # 1e-8: yourdfpy drops angles near 1e-9 rad (seen: φ = 1e-9 gave z = 0 at r = 1.25 m)
    np.testing.assert_allclose(t[:3, 3], forward(q), rtol=0, atol=10 * TOL)
    np.testing.assert_allclose(t[:3, :3], attitude(q), rtol=0, atol=10 * TOL)


@settings(max_examples=300, deadline=None)
@given(configurations())
def test_pinocchio_forward_kinematics_and_jacobian_are_p_a_and_j(q):
    data = MODEL.createData()
    pin.forwardKinematics(MODEL, data, q)
    pin.updateFramePlacements(MODEL, data)
    placement = data.oMf[FT_ID]
    np.testing.assert_allclose(placement.translation, forward(q), rtol=0, atol=TOL)
    np.testing.assert_allclose(placement.rotation, attitude(q), rtol=0, atol=TOL)
    jac = pin.computeFrameJacobian(MODEL, data, q, FT_ID, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(jac[:3], jacobian(q), rtol=0, atol=TOL)


def test_urdf_is_one_tree_rooted_at_bam_base():
    root = ET.fromstring(URDF_TEXT)
    children = {j.find("child").get("link") for j in root.iter("joint")}
    links = {link.get("name") for link in root.iter("link")}
    assert links - children == {BASE_FRAME}
