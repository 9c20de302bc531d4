"""Start-up configuration of the CAN devices, before the first cyclic cycle (no ROS import).

:meth:`bam_driver.can.backend.CanBackend.start` runs :func:`run_startup` once:

1. **Faulhaber drive** (``devices.motor``). NMT "enter pre-operational" (0x80, CiA 301 §7.2.8.3.2.1)
   to the drive, then the ``startup_sdo`` list in order, each an expedited SDO transfer
   (CiA 301 §7.2.4.3, :mod:`bam_driver.can.sdo`) on ``motor_sdo_request`` (0x600 + node) /
   ``motor_sdo_response`` (0x580 + node): ``read`` (logged: 0x1000 device type, 0x1018 identity),
   ``write`` (0x6060 = 10 cyclic synchronous torque, 0x1006 cycle period, 0x1016:01 consumer
   heartbeat, 0x1017 producer heartbeat, 0x6007 abort connection option; ``verify: true`` reads
   it back), ``check`` (0x6061 must read 10: else the drive does not run CST). The entry with
   ``use: rated_torque`` (0x6076, mN·m) is checked against the map's per-mille scale
   (``rated_torque_use: check``: scale = 0x6076 / 10⁶ N·m per ‰ within
   ``rated_torque_tolerance``) or becomes that scale (``rated_torque_use: scale``).
2. **ATI Mini45** (``devices.ati``, ``calibration_source: sensor``; Net CAN OEM opcodes, id =
   (base_id << 4) | opcode): serial number (0x5) and firmware version (0xF) if the map has those
   frames (logged); READ_MATRIX (0x2) per row 0-5 (Fx Fy Fz Tx Ty Tz): request with the row
   number, three replies on opcodes 0x2/0x3/0x4 with two big-endian float32 each; READ_COUNTSPERU
   (0x7): counts per force and per torque (u32). The map's matrix and counts, if given, must agree
   within ``calibration_tolerance`` (relative to the row's largest entry / to the count), else a
   start-up error naming the row and entry; then the sensor's calibration is installed.

Every failure (SDO abort — with its code and CiA 301 meaning —, no answer within
``sdo_timeout_s`` / ``read_timeout_s``, a check or cross-check mismatch) raises
:class:`CanStartupError`; the backend latches it as a sticky ``startup`` fault, so no motor
output follows (safe frames only, ``read()`` raises) until a ``reset_faults()`` (the driver's
``~/reset``) has run the start-up again with success. Waiting: with an in-process firmware
(``on_advance``) every empty receive steps it by one period and the timeout counts those
periods; otherwise the wait is wall time (``bus.recv(timeout)``).

The entries of ``startup_sdo`` are validated when the backend is built
(:class:`MotorStartupConfig`, :class:`AtiStartupConfig`; :class:`CanMapError` names the entry).
"""

from __future__ import annotations

import logging
import math
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, TypeVar

import can
import numpy as np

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

__all__ = [
    "DERIVED_VALUES",
    "AtiStartupConfig",
    "CanStartupError",
    "MotorStartupConfig",
    "SdoStep",
    "StartupLink",
    "run_startup",
]

log = logging.getLogger("bam_driver.can.startup")
T = TypeVar("T")

NMT_ENTER_PRE_OPERATIONAL = 0x80
ATI_ROWS = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
DERIVED_VALUES = ("cycle_period_us", "consumer_heartbeat", "producer_heartbeat_ms")
"""Symbolic ``value`` of a ``startup_sdo`` entry, computed from the map (module docstring)."""


class CanStartupError(RuntimeError):
    """Start-up failed: ``device`` (motor / ati), ``abort_code`` (SDO abort, or None) and its
    CiA 301 ``meaning``; the message says what was being done."""

    def __init__(self, device: str, message: str, abort_code: int | None = None) -> None:
        self.device = device
        self.abort_code = abort_code
        self.meaning = sdo.abort_meaning(abort_code) if abort_code is not None else ""
        super().__init__(f"start-up of {device}: {message}")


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


# --------------------------------------------------------------------------- transport
class StartupLink:
    """Send / wait on the backend's buses during start-up (module docstring: waiting).

    ``on_advance(dt_s)`` (in-process firmware) is called with ``period_s`` whenever a receive
    finds nothing; frames that do not match are discarded and counted in ``discarded``."""

    def __init__(
        self,
        buses: Mapping[str, can.BusABC],
        send_timeout_s: float,
        period_s: float,
        on_advance: Callable[[float], None] | None = None,
    ) -> None:
        self.buses = buses
        self.send_timeout_s = send_timeout_s
        self.period_s = period_s
        self.on_advance = on_advance
        self.discarded = 0

    def send(self, channel: str, fid: int, data: bytes, device: str) -> None:
        msg = can.Message(arbitration_id=fid, data=data, is_extended_id=False)
        try:
            self.buses[channel].send(msg, timeout=max(self.send_timeout_s, 0.01))
        except (can.CanError, OSError) as exc:
            raise CanStartupError(
                device, f"send 0x{fid:03X} on {channel} failed: {type(exc).__name__}: {exc}"
            ) from None

    def wait(
        self, channel: str, match: Callable[[can.Message], T | None], timeout_s: float
    ) -> T | None:
        """The first non-None ``match(msg)`` of a frame on ``channel``, or None after
        ``timeout_s`` (simulated periods with ``on_advance``, else wall time)."""
        bus = self.buses[channel]
        deadline = time.monotonic() + timeout_s
        waited = 0.0
        while True:
            if self.on_advance is not None:
                msg = bus.recv(0.0)
            else:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                msg = bus.recv(min(left, 0.05))
            if msg is not None:
                got = None if msg.is_error_frame or msg.is_extended_id else match(msg)
                if got is not None:
                    return got
                self.discarded += 1
                continue
            if self.on_advance is not None:
                if waited >= timeout_s:
                    return None
                self.on_advance(self.period_s)
                waited += self.period_s


# --------------------------------------------------------------------------- drive
class _SdoClient:
    """Expedited SDO client of one node over a :class:`StartupLink` (CiA 301 §7.2.4.3)."""

    def __init__(self, link: StartupLink, cfg: MotorStartupConfig) -> None:
        assert cfg.request is not None and cfg.response is not None
        self.link, self.cfg = link, cfg
        self.req, self.resp = cfg.request, cfg.response

    def _transfer(self, what: str, step: SdoStep, frame: bytes) -> sdo.SdoReply:
        ch = self.req.channel
        self.link.send(ch, self.req.id, frame, "motor")

        def match(msg: can.Message) -> sdo.SdoReply | None:
            if msg.arbitration_id != self.resp.id or len(msg.data) != 8:
                return None
            try:
                rep = sdo.decode_response(bytes(msg.data))
            except ValueError as exc:
                raise CanStartupError("motor", f"{what} {step.where}: {exc}") from None
            if (rep.index, rep.subindex) != (step.index, step.subindex):
                return None  # a late answer to an earlier request
            return rep

        rep = self.link.wait(self.resp.channel, match, self.cfg.timeout_s)
        if rep is None:
            # CiA 301: the client aborts the transfer it gives up on
            self.link.send(
                ch,
                self.req.id,
                sdo.abort_frame(step.index, step.subindex, sdo.ABORT_TIMED_OUT),
                "motor",
            )
            raise CanStartupError(
                "motor",
                f"{what} {step.where}: no SDO response from node "
                f"{self.cfg.node_id} within {self.cfg.timeout_s:g} s",
            )
        if rep.kind == "abort":
            raise CanStartupError(
                "motor",
                f"{what} {step.where}: SDO abort "
                f"0x{rep.abort_code:08X} ({sdo.abort_meaning(rep.abort_code)})",
                abort_code=rep.abort_code,
            )
        expected = "upload" if what == "read" else "download"
        if rep.kind != expected:
            raise CanStartupError(
                "motor", f"{what} {step.where}: answered with a {rep.kind} response"
            )
        return rep

    def read(self, step: SdoStep) -> int:
        rep = self._transfer("read", step, sdo.upload_request(step.index, step.subindex))
        return sdo.unpack_value(rep.data, step.type)

    def write(self, step: SdoStep) -> None:
        assert step.value is not None
        self._transfer(
            "write",
            step,
            sdo.download_request(step.index, step.subindex, sdo.pack_value(step.value, step.type)),
        )


def _motor_startup(
    backend: Any, link: StartupLink, cfg: MotorStartupConfig, info: dict[str, Any]
) -> None:
    if not cfg.steps:
        return
    link.send(cfg.nmt_channel, cfg.nmt_id, bytes([NMT_ENTER_PRE_OPERATIONAL, cfg.node_id]), "motor")
    client = _SdoClient(link, cfg)
    for step in cfg.steps:
        if step.access == "write":
            client.write(step)
            log.info("motor: wrote %s = %d", step.where, step.value)
            if step.verify:
                got = client.read(step)
                if got != step.value:
                    raise CanStartupError(
                        "motor", f"{step.where} reads {got} after writing {step.value}"
                    )
            info[step.name] = step.value
            continue
        got = client.read(step)
        info[step.name] = got
        if step.access == "check" and got != step.value:
            why = f": {step.why}" if step.why else ""
            raise CanStartupError(
                "motor", f"check {step.where} = {got}, expected {step.value}{why}"
            )
        log.info("motor: %s = %d (0x%08X)", step.where, got, got & 0xFFFFFFFF)
        if step.use == "rated_torque":
            _rated_torque(backend, cfg, got)


def _rated_torque(backend: Any, cfg: MotorStartupConfig, rated_mnm: int) -> None:
    """0x6076 (mN·m) vs the per-mille scale of target_torque / torque_actual (N·m per ‰ =
    rated / 10⁶, CiA 402 §6.6.x "per thousand of rated torque")."""
    motor = backend.motor
    if rated_mnm <= 0:
        raise CanStartupError("motor", f"rated torque 0x6076 = {rated_mnm} mN*m (must be > 0)")
    drive_scale = rated_mnm * 1e-6
    codecs = {"motor_rpdo1": motor.rpdo, "motor_tpdo1": motor.tpdo}
    for name, codec in codecs.items():
        f = next(f for f in codec.spec.fields if f.od in (0x6071, 0x6077))
        if cfg.rated_torque_use == "check":
            if abs(drive_scale - f.scale) > cfg.rated_torque_tolerance * abs(f.scale):
                raise CanStartupError(
                    "motor",
                    f"rated torque 0x6076 = {rated_mnm} mN*m gives {drive_scale:g} "
                    f"N*m per mille, the map's {name}.{f.name} scale is {f.scale:g} (tolerance "
                    f"{cfg.rated_torque_tolerance:g}): fix the map's scale or set "
                    f"rated_torque_use: scale",
                )
            continue
        new_f = replace(f, scale=drive_scale)
        if f.range is not None and max(abs(f.range[0]), abs(f.range[1])) > 0x7FFF * drive_scale:
            raise CanStartupError(
                "motor",
                f"{name}.{f.name} range {f.range} N*m is not "
                f"representable with 0x6076 = {rated_mnm} mN*m",
            )
        spec = replace(codec.spec, fields=tuple(new_f if x is f else x for x in codec.spec.fields))
        if name == "motor_rpdo1":
            motor.rpdo = FrameCodec(spec)
        else:
            motor.tpdo = FrameCodec(spec)
        log.info(
            "motor: %s.%s scale %g N*m per mille from 0x6076 = %d mN*m",
            name,
            f.name,
            drive_scale,
            rated_mnm,
        )


# --------------------------------------------------------------------------- ATI
def _ati_request(
    link: StartupLink,
    cfg: AtiStartupConfig,
    req: str,
    data: bytes,
    replies: Sequence[str],
    what: str,
) -> dict[str, tuple[Any, ...]]:
    """Send ``req`` and collect one frame of each reply in ``replies`` (any order)."""
    specs = {cfg.codec[r].spec.id: r for r in replies}
    got: dict[str, tuple[Any, ...]] = {}
    rq = cfg.codec[req].spec
    link.send(rq.channel, rq.id, data, "ati")

    def match(msg: can.Message) -> bool | None:
        name = specs.get(msg.arbitration_id)
        if name is None or len(msg.data) != cfg.codec[name].spec.length or name in got:
            return None
        got[name] = cfg.codec[name].decode_raw(bytes(msg.data))
        return True if len(got) == len(replies) else None

    if link.wait(cfg.channel, match, cfg.timeout_s) is None:
        missing = [r for r in replies if r not in got]
        raise CanStartupError(
            "ati", f"{what}: no answer ({', '.join(missing)}) within {cfg.timeout_s:g} s"
        )
    return got


def read_ati_calibration(
    link: StartupLink, cfg: AtiStartupConfig, info: dict[str, Any]
) -> tuple[np.ndarray, float, float]:
    """Serial / firmware (logged), READ_MATRIX rows, READ_COUNTSPERU from the sensor."""
    for req, rep in cfg.optional:
        (vals,) = _ati_request(link, cfg, req, b"", [rep], req).values()
        if rep == "ati_serial_reply":
            info["ati_serial"] = (
                bytes(int(v) for v in vals).rstrip(b"\0 ").decode("ascii", "replace")
            )
            log.info("ati: serial number %s", info["ati_serial"])
        else:
            info["ati_firmware"] = f"{vals[0]}.{vals[1]}.{vals[2]}"
            log.info("ati: firmware version %s", info["ati_firmware"])
    matrix = np.zeros((6, 6))
    replies = ["ati_matrix_reply0", "ati_matrix_reply1", "ati_matrix_reply2"]
    for row in range(6):
        got = _ati_request(
            link,
            cfg,
            "ati_read_matrix",
            bytes([row]),
            replies,
            f"READ_MATRIX row {row} ({ATI_ROWS[row]})",
        )
        matrix[row] = [*got[replies[0]], *got[replies[1]], *got[replies[2]]]
    got = _ati_request(
        link, cfg, "ati_read_countsperu", b"", ["ati_countsperu_reply"], "READ_COUNTSPERU"
    )
    cpf, cpt = (float(x) for x in got["ati_countsperu_reply"])
    info["ati_counts_per_force"], info["ati_counts_per_torque"] = cpf, cpt
    log.info("ati: calibration read from the sensor (counts per force %g, per torque %g)", cpf, cpt)
    return matrix, cpf, cpt


def cross_check_calibration(cfg: AtiConfig, matrix: np.ndarray, cpf: float, cpt: float) -> None:
    """The map's calibration (if given) must equal the sensor's within ``cfg.tolerance``."""
    if cfg.map_calibration is None:
        return
    m_map, cpf_map, cpt_map = cfg.map_calibration
    tol = cfg.tolerance
    for r in range(6):
        ref = max(float(np.max(np.abs(m_map[r]))), float(np.max(np.abs(matrix[r]))), 1e-30)
        for c in range(6):
            if abs(matrix[r, c] - m_map[r, c]) > tol * ref:
                raise CanStartupError(
                    "ati",
                    f"calibration_matrix row {r} ({ATI_ROWS[r]}) entry {c} (sg{c}): "
                    f"sensor {matrix[r, c]:.7g}, map {m_map[r, c]:.7g} (tolerance {tol:g} of "
                    f"{ref:.7g}): a wrong calibration is a wrong force; fix the map or "
                    f"remove its calibration",
                )
    for what, got, want in (
        ("counts_per_force", cpf, cpf_map),
        ("counts_per_torque", cpt, cpt_map),
    ):
        if abs(got - want) > tol * abs(want):
            raise CanStartupError(
                "ati", f"{what}: sensor {got:g}, map {want:g} (tolerance {tol:g})"
            )


# --------------------------------------------------------------------------- entry point
def run_startup(
    backend: Any, motor_cfg: MotorStartupConfig, ati_cfg: AtiStartupConfig
) -> dict[str, Any]:
    """The whole start-up (module docstring) on ``backend``'s buses; returns what was read
    (by entry name) and raises :class:`CanStartupError` on any failure."""
    link = StartupLink(
        backend.buses,
        float(backend.limits["send_timeout_s"]),
        1.0 / backend.cmap.rate_hz,
        backend.on_advance,
    )
    info: dict[str, Any] = {}
    try:
        _motor_startup(backend, link, motor_cfg, info)
        if ati_cfg.enabled:
            matrix, cpf, cpt = read_ati_calibration(link, ati_cfg, info)
            cross_check_calibration(ati_cfg.cfg, matrix, cpf, cpt)
            try:
                ati_cfg.cfg.set_calibration(matrix, cpf, cpt, "ATI sensor")
            except CanMapError as exc:
                raise CanStartupError("ati", str(exc)) from None
    finally:
        backend.counters["discarded_at_start"] += link.discarded
    return info
