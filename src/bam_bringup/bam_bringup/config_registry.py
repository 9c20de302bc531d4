"""Which spec makes which section of which config file, and what each node declares (no ROS).

Every settings dataclass is the one spec of its fields (:mod:`bam_msgs_py.param_spec`: name,
type, default, unit, range, read-only, description). :data:`FILES` says which spec makes which
section of which file of ``config/``; the linter (:mod:`bam_bringup.config_lint`) checks the
files against it and the renderer (:mod:`bam_bringup.config_render`) writes docs/CONFIG.md from
it. :data:`NODE_PARAMETERS` lists the settings each node declares as ROS parameters.

Each value has one source. A spec field whose default is read from another file is named in its
section's :attr:`Section.elsewhere` and is not restated in the section's own file: the device's
values of the controller and the driver (the device description, ``config/device.yaml``,
:mod:`bam_msgs_py.device`) and the driver's guard (its own file, ``config/guard.yaml``,
:mod:`bam_driver.passivity_guard`). Two copies are kept on purpose and are not the same value:
the simulated plant's truth (``sim.yaml`` ``plant``) and the guard's independent copy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from bam_bringup.task_settings import TaskSettings
from bam_control.params import ControllerParams
from bam_driver.can.faults import CanFaultLimits
from bam_driver.driver_params import DriverParams
from bam_driver.node_settings import DriverNodeSettings
from bam_driver.passivity_guard import GUARD_FILE, GuardParams
from bam_msgs_py.device import DEVICE_FILE
from bam_msgs_py.param_spec import FieldSpec, field_specs
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
from bam_virtual_env.params import (
    CoulombParams,
    FreeParams,
    VeNodeSettings,
    ViscousParams,
    WallParams,
)

__all__ = ["FILES", "NODE_PARAMETERS", "ConfigFile", "Section", "spec_names"]


@dataclass(frozen=True)
class Section:
    """One mapping of a config file whose keys are the fields of ``specs`` (less those whose
    default comes from another file: :attr:`elsewhere`)."""

    key: str
    """Top-level key of the section: a node name (ROS params file) or e.g. ``plant``."""
    specs: tuple[type, ...]
    """Settings dataclasses whose (nested, dotted) fields together are the section's keys."""
    ros: bool = True
    """A ROS 2 params file section: the keys are under ``<key>: ros__parameters:``."""
    elsewhere: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    """Fields whose default another file holds, not restated in this one: ``{key: "file:key"}``
    (a device description value, checked equal to the spec default), or ``{"prefix.": "file"}``
    for every field under ``prefix.`` (a file of its own, with its own section in :data:`FILES`)."""

    def fields(self) -> list[FieldSpec]:
        """Every field of the section, in declaration order (names relative to the section)."""
        return [f for cls in self.specs for f in field_specs(cls)]

    def source_of(self, name: str) -> str | None:
        """The other file that holds field ``name``'s default (``file:key`` or ``file``), or
        None when this section's own file states it."""
        if name in self.elsewhere:
            return self.elsewhere[name]
        for prefix, where in self.elsewhere.items():
            if prefix.endswith(".") and name.startswith(prefix):
                return where
        return None


@dataclass(frozen=True)
class ConfigFile:
    """One file of ``config/``, its spec'd sections, and whether other keys are listed from
    the file's comments."""

    name: str
    what: str
    sections: tuple[Section, ...]
    others_from_comments: bool = False


def spec_names(*classes: type) -> str:
    """``module.Class`` of each class, joined with `` + `` (Markdown code)."""
    return " + ".join(f"`{c.__module__}.{c.__qualname__}`" for c in classes)


def _device(*pairs: tuple[str, str]) -> Mapping[str, str]:
    return MappingProxyType({key: f"{DEVICE_FILE}:{device_key}" for key, device_key in pairs})


CONTROLLER_FROM_DEVICE = _device(
    ("fc_hat_n", "fc_hat_n"),
    ("b_hat_nspm", "b_hat_nspm"),
    ("alpha_spm", "alpha_spm"),
    ("sigma2_n2", "sigma2_n2"),
    ("mass_kg", "linear_mass_kg"),
    ("schedule_mass_kg", "moving_mass_kg"),
    ("kb_yaw", "kb_yaw"),
    ("kb_pitch", "kb_pitch"),
    ("kb_linear_m", "kb_linear_m"),
    ("km_m", "km_m"),
    ("motor_torque_limit_nm", "motor_torque_limit_nm"),
    ("brake_torque_limit_nm", "brake_torque_limit_nm"),
)
"""The controller's parameters whose defaults are the device description's values."""

DRIVER_ELSEWHERE = MappingProxyType({"guard.": GUARD_FILE})
"""The driver's parameters whose defaults another file holds: its passivity guard's (the
guard's own file). Its command limits (``motor_torque_limit_nm``, ``brake_max_torque_nm``) are
its own, a check independent of the controller's clamps like the guard."""

FILES: tuple[ConfigFile, ...] = (
    ConfigFile(
        DEVICE_FILE,
        "the device description (`bam_msgs_py.device.DeviceDescription`, plain YAML): what the "
        "lab knows of its BAM, the one source of these values. The controller's defaults "
        "(marked `device.yaml` below), identification, the batch "
        "tools and the URDF's masses read it; `bam identify --write` writes the Table I "
        "estimates into it. The simulated plant's truth (`sim.yaml` `plant`) and the passivity "
        "guard's copy (`guard.yaml`) are kept apart on purpose, even where equal",
        (),
        others_from_comments=True,
    ),
    ConfigFile(
        "controller.yaml",
        "ROS 2 params file of the controller node (the device's values are not restated: "
        "their defaults are `device.yaml`'s)",
        (Section("bam_controller", (ControllerParams,), elsewhere=CONTROLLER_FROM_DEVICE),),
    ),
    ConfigFile(
        "driver.yaml",
        "ROS 2 params file of the driver node: DriverCore's settings and "
        "the node's own, all read-only (fixed at start-up); `guard.*` default to `guard.yaml`",
        (Section("bam_driver", (DriverParams, DriverNodeSettings), elsewhere=DRIVER_ELSEWHERE),),
    ),
    ConfigFile(
        GUARD_FILE,
        "the driver's passivity guard's own copy of what it knows about the linear axis (plain "
        "YAML, read once at the driver's start; the read-only driver parameters `guard.*` "
        "override it). Independent on purpose: never read from the controller nor from "
        "`device.yaml`, so a wrong estimate cannot weaken the guard",
        (Section("guard", (GuardParams,), ros=False),),
    ),
    ConfigFile(
        "ve.yaml",
        "ROS 2 params file, one section per VE node `bam_ve_<kind>`",
        (
            Section("bam_ve_viscous", (VeNodeSettings, ViscousParams)),
            Section("bam_ve_coulomb", (VeNodeSettings, CoulombParams)),
            Section("bam_ve_wall", (VeNodeSettings, WallParams)),
            Section("bam_ve_free", (VeNodeSettings, FreeParams)),
        ),
    ),
    ConfigFile(
        "task.yaml",
        "ROS 2 params file of the task node (its trajectory parameters "
        "default to `sim.yaml` `trajectory`, below)",
        (Section("bam_task", (TaskSettings,)),),
    ),
    ConfigFile(
        "sim.yaml",
        "the simulated BAM, its operator and the batch protocols (plain YAML, "
        "`bam_sim.params.load_sim_params`); `plant` is the simulator's truth, not the lab's "
        "estimates (`device.yaml`)",
        (
            Section("plant", (PlantParams,), ros=False),
            Section("operator", (OperatorParams,), ros=False),
            Section("trajectory", (TrajectoryParams,), ros=False),
        ),
        others_from_comments=True,
    ),
    ConfigFile(
        "can_map.yaml",
        "the CAN frame map of the real device "
        "(`bam_driver.can.frame_map`); its `faults` section is the CAN backend's spec",
        (Section("faults", (CanFaultLimits,), ros=False),),
        others_from_comments=True,
    ),
)
"""Every config file, and which spec makes which of its sections."""

NODE_PARAMETERS: dict[str, tuple[type, ...]] = {
    "bam_driver": (DriverNodeSettings, DriverParams),
    "bam_controller": (ControllerParams,),
    "bam_ve_viscous": (VeNodeSettings, ViscousParams),
    "bam_ve_coulomb": (VeNodeSettings, CoulombParams),
    "bam_ve_wall": (VeNodeSettings, WallParams),
    "bam_ve_free": (VeNodeSettings, FreeParams),
    "bam_task": (TaskSettings, TrajectoryParams),
}
"""The settings each node declares as ROS parameters (in this order)."""
