"""The driver node's own settings and the loader of ``config/driver.yaml`` (no ROS import).

The ``bam_driver`` section of ``config/driver.yaml`` holds two specs side by side: the
:class:`~bam_driver.driver_core.DriverParams` of DriverCore (shared with the batch simulation)
and the node-level :class:`DriverNodeSettings` below (backend, CAN channels, lockstep, ...).
Every field of both appears in the file with its default (a test checks key by key). All are
structural, fixed at start-up: the node declares them read-only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

from bam_driver.brake_lut import BrakeLutParams
from bam_driver.driver_params import DriverParams
from bam_msgs_py.names import NodeNames
from bam_msgs_py.param_spec import check_fields, nested, spec
from bam_msgs_py.settings import SettingsError, build, load_yaml, ros_parameters

__all__ = [
    "DriverNodeSettings",
    "describe",
    "driver_defaults",
    "load_driver_config",
    "split_driver_section",
]


@dataclass(frozen=True)
class DriverNodeSettings:
    """Node-level settings of the driver (structural: fixed at start-up, read-only)."""

    backend: Literal["sim", "can"] = spec(
        "sim",
        "hardware backend: sim (simulated BAM) or can (the real device, or sim_firmware, "
        "over python-can)",
        read_only=True,
    )
    can_map: str = spec("", "can: frame map path ('' = config/can_map.yaml)", read_only=True)
    can_interface: str = spec(
        "",
        "can: python-can interface of every channel, e.g. socketcan or remote ('' = the map's)",
        read_only=True,
    )
    can_channel_main: str = spec(
        "",
        "can: channel of the main bus, e.g. can0 or ws://127.0.0.1:P/ ('' = the map's)",
        read_only=True,
    )
    can_channel_ft: str = spec(
        "", "can: channel of the F/T bus, e.g. can1 ('' = the map's)", read_only=True
    )
    can_stall_cycles: int = spec(
        0,
        "can: host-loop stall fault after this many periods (0 = the map's faults.stall_cycles)",
        unit="cycles",
        range=(0, 1_000_000_000),
        read_only=True,
    )
    can_reply_timeout_s: float = spec(
        2.0,
        "can + lockstep: longest wait for a cycle's encoder "
        "frame and ATI replies (sim_firmware --sync-clocked); a "
        "timeout is counted",
        unit="s",
        range=(0.001, 60.0),
        read_only=True,
    )
    can_ft_bias_free: bool = spec(
        False,
        "can: the F/T readings carry no bias (sim_firmware's simulated sensor), so they count as "
        "tared: the passivity guard lends its static-friction assist without a ~/tare (never on "
        "the real device: its ATI must be tared)",
        read_only=True,
    )
    sim_config: str = spec(
        "", "sim.yaml path for the sim backend ('' = config/sim.yaml)", read_only=True
    )
    seed: int = spec(0, "simulation seed (numpy default_rng)", range=(0, 2**32 - 1), read_only=True)
    operator_enabled: bool = spec(
        True, "sim: the operator model pushes the grip (false: device at rest)", read_only=True
    )
    lockstep: bool = spec(
        False,
        "simulated time on /clock, each step waits for the answer "
        "(sim, or can against sim_firmware --sync-clocked)",
        read_only=True,
    )
    lockstep_timeout_s: float = spec(
        0.5,
        "lockstep: longest wait for the command answering a sample",
        unit="s",
        range=(0.001, 60.0),
        read_only=True,
    )
    lockstep_max_speed: float = spec(
        0.0,
        "lockstep: at most this many times real time (0 = as "
        "fast as the graph answers); a recorder in another process "
        "keeps up more easily",
        unit="× real time",
        range=(0.0, 1000.0),
        read_only=True,
    )
    lockstep_startup_timeout_s: float = spec(
        60.0,
        "lockstep: longest wait for the first answer (the graph coming up)",
        unit="s",
        range=(0.0, 3600.0),
        read_only=True,
    )
    lockstep_end_s: float = spec(
        0.0,
        "lockstep: the run's last sample is the first stamped at or after this device time; "
        "the driver then holds it (the device's time stands still) until stopped, so a run "
        "ends at the same sample whenever it is stopped (0 = no end)",
        unit="s (sim time)",
        range=(0.0, 1e6),
        read_only=True,
    )
    lockstep_wait_subscribers: int = spec(
        1,
        "lockstep: hold the first sample until this many "
        "/bam/joint_states subscriptions are matched (e.g. 2 = "
        "controller + a recorder)",
        range=(0, 100),
        read_only=True,
    )
    lockstep_wait_recorder: bool = spec(
        False,
        "lockstep: hold the first sample until a recorder says it has written it on every "
        "stream (/bam/recorder/progress), so a recording starts with the run's first sample; "
        "false: wait so only for a recorder already matched",
        read_only=True,
    )
    lockstep_recorder_window_s: float = spec(
        1.0,
        "lockstep: never run more than this far ahead of a recorder's written samples "
        "(/bam/recorder/progress; inside the streams' 5 s repair history, so a lockstep "
        "recording loses no sample); 0 = never wait for a recorder",
        unit="s (sim time)",
        range=(0.0, 4.0),
        read_only=True,
    )
    lockstep_recorder_stall_s: float = spec(
        10.0,
        "lockstep: a recorder without progress for this long is no longer waited for "
        "(counted in the loop status as recorder_stalls)",
        unit="s",
        range=(0.1, 600.0),
        read_only=True,
    )
    actuator_state_decimation: int = spec(
        10,
        "publish /bam/actuator_state every this many cycles",
        unit="cycles",
        range=(1, 1000),
        read_only=True,
    )
    realtime_priority: int = spec(
        0,
        "SCHED_FIFO priority of the loop thread (0 = normal scheduling)",
        range=(0, 99),
        read_only=True,
    )
    autostart: bool = spec(
        True,
        "managed node: configure and activate by itself at start (ros2 run); false: wait in "
        "unconfigured for a lifecycle manager (the launch files set it false and configure and "
        "activate through launch events, launch argument autostart)",
        read_only=True,
    )
    expected_commander: str = spec(
        NodeNames.CONTROLLER,
        "the one node allowed to publish "
        "/bam/command (one commander: any other or a second "
        "publisher -> safe state)",
        read_only=True,
    )
    brake_lut: BrakeLutParams = nested(
        BrakeLutParams,
        "the brakes' torque -> coil current table every backend uses (bam_driver.brake_lut)",
        read_only=True,
    )

    def __post_init__(self) -> None:
        check_fields(self)


def split_driver_section(section: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(DriverParams keys, DriverNodeSettings keys) of one ``bam_driver`` mapping; a key of
    neither raises :class:`SettingsError` naming both specs' fields."""
    core = {f.name for f in fields(DriverParams)}
    node = {f.name for f in fields(DriverNodeSettings)}
    unknown = [k for k in section if k not in core and k not in node]
    if unknown:
        raise SettingsError(f"unknown key '{unknown[0]}' (known: {', '.join(sorted(core | node))})")
    return (
        {k: v for k, v in section.items() if k in core},
        {k: v for k, v in section.items() if k in node},
    )


def load_driver_config(
    source: str | Path | Mapping[str, Any] | None = None, node_name: str = NodeNames.DRIVER
) -> tuple[DriverParams, DriverNodeSettings]:
    """Both specs from a ROS 2 params file (default ``config/driver.yaml``) or a flat mapping
    (the ``ros__parameters`` content). Unknown keys and refused values raise SettingsError, and so
    does a brake table whose largest torque is below ``brake_max_torque_nm`` (an accepted brake
    command beyond the table would saturate silently)."""
    if isinstance(source, Mapping):
        return _checked(*split_driver_section(source))
    if source is None:
        from bam_msgs_py.config import config_file

        source = config_file("driver.yaml")
    try:
        return _checked(*split_driver_section(ros_parameters(load_yaml(source), node_name)))
    except SettingsError as exc:
        raise SettingsError(f"{source}: {exc}") from exc


def _checked(
    core: Mapping[str, Any], node: Mapping[str, Any]
) -> tuple[DriverParams, DriverNodeSettings]:
    params, settings = build(DriverParams, core), build(DriverNodeSettings, node)
    top = settings.brake_lut.torque_nm[-1]
    if top < params.brake_max_torque_nm:
        raise SettingsError(
            f"brake_lut: its largest torque {top:g} N·m is below brake_max_torque_nm "
            f"{params.brake_max_torque_nm:g} N·m"
        )
    return params, settings


def driver_defaults() -> tuple[DriverParams, DriverNodeSettings]:
    """Both specs' defaults as ``config/driver.yaml`` gives them (the same as the dataclasses'
    defaults, a test checks it); the dataclasses' if the file cannot be found or read."""
    try:
        return load_driver_config()
    except (FileNotFoundError, SettingsError):
        return DriverParams(), DriverNodeSettings()


def describe(settings: DriverNodeSettings, params: DriverParams) -> str:
    """The driver node's start-up line: backend, its source, and the timing mode."""
    s = settings
    mode = "lockstep (sim time on /clock)" if s.lockstep else f"real time {params.rate_hz:g} Hz"
    if s.backend == "can":
        return f"backend can, map {s.can_map or 'config/can_map.yaml'}, {mode}"
    return f"backend sim, seed {s.seed}, operator {'on' if s.operator_enabled else 'off'}, {mode}"
