"""The device description: what the lab knows of its BAM, read from ``config/device.yaml``.

One source for the values several parts of the stack need about the *real* device (no ROS
import): the identified friction estimates of model (1) (Table I: F̂c, B̂, α, σ²), the masses,
the gearings of (9) and the actuators' torque capacities. The controller's defaults
(:class:`bam_control.params.ControllerParams`), identification and the batch tools (``bam
identify``, ``bam analyze``) and the URDF's masses (``bam_description``) take them from here;
``bam identify --write`` writes newly identified estimates into the file.

Two copies are kept apart on purpose and never read from here:

- the simulated plant's *true* parameters (``config/sim.yaml`` ``plant``, :mod:`bam_sim.params`):
  what the simulator is, not what the lab estimated; equal today by design, and a wrong estimate
  must stay testable against a right plant;
- the driver's passivity guard (``config/guard.yaml``, :mod:`bam_driver.passivity_guard`): an
  independent safety layer that a wrong estimate here must not weaken.

The file is plain YAML, one key per field of :class:`DeviceDescription`, each with its unit and
source in its comment (docs/CONFIG.md lists them). :func:`device_description` reads the one found
by :func:`bam_msgs_py.config.config_file` (``$BAM_CONFIG_DIR``, the colcon install's
``share/bam_msgs_py/config``, the source tree) once per process.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from pathlib import Path

from bam_msgs_py.config import config_file
from bam_msgs_py.param_spec import SpecError
from bam_msgs_py.settings import SettingsError, load_yaml

__all__ = ["DEVICE_FILE", "DeviceDescription", "device_description", "load_device"]

DEVICE_FILE = "device.yaml"
"""Name of the device description in the config folder."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class DeviceDescription:
    """The lab's description of its BAM (``config/device.yaml``; fields are its keys). Joint
    vectors are (yaw, pitch, linear). Construction checks every value: finite, > 0 (≥ 0 for B̂
    and σ²), three brake clamps; ints become floats and a list a tuple."""

    fc_hat_n: float
    """Coulomb estimate F̂c of (1), Table I (N)."""
    b_hat_nspm: float
    """Viscous estimate B̂ of (1), Table I (N·s/m)."""
    alpha_spm: float
    """Sigmoid slope α of (1), Table I (s/m)."""
    sigma2_n2: float
    """Residual variance σ² of F_tot − F̂_tot, (4) and (6), Table I (N²)."""
    linear_mass_kg: float
    """Effective mass m of the linear joint + end effector, Sec. 2.2 and (8) (kg)."""
    moving_mass_kg: float
    """Point mass at the grip whose m r² grows the revolute inertia (parallel axis, Sec. 5; kg)."""
    kb_yaw: float
    """Kb yaw of (9): brake N·m per joint N·m (cable drive 120:1)."""
    kb_pitch: float
    """Kb pitch of (9): brake N·m per joint N·m (cable drive 120:1)."""
    kb_linear_m: float
    """Kb linear of (9.b): brake N·m per belt N, the pulley radius (m)."""
    km_m: float
    """Km of (9.a): motor N·m per N along r, pulley radius / 4:1 gear (m)."""
    motor_torque_limit_nm: float
    """Motor torque clamp (N·m; Faulhaber 3257)."""
    brake_torque_limit_nm: Vec3
    """Brake torque clamps yaw, pitch, linear (N·m; Placid B15 ≈ 15 lb·in)."""

    def __post_init__(self) -> None:
        """Check and normalise every value (class docstring); SpecError names the field."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "brake_torque_limit_nm":
                if not isinstance(value, list | tuple) or len(value) != 3:
                    raise SpecError(
                        f.name, f"must be 3 torques (yaw, pitch, linear), got {value!r}"
                    )
                value = tuple(
                    _number(f"{f.name}[{i}]", v, zero_ok=False) for i, v in enumerate(value)
                )
            else:
                value = _number(f.name, value, zero_ok=f.name in _ZERO_OK)
            object.__setattr__(self, f.name, value)


_ZERO_OK = frozenset({"b_hat_nspm", "sigma2_n2"})
"""The values that may be 0 (every other one is > 0)."""


def _number(name: str, value: object, *, zero_ok: bool) -> float:
    """``value`` as a finite float > 0 (≥ 0 with ``zero_ok``); SpecError otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpecError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not zero_ok):
        raise SpecError(name, f"must be {'>=' if zero_ok else '>'} 0 and finite, got {value!r}")
    return v


def load_device(path: str | Path) -> DeviceDescription:
    """The device description in ``path``: every key of :class:`DeviceDescription`, no other.

    Raises :class:`SettingsError` naming the file and the key for a missing or unknown key or a
    value its spec refuses."""
    document = load_yaml(path)
    names = [f.name for f in dataclasses.fields(DeviceDescription)]
    unknown = sorted(set(document) - set(names))
    missing = [n for n in names if n not in document]
    if unknown or missing:
        parts = [f"unknown key(s) {', '.join(unknown)}"] if unknown else []
        parts += [f"missing key(s) {', '.join(missing)}"] if missing else []
        raise SettingsError(f"{path}: " + "; ".join(parts))
    try:
        return DeviceDescription(**document)
    except SpecError as exc:
        raise SettingsError(f"{path}: {exc}") from exc


@functools.cache
def device_description() -> DeviceDescription:
    """The device description of the config folder (:func:`bam_msgs_py.config.config_file`),
    read once per process."""
    return load_device(config_file(DEVICE_FILE))
