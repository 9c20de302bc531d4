"""Device side of the start-up exchange for the simulated firmware (no ROS import): the drive's
object dictionary behind an expedited SDO server (CiA 301 §7.2.4.3) and the ATI Mini45's Net CAN
OEM calibration answers (READ_MATRIX 0x2, READ_COUNTSPERU 0x7, serial 0x5, firmware 0xF).

:class:`SimulatedDriveOd` — the objects the host's ``startup_sdo`` list touches, with sensible
values for a Faulhaber MC 5004 (simulated identity): 0x1000 device type (CiA 402 servo drive),
0x1001 error register, 0x1006 cycle period, 0x1016:01 consumer heartbeat, 0x1017 producer
heartbeat, 0x1018:01-04 identity, 0x6007 abort connection option, 0x6040/0x6041 control/status
word, 0x6060/0x6061 modes of operation (display), 0x6071 target torque, 0x6076 rated torque
(from the map's per-mille scale), 0x6077 torque actual. An unknown index answers the abort
0x06020000, a missing subindex 0x06090011, a write to a read-only object 0x06010002, a wrong
length 0x06070010, an unsupported mode 0x06090030. ``assume_configured`` (default True: what the
cyclic tests without a start-up expect) starts the dictionary as the host's start-up leaves it
(mode 10, cycle period, heartbeats, abort option); False starts it as a drive fresh from the
factory (mode 0 "no mode": the simulated drive refuses *enable operation*, so no torque until
the host wrote 0x6060 = 10).

Fault injection (through :class:`bam_sim.firmware.device.SimulatedFirmware`): an abort on a
given index, no answer (timeout), a value override (e.g. 0x6061 or 0x6076), unsupported modes;
for the ATI a wrong calibration row.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from bam_driver.can import sdo
from bam_driver.can.ati import AtiConfig
from bam_driver.can.frame_map import CanMap

__all__ = ["ATI_REQUESTS", "CIA402_CST", "SimulatedAtiCalibration", "SimulatedDriveOd"]

CIA402_CST = 10
"""0x6060 modes of operation: cyclic synchronous torque (CiA 402-2)."""
ATI_REQUESTS = ("ati_read_matrix", "ati_read_countsperu", "ati_read_serial", "ati_read_firmware")

ABORT_NOT_IN_OD = 0x06020000
ABORT_NO_SUBINDEX = 0x06090011
ABORT_WRITE_READONLY = 0x06010002
ABORT_LENGTH = 0x06070010
ABORT_VALUE_RANGE = 0x06090030
ABORT_COMMAND = 0x05040001


class SimulatedDriveOd:
    """The simulated drive's object dictionary and SDO server (module docstring)."""

    def __init__(self, cmap: CanMap, assume_configured: bool = True) -> None:
        m = cmap.devices["motor"]
        ms = 1000.0 / cmap.rate_hz
        tq = next(f for f in cmap.frame("motor_rpdo1").fields if f.od == 0x6071)
        hb = round(int(m["heartbeat_timeout_cycles"]) * ms)
        producer = round(cmap.frame("motor_heartbeat").period_cycles * ms)
        on = assume_configured
        # (index, subindex) -> [type, writable, value]
        self.entries: dict[tuple[int, int], list[Any]] = {
            (0x1000, 0): ["u32", False, 0x00020192],  # CiA 402, servo drive
            (0x1001, 0): ["u8", False, 0],
            (0x1006, 0): ["u32", True, round(1e6 / cmap.rate_hz) if on else 0],
            (0x1016, 0): ["u8", False, 1],
            (0x1016, 1): ["u32", True, (int(m["host_node_id"]) << 16) | hb if on else 0],
            (0x1017, 0): ["u16", True, producer],
            (0x1018, 0): ["u8", False, 4],
            (0x1018, 1): ["u32", False, 0x00000147],  # vendor id (Faulhaber; confirm)
            (0x1018, 2): ["u32", False, 5004],  # product code (simulated MC 5004)
            (0x1018, 3): ["u32", False, 0x00010000],
            (0x1018, 4): ["u32", False, 1],
            (0x6007, 0): ["i16", True, 1 if on else 0],
            (0x6040, 0): ["u16", True, 0],
            (0x6041, 0): ["u16", False, 0],
            (0x6060, 0): ["i8", True, CIA402_CST if on else 0],
            (0x6061, 0): ["i8", False, 0],
            (0x6071, 0): ["i16", True, 0],
            (0x6076, 0): ["u32", False, round(tq.scale * 1e6)],  # mN*m
            (0x6077, 0): ["i16", False, 0],
        }
        self.supported_modes = {0, 1, 3, 8, 9, CIA402_CST}
        """Values 0x6060 accepts (CiA 402: 1 pp, 3 pv, 8 csp, 9 csv, 10 cst)."""
        self.dynamic: dict[tuple[int, int], Callable[[], int]] = {
            (0x6061, 0): lambda: int(self.entries[(0x6060, 0)][2])
        }
        """Objects computed on read (the firmware adds the statusword, torque actual)."""
        self.on_write: Callable[[int, int, int], None] | None = None
        self.aborts: dict[int, int] = {}
        self.silent: set[int] = set()
        self.silent_all = False
        self.overrides: dict[tuple[int, int], int] = {}
        self.log: list[tuple[str, int, int, int | None]] = []
        """(kind, index, subindex, value or abort code) of every request answered."""

    def value(self, index: int, subindex: int = 0) -> int:
        """The object's present value (as an SDO read would answer it)."""
        key = (index, subindex)
        if key in self.overrides:
            return self.overrides[key]
        if key in self.dynamic:
            return int(self.dynamic[key]())
        return int(self.entries[key][2])

    @property
    def mode(self) -> int:
        """0x6060 modes of operation."""
        return int(self.entries[(0x6060, 0)][2])

    def handle(self, frame: bytes) -> bytes | None:
        """The server's answer to one request frame (None: no answer — injected timeout, or the
        client's own abort)."""
        kind, index, sub, data = sdo.decode_request(frame)
        if kind == "abort" or self.silent_all or index in self.silent:
            return None
        code = self._abort_code(kind, index, sub, data)
        if code is not None:
            self.log.append(("abort", index, sub, code))
            return sdo.abort_frame(index, sub, code)
        typ = self.entries[(index, sub)][0]
        if kind == "upload":
            v = self.value(index, sub)
            self.log.append(("read", index, sub, v))
            return sdo.upload_response(index, sub, sdo.pack_value(v, typ))
        v = sdo.unpack_value(data, typ)
        self.entries[(index, sub)][2] = v
        self.log.append(("write", index, sub, v))
        if self.on_write is not None:
            self.on_write(index, sub, v)
        return sdo.download_response(index, sub)

    def _abort_code(self, kind: str, index: int, sub: int, data: bytes) -> int | None:
        if index in self.aborts:
            return self.aborts[index]
        if kind == "unsupported":
            return ABORT_COMMAND
        if (index, sub) not in self.entries:
            return (
                ABORT_NOT_IN_OD if all(k[0] != index for k in self.entries) else ABORT_NO_SUBINDEX
            )
        typ, writable, _ = self.entries[(index, sub)]
        if kind == "download":
            if not writable:
                return ABORT_WRITE_READONLY
            if len(data) != sdo.SDO_TYPES[typ][1]:
                return ABORT_LENGTH
            if index == 0x6060 and sdo.unpack_value(data, typ) not in self.supported_modes:
                return ABORT_VALUE_RANGE
        return None


class SimulatedAtiCalibration:
    """The ATI's answers to the start-up requests, from its :class:`AtiConfig`."""

    def __init__(
        self, cfg: AtiConfig, serial: str = "FT-SIM45", firmware: tuple[int, int, int] = (2, 1, 42)
    ) -> None:
        if not cfg.calibrated:
            raise ValueError(
                "the simulated ATI needs its calibration in the map "
                "(devices.ati.calibration_matrix, counts_per_force, "
                "counts_per_torque: its certificate)"
            )
        self.cfg = cfg
        self.serial = serial
        self.firmware = firmware
        self.row_offsets = np.zeros((6, 6))
        """Added to the matrix the sensor *reports* (fault injection: a wrong row)."""

    def answer(self, name: str, data: bytes) -> list[tuple[str, bytes]]:
        """(frame name, payload) replies to request frame ``name``; [] for a bad request."""
        if name == "ati_read_matrix":
            row = data[0]
            if row > 5:
                return []
            r = self.cfg.matrix[row] + self.row_offsets[row]
            return [
                (f"ati_matrix_reply{k}", struct.pack(">ff", r[2 * k], r[2 * k + 1]))
                for k in range(3)
            ]
        if name == "ati_read_countsperu":
            return [
                (
                    "ati_countsperu_reply",
                    struct.pack(
                        ">II", round(self.cfg.counts_per_force), round(self.cfg.counts_per_torque)
                    ),
                )
            ]
        if name == "ati_read_serial":
            return [("ati_serial_reply", self.serial.encode("ascii")[:8].ljust(8, b"\0"))]
        if name == "ati_read_firmware":
            return [("ati_firmware_reply", struct.pack(">BBH", *self.firmware))]
        return []
