"""The driver's settings: ``DriverParams`` (``config/driver.yaml``, node ``bam_driver``; no ROS).

The settings of :class:`bam_driver.driver_core.DriverCore`, shared by the driver node and the
batch simulation: the control rate, the command watchdog and validation limits, the safe
command, the F/T tare, the velocity estimate's window and the passivity guard
(:mod:`bam_driver.passivity_guard`). Why the safe command is 0 N·m by default:
:mod:`bam_driver.driver_core`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_driver.passivity_guard import GuardParams
from bam_msgs_py.param_spec import check_fields, nested, spec

__all__ = ["DriverParams", "load_driver_params"]

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class DriverParams:
    """Driver settings (``config/driver.yaml``, node ``bam_driver``, ``ros__parameters``).

    Each field is its spec (:func:`bam_msgs_py.param_spec.spec`); every default equals that file
    (a test checks it). All are fixed at start-up: DriverCore caches them, so the driver node
    declares them read-only."""

    rate_hz: float = spec(
        1000.0,
        "control/sampling rate; advance() gets dt = 1 / rate_hz (paper 4.1: 1 kHz)",
        unit="Hz",
        range=(1.0, 10000.0),
        read_only=True,
    )
    command_timeout_s: float = spec(
        0.02,
        "a command older than this is stale: the safe command is applied",
        unit="s",
        range=(0.0, 10.0),
        lo_open=True,
        read_only=True,
    )
    command_stamp_tolerance_s: float = spec(
        0.02,
        "a command stamped this much after the newest published sample is from the future and "
        "rejected (the command-stamp gate, DriverCore.admit_command)",
        unit="s",
        range=(0.0, 10.0),
        read_only=True,
    )
    safe_brake_torque_nm: Vec3 = spec(
        (0.0, 0.0, 0.0),
        "brake torques of the safe command at the shafts (yaw, pitch, linear); "
        "0 = a free passive device (module docstring explains the choice)",
        unit="N·m",
        range=(0.0, 100.0),
        read_only=True,
        constraints="each <= brake_max_torque_nm",
    )
    motor_torque_limit_nm: float = spec(
        0.13,
        "|motor| above this is a rejected command (the plant's/controller's clamp)",
        unit="N·m",
        range=(0.0, 10.0),
        lo_open=True,
        read_only=True,
    )
    brake_max_torque_nm: float = spec(
        1.7,
        "a brake command above this is a rejected command (B15 saturation)",
        unit="N·m",
        range=(0.0, 100.0),
        lo_open=True,
        read_only=True,
    )
    tare_samples: int = spec(
        500,
        "samples averaged for the F/T bias (0.5 s at 1 kHz)",
        range=(1, 1_000_000),
        read_only=True,
    )
    tare_max_speed: Vec3 = spec(
        (0.02, 0.02, 0.01),
        "tare is refused while any |joint speed| exceeds this",
        unit="rad/s, rad/s, m/s",
        range=(0.0, 10.0),
        read_only=True,
    )
    velocity_window: int = spec(
        15,
        "samples in the least-squares slope of the velocity estimator (see VelocityEstimator)",
        range=(2, 1000),
        read_only=True,
    )
    guard: GuardParams = nested(
        GuardParams,
        "the motor's passivity guard and energy tank (bam_driver.passivity_guard)",
        read_only=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if any(b > self.brake_max_torque_nm for b in self.safe_brake_torque_nm):
            raise ValueError("safe_brake_torque_nm: must not exceed brake_max_torque_nm")

    @property
    def dt_s(self) -> float:
        """Control period (s)."""
        return 1.0 / self.rate_hz

    @property
    def safe_command(self) -> FloatArray:
        """(4,) safe actuator command: brakes at ``safe_brake_torque_nm``, motor 0 (N·m)."""
        return np.array([*self.safe_brake_torque_nm, 0.0])


def load_driver_params(
    source: str | Path | Mapping[str, Any] | None = None, node_name: str = "bam_driver"
) -> DriverParams:
    """DriverParams from a ROS 2 params file (default ``config/driver.yaml``) or a flat mapping
    (the ``ros__parameters`` content). The driver node's own keys in the same section
    (:class:`bam_driver.node_settings.DriverNodeSettings`) are validated and left out; any other
    key raises :class:`SettingsError`."""
    from bam_driver.node_settings import load_driver_config

    return load_driver_config(source, node_name)[0]
