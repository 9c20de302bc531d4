"""The BAM's URDF, from the device description and the simulator's parameters (no ROS import).

The masses of the device come from the device description (``config/device.yaml``,
:class:`bam_msgs_py.device.DeviceDescription`: ``moving_mass_kg``, ``linear_mass_kg``); every
other number of the model (inertias at r = 0, end stops, actuator capacities) from
:class:`bam_sim.params.PlantParams` (``config/sim.yaml``, where the simulated plant's truth
lives), which the device description does not hold; nothing is copied here. The kinematic
tree is the contract of ``docs/ARCHITECTURE.md`` ("Coordinates"; :mod:`bam_control.kinematics`)::

    bam_base --yaw (revolute, +z)--> bam_yaw_link --pitch (revolute, −y)--> bam_pitch_link
             --linear (prismatic, +x)--> bam_linear_link --(fixed)--> bam_ft_sensor

All joint origins are at the shoulder. ``bam_pitch_link`` is rotated by Rz(θ) Ry(−φ), so its axes
are A(q) = [e_r | e_θ | e_φ] of (10); the prismatic joint moves ``bam_linear_link`` to r along
its x, so ``bam_ft_sensor`` sits at p(q) = r e_r with attitude A(q): x radial, y azimuthal,
z elevation.

Inertia (the plant's kinetic energy, paper Sec. 5, :mod:`bam_sim.plant`)::

    T = ½ [ (I_θ0 + m (r cos φ)²) θ̇² + (I_φ0 + m r²) φ̇² + m_lin ṙ² ]

- ``bam_linear_link``: the point mass m = the device's ``moving_mass_kg`` at the grip (no
  rotational inertia);
- ``bam_pitch_link``: I_yy = I_φ0 about the pitch axis and I_xx = I_zz = I_φ0 / 2 (a flat ring in
  the x-z plane): equal I_xx and I_zz keep its share of the yaw inertia independent of φ, as T
  says, and I_φ0 / 2 is the least value a physical inertia allows (I_xx + I_zz ≥ I_yy);
- ``bam_yaw_link``: I_zz = I_θ0 − I_φ0 / 2 (the rest of the yaw inertia at r = 0).

Both structure links have their centre of mass at the shoulder, where gravity does no work, and
mass 0: the plant gives them no mass. Outside the URDF (not rigid-body terms): the pitch spring
balancer and its residual V_b, friction, brakes, end stops, and m_lin − m (drive inertia reflected
on the linear axis; 0 in the shipped config). Joint limits are the plant's end stops ``q_min``,
``q_max`` (rad, rad, m); effort limits the most the simulated actuators can exert at the joint
(brake saturation · torque_scale / Kb; on the linear axis the larger of that and the motor's
torque limit / Km), N·m, N·m, N. The stack sets no speed limit: ``velocity="0"`` (URDF requires
the attribute).
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from bam_msgs_py.device import DeviceDescription, device_description, load_device
from bam_msgs_py.names import BASE_FRAME, FT_FRAME, JOINT_NAMES
from bam_sim.params import PlantParams, load_sim_params

__all__ = [
    "LINKS",
    "build_urdf",
    "joint_effort_limits",
    "main",
    "robot_description",
    "rviz_config",
]

PACKAGE = "bam_description"
ROBOT_NAME = "bam"
LINKS: tuple[str, str, str, str, str] = (
    BASE_FRAME,
    "bam_yaw_link",
    "bam_pitch_link",
    "bam_linear_link",
    FT_FRAME,
)
"""The links, root first: each is the child of the joint before it (JOINT_NAMES, then the fixed
joint ``ft_sensor``)."""

# Display sizes of the visuals (m): shapes for RViz, no part of the dynamics.
_BASE_RADIUS, _BASE_HEIGHT = 0.08, 0.05
_PITCH_RADIUS, _PITCH_WIDTH = 0.06, 0.08
_ROD_RADIUS = 0.015
_SENSOR_RADIUS, _SENSOR_LENGTH = 0.0225, 0.0157


def _num(x: float) -> str:
    """A float as XML text that reads back bit for bit (repr: the shortest round trip)."""
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def joint_effort_limits(p: PlantParams) -> tuple[float, float, float]:
    """The most the simulated actuators can exert per joint (N·m, N·m, N): the brake's saturation
    torque × its ``torque_scale`` / Kb at the joint, and on the linear axis the larger of that and
    the motor's torque limit / Km (ARCHITECTURE.md "Actuators": joint effort = shaft torque / K)."""
    b = p.brake
    brakes = [b.saturation_torque_nm * s / kb for s, kb in zip(b.torque_scale, b.kb, strict=True)]
    motor = p.motor.torque_limit_nm / p.motor.km_m
    return brakes[0], brakes[1], max(brakes[2], motor)


def _inertial(
    link: ET.Element, mass: float, ixx: float, iyy: float, izz: float, comment: str
) -> None:
    link.append(ET.Comment(f" {comment} "))
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(
        inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy), iyz="0", izz=_num(izz)
    )


def _cylinder(link: ET.Element, radius: float, length: float, xyz: str, rpy: str) -> None:
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=xyz, rpy=rpy)
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=_num(radius), length=_num(length))


def _joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    axis: str | None = None,
    limits: tuple[float, float, float] | None = None,
) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=axis)
    if limits is not None:
        lo, hi, effort = limits
        ET.SubElement(
            joint, "limit", lower=_num(lo), upper=_num(hi), effort=_num(effort), velocity="0"
        )


def build_urdf(p: PlantParams, device: DeviceDescription | None = None) -> str:
    """The URDF (XML text) of the BAM with the inertias and limits of ``p`` (module docstring).

    Raises ValueError if no rigid body has the plant's inertias: I_θ0 < I_φ0 / 2 (the pitch
    structure alone would then have more yaw inertia than the whole arm at r = 0)."""
    d = device_description() if device is None else device
    i_yaw0, i_pitch0 = p.yaw_inertia0_kgm2, p.pitch_inertia0_kgm2
    i_ring = 0.5 * i_pitch0
    i_yaw_link = i_yaw0 - i_ring
    if i_yaw_link < 0.0:
        raise ValueError(
            f"yaw_inertia0_kgm2 {i_yaw0} < pitch_inertia0_kgm2 / 2 = {i_ring}: no rigid body has "
            "this yaw inertia (the pitch structure's own share is at least I_φ0 / 2)"
        )
    efforts = joint_effort_limits(p)
    yaw, pitch, linear = JOINT_NAMES
    base, yaw_link, pitch_link, linear_link, sensor = LINKS

    robot = ET.Element("robot", name=ROBOT_NAME)
    robot.append(
        ET.Comment(
            " Generated by bam_description.urdf from the device description's masses "
            "(config/device.yaml) and the simulator's plant parameters (config/sim.yaml); "
            "do not edit. "
        )
    )
    link = ET.SubElement(robot, "link", name=base)
    _cylinder(link, _BASE_RADIUS, _BASE_HEIGHT, f"0 0 {_num(-_BASE_HEIGHT)}", "0 0 0")

    _joint(robot, yaw, "revolute", base, yaw_link, "0 0 1", (p.q_min[0], p.q_max[0], efforts[0]))
    link = ET.SubElement(robot, "link", name=yaw_link)
    _inertial(
        link,
        0.0,
        0.5 * i_yaw_link,
        0.5 * i_yaw_link,
        i_yaw_link,
        "yaw_inertia0_kgm2 - pitch_inertia0_kgm2/2 about z (flat disc); mass on the axes",
    )

    _joint(
        robot,
        pitch,
        "revolute",
        yaw_link,
        pitch_link,
        "0 -1 0",
        (p.q_min[1], p.q_max[1], efforts[1]),
    )
    link = ET.SubElement(robot, "link", name=pitch_link)
    _inertial(
        link,
        0.0,
        i_ring,
        i_pitch0,
        i_ring,
        "pitch_inertia0_kgm2 about the pitch axis (-y), half of it about x and z (flat ring)",
    )
    _cylinder(link, _PITCH_RADIUS, _PITCH_WIDTH, "0 0 0", f"{_num(math.pi / 2)} 0 0")

    _joint(
        robot,
        linear,
        "prismatic",
        pitch_link,
        linear_link,
        "1 0 0",
        (p.q_min[2], p.q_max[2], efforts[2]),
    )
    link = ET.SubElement(robot, "link", name=linear_link)
    _inertial(
        link,
        d.moving_mass_kg,
        0.0,
        0.0,
        0.0,
        "moving_mass_kg (device.yaml) as a point mass at the grip; linear_mass_kg - "
        f"moving_mass_kg = {_num(d.linear_mass_kg - d.moving_mass_kg)} kg (reflected drive "
        "inertia) is outside the URDF",
    )
    rod = p.q_max[2]
    _cylinder(link, _ROD_RADIUS, rod, f"{_num(-rod / 2)} 0 0", f"0 {_num(math.pi / 2)} 0")

    _joint(robot, "ft_sensor", "fixed", linear_link, sensor)
    link = ET.SubElement(robot, "link", name=sensor)
    _cylinder(link, _SENSOR_RADIUS, _SENSOR_LENGTH, "0 0 0", f"0 {_num(math.pi / 2)} 0")

    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def robot_description(
    sim_config: str | Path | None = None, device_config: str | Path | None = None
) -> str:
    """The URDF of the BAM: the masses of the device description ``device_config``, the rest as
    the simulator at ``sim_config`` sees it (defaults: ``device.yaml`` and ``sim.yaml`` of the
    bam config folder, :func:`bam_msgs_py.config.config_file`): the ``robot_description``
    parameter of robot_state_publisher. Raises SettingsError for an invalid config, ValueError
    (:func:`build_urdf`) for inertias no rigid body has."""
    device = None if device_config is None else load_device(device_config)
    return build_urdf(load_sim_params(sim_config).plant, device)


def _ament_share() -> Path | None:
    """``share/bam_description`` of the ament-indexed install, or None (module of config.py's
    lookup: not installed there, or no ``AMENT_PREFIX_PATH``)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(PACKAGE))
    except (PackageNotFoundError, OSError, ValueError):
        return None


def rviz_config() -> Path:
    """Path of ``bam.rviz``: ``share/bam_description/rviz/bam.rviz`` of the ament-indexed install
    (a sourced colcon workspace), else the source tree's ``src/bam_description/rviz/`` (editable
    installs). Raises FileNotFoundError if neither exists."""
    candidates = []
    share = _ament_share()
    if share is not None:
        candidates.append(share / "rviz" / "bam.rviz")
    candidates.append(Path(__file__).resolve().parents[1] / "rviz" / "bam.rviz")
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f"bam.rviz not found (looked in {', '.join(map(str, candidates))})")


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run bam_description urdf [--sim-config FILE]``: print the URDF on stdout."""
    parser = argparse.ArgumentParser(
        prog="urdf",
        description="Print the BAM's URDF, generated from the device description and "
        "the simulator's config.",
    )
    parser.add_argument(
        "--sim-config",
        metavar="FILE",
        help="sim.yaml to take inertias and limits from (default: the bam config folder's)",
    )
    parser.add_argument(
        "--device-config",
        metavar="FILE",
        help="device.yaml to take the masses from (default: the bam config folder's)",
    )
    args = parser.parse_args(argv)
    try:
        text = robot_description(args.sim_config, args.device_config)
    except (OSError, ValueError) as exc:  # SettingsError is a ValueError
        print(f"urdf: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
