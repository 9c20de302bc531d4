"""The validated start-up configuration of the CAN devices (no ROS import): what
:func:`bam_driver.can.startup.run_startup` will do, checked when the backend is built.

- :class:`MotorStartupConfig` (``devices.motor``): node ids, ``sdo_timeout_s`` (s), the
  ``rated_torque_use`` (``check`` / ``scale``) and its tolerance, and the ``startup_sdo`` list as
  :class:`SdoStep` entries (CiA 301 object, type, access read / write / check, the value: an
  integer, or one of :data:`DERIVED_VALUES` computed from the map's rate and heartbeats), with
  the SDO request/response and NMT frames it needs;
- :class:`AtiStartupConfig` (``devices.ati``, ``calibration_source: sensor``): the READ_MATRIX /
  READ_COUNTSPERU (and optional serial / firmware) frames and their codecs, ``read_timeout_s``
  (s).

A wrong entry or a missing or mismatched frame raises :class:`CanMapError` naming it (the
start-up sequence itself: :mod:`bam_driver.can.startup`).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from bam_driver.can import sdo
from bam_driver.can.ati import (
    OP_READ_COUNTSPERU,
    OP_READ_FIRMWARE,
    OP_READ_MATRIX,
    OP_READ_SERIAL,
    AtiConfig,
)
from bam_driver.can.codec import FrameCodec
from bam_driver.can.frame_map import CanMap, CanMapError, FrameSpec

__all__ = ["DERIVED_VALUES", "AtiStartupConfig", "MotorStartupConfig", "SdoStep"]

DERIVED_VALUES = ("cycle_period_us", "consumer_heartbeat", "producer_heartbeat_ms")
"""Symbolic ``value`` of a ``startup_sdo`` entry, computed from the map (module docstring)."""


@dataclass(frozen=True)
class SdoStep:
    """One ``startup_sdo`` entry: object ``index``:``subindex`` of CiA 301 type ``type``;
    ``access`` read / write / check; ``value`` (resolved integer; write and check); ``why`` (a
    failed check's meaning); ``use`` ("rated_torque" or ""); ``verify`` (write: read back)."""

    name: str
    index: int
    subindex: int
    type: str
    access: str
    value: int | None = None
    why: str = ""
    use: str = ""
    verify: bool = False

    @property
    def where(self) -> str:
        return f"{self.name} 0x{self.index:04X}:{self.subindex:02X}"


_STEP_KEYS = {"name", "index", "subindex", "type", "access", "value", "why", "use", "verify"}


def _check_frame(
    cmap: CanMap, name: str, fid: int, direction: str, length: int, what: str
) -> FrameSpec:
    try:
        spec = cmap.frame(name)
    except KeyError:
        raise CanMapError(
            f"{what} needs frame '{name}' (id 0x{fid:03X}, {direction}, "
            f"{length} bytes, startup: true)"
        ) from None
    if (spec.id, spec.direction, spec.length) != (fid, direction, length) or not spec.startup:
        raise CanMapError(
            f"frame '{name}': must be id 0x{fid:03X}, {direction}, {length} bytes, "
            f"startup: true (got 0x{spec.id:03X}, {spec.direction}, "
            f"{spec.length} bytes, startup: {spec.startup})"
        )
    return spec


class MotorStartupConfig:
    """``devices.motor`` start-up settings and the validated ``startup_sdo`` list."""

    def __init__(self, cmap: CanMap) -> None:
        d = cmap.devices.get("motor", {})
        where = "devices.motor"
        try:
            self.node_id = int(d["node_id"])
            host = int(d["host_node_id"])
            hb_timeout = int(d["heartbeat_timeout_cycles"])
            self.timeout_s = float(d.get("sdo_timeout_s", 0.5))
            self.rated_torque_use = str(d.get("rated_torque_use", "check"))
            self.rated_torque_tolerance = float(d.get("rated_torque_tolerance", 1e-3))
        except (KeyError, TypeError, ValueError) as exc:
            raise CanMapError(f"{where}: {exc!r}") from None
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise CanMapError(f"{where}.sdo_timeout_s: must be > 0 s")
        if self.rated_torque_use not in ("check", "scale"):
            raise CanMapError(
                f"{where}.rated_torque_use: check or scale, got {self.rated_torque_use!r}"
            )
        if not 0 <= self.rated_torque_tolerance < 1:
            raise CanMapError(f"{where}.rated_torque_tolerance: must be in [0, 1)")
        ms_per_cycle = 1000.0 / cmap.rate_hz
        try:
            hb_period = cmap.frame("motor_heartbeat").period_cycles
        except KeyError:
            hb_period = 0
        derived = {
            "cycle_period_us": 1e6 / cmap.rate_hz,
            "consumer_heartbeat": None,  # filled below (needs an integral ms)
            "producer_heartbeat_ms": hb_period * ms_per_cycle,
        }
        consumer_ms = hb_timeout * ms_per_cycle
        if abs(consumer_ms - round(consumer_ms)) < 1e-9 and 1 <= round(consumer_ms) <= 0xFFFF:
            derived["consumer_heartbeat"] = (host << 16) | round(consumer_ms)
        raw = d.get("startup_sdo", [])
        if not isinstance(raw, list):
            raise CanMapError(f"{where}.startup_sdo: expected a list of entries")
        self.steps: list[SdoStep] = [self._step(e, i, derived) for i, e in enumerate(raw)]
        rated = [s for s in self.steps if s.use == "rated_torque"]
        if len(rated) > 1:
            raise CanMapError(f"{where}.startup_sdo: use: rated_torque on more than one entry")
        if self.rated_torque_use == "scale" and not rated:
            raise CanMapError(
                f"{where}.rated_torque_use: scale needs a startup_sdo entry with "
                f"use: rated_torque (0x6076)"
            )
        self.request = self.response = None
        if self.steps:
            n = self.node_id
            self.request = _check_frame(
                cmap, "motor_sdo_request", 0x600 + n, "tx", 8, f"{where}.startup_sdo"
            )
            self.response = _check_frame(
                cmap, "motor_sdo_response", 0x580 + n, "rx", 8, f"{where}.startup_sdo"
            )
        self.nmt_id = cmap.frame("nmt").id
        self.nmt_channel = cmap.frame("nmt").channel

    @staticmethod
    def _step(e: Any, i: int, derived: Mapping[str, float | int | None]) -> SdoStep:
        where = f"devices.motor.startup_sdo[{i}]"
        if not isinstance(e, Mapping):
            raise CanMapError(f"{where}: an entry must be a mapping, got {e!r}")
        if isinstance(e.get("name"), str) and e["name"]:
            where = f"{where} ({e['name']})"
        unknown = set(e) - _STEP_KEYS
        if unknown:
            raise CanMapError(
                f"{where}: unknown key(s) {sorted(unknown)} (known: {sorted(_STEP_KEYS)})"
            )
        name = e.get("name")
        if not isinstance(name, str) or not name:
            raise CanMapError(f"{where}: entry needs a name")
        index, sub = e.get("index"), e.get("subindex", 0)
        if isinstance(index, bool) or not isinstance(index, int) or not 0x1000 <= index <= 0xFFFF:
            raise CanMapError(f"{where}.index: an object index 0x1000..0xFFFF, got {index!r}")
        if isinstance(sub, bool) or not isinstance(sub, int) or not 0 <= sub <= 0xFF:
            raise CanMapError(f"{where}.subindex: 0..255, got {sub!r}")
        typ = e.get("type")
        if typ not in sdo.SDO_TYPES:
            raise CanMapError(
                f"{where}.type: one of {sorted(sdo.SDO_TYPES)} (expedited SDO), got {typ!r}"
            )
        access = e.get("access")
        if access not in ("read", "write", "check"):
            raise CanMapError(f"{where}.access: read, write or check, got {access!r}")
        use = e.get("use", "")
        if use not in ("", "rated_torque"):
            raise CanMapError(f"{where}.use: only rated_torque, got {use!r}")
        if use and access != "read":
            raise CanMapError(f"{where}: use: rated_torque needs access: read")
        verify = e.get("verify", False)
        if not isinstance(verify, bool):
            raise CanMapError(f"{where}.verify: expected true/false")
        why = e.get("why", "")
        if not isinstance(why, str):
            raise CanMapError(f"{where}.why: expected a text")
        value = e.get("value")
        if access == "read":
            if value is not None:
                raise CanMapError(f"{where}: access read takes no value")
        else:
            if value is None:
                raise CanMapError(f"{where}: access {access} needs a value")
            if isinstance(value, str):
                if value not in derived:
                    raise CanMapError(
                        f"{where}.value: an integer or one of {list(DERIVED_VALUES)}, got {value!r}"
                    )
                v = derived[value]
                if v is None or abs(v - round(v)) > 1e-9:
                    raise CanMapError(
                        f"{where}.value: {value} is not a whole number of its "
                        f"unit at this rate_hz / heartbeat ({v!r})"
                    )
                value = round(v)
            elif isinstance(value, bool) or not isinstance(value, int):
                raise CanMapError(f"{where}.value: expected an integer, got {value!r}")
            try:
                sdo.pack_value(value, typ)
            except struct.error:
                raise CanMapError(f"{where}.value: {value} does not fit {typ}") from None
        return SdoStep(name, index, sub, typ, access, value, why, use, verify)


class AtiStartupConfig:
    """The ATI start-up reads: which frames, their codecs, the timeout."""

    def __init__(self, cmap: CanMap, cfg: AtiConfig | None = None) -> None:
        self.cfg = cfg or AtiConfig(cmap.devices.get("ati", {}))
        d = cmap.devices.get("ati", {})
        try:
            self.timeout_s = float(d.get("read_timeout_s", 0.5))
        except (TypeError, ValueError) as exc:
            raise CanMapError(f"devices.ati.read_timeout_s: {exc!r}") from None
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise CanMapError("devices.ati.read_timeout_s: must be > 0 s")
        self.enabled = self.cfg.calibration_source == "sensor"
        base = self.cfg.base_id << 4
        what = "devices.ati.calibration_source: sensor"
        self.codec: dict[str, FrameCodec] = {}
        self.optional: list[tuple[str, str]] = []
        if not self.enabled:
            return
        need = [
            ("ati_read_matrix", OP_READ_MATRIX, "tx", 1),
            ("ati_matrix_reply0", OP_READ_MATRIX, "rx", 8),
            ("ati_matrix_reply1", OP_READ_MATRIX + 1, "rx", 8),
            ("ati_matrix_reply2", OP_READ_MATRIX + 2, "rx", 8),
            ("ati_read_countsperu", OP_READ_COUNTSPERU, "tx", 0),
            ("ati_countsperu_reply", OP_READ_COUNTSPERU, "rx", 8),
        ]
        for name, op, direction, length in need:
            spec = _check_frame(cmap, name, base | op, direction, length, what)
            self.codec[name] = FrameCodec(spec)
        for req, rep, op, length in (
            ("ati_read_serial", "ati_serial_reply", OP_READ_SERIAL, 8),
            ("ati_read_firmware", "ati_firmware_reply", OP_READ_FIRMWARE, 4),
        ):
            if req in cmap.frames or rep in cmap.frames:
                self.codec[req] = FrameCodec(_check_frame(cmap, req, base | op, "tx", 0, what))
                self.codec[rep] = FrameCodec(_check_frame(cmap, rep, base | op, "rx", length, what))
                self.optional.append((req, rep))
        self.channel = self.codec["ati_read_matrix"].spec.channel
