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

The entries of ``startup_sdo`` and the frames they need are validated when the backend is built
(:mod:`bam_driver.can.startup_config`; :class:`CanMapError` names the entry).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any, TypeVar

import can
import numpy as np

from bam_driver.can import sdo
from bam_driver.can.ati import AtiConfig
from bam_driver.can.codec import FrameCodec
from bam_driver.can.frame_map import CanMapError
from bam_driver.can.startup_config import AtiStartupConfig, MotorStartupConfig, SdoStep

__all__ = ["CanStartupError", "StartupLink", "run_startup"]

log = logging.getLogger("bam_driver.can.startup")
T = TypeVar("T")

NMT_ENTER_PRE_OPERATIONAL = 0x80
ATI_ROWS = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")


class CanStartupError(RuntimeError):
    """Start-up failed: ``device`` (motor / ati), ``abort_code`` (SDO abort, or None) and its
    CiA 301 ``meaning``; the message says what was being done."""

    def __init__(self, device: str, message: str, abort_code: int | None = None) -> None:
        self.device = device
        self.abort_code = abort_code
        self.meaning = sdo.abort_meaning(abort_code) if abort_code is not None else ""
        super().__init__(f"start-up of {device}: {message}")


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
