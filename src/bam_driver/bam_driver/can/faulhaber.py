"""Faulhaber motion controller (MC 5004 family, confirm the model) on the linear axis via
CANopen CiA 301/402 in cyclic synchronous torque mode (0x6060 = 10; confirm support).

Objects (CiA 402): controlword 0x6040 (0x06 shutdown, 0x07 switch on, 0x0F enable operation,
0x80 fault reset), statusword 0x6041, target torque 0x6071 and torque actual 0x6077 in per-mille
of the rated torque 0x6076. 1 kHz: SYNC (COB-ID 0x080, 0x1006 = 1000 µs), RPDO1 (0x200 + node:
controlword, target torque) and TPDO1 (0x180 + node: statusword, torque actual), transmission
type 1. Safety: the drive's heartbeat consumer 0x1016 watches the host heartbeat (0x700 + host
node) and its abort-connection option 0x6007 disables the drive when the host falls silent; the
host watches the drive heartbeat (0x700 + node) and EMCY (0x080 + node).

The ``canopen`` library supplies the object dictionary of those objects (types checked against
the frame map's ``od`` fields at start) and the EMCY code descriptions; the 1 kHz PDOs are
packed by :class:`bam_driver.can.codec.FrameCodec` because canopen's network layer (its own
notifier thread and SDO/PDO bookkeeping per frame) does not fit a deterministic 1 kHz step with a
fake clock. Mode 10, 0x1016, 0x6007, 0x1006 and 0x1017 are written by SDO at every start-up
(:mod:`bam_driver.can.startup`); the PDO mapping is configured once with the vendor tool
(docs/REAL_DEVICE.md).
"""

from __future__ import annotations

from canopen.emcy import EmcyError
from canopen.objectdictionary import (
    INTEGER8,
    INTEGER16,
    UNSIGNED8,
    UNSIGNED16,
    ObjectDictionary,
    ODVariable,
)

from bam_driver.can.codec import FrameCodec
from bam_driver.can.devices import AgeCheck, Report
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError

__all__ = [
    "CW_DISABLE_VOLTAGE",
    "CW_ENABLE",
    "CW_FAULT_RESET",
    "CW_SHUTDOWN",
    "CW_SWITCH_ON",
    "Cia402State",
    "FaulhaberDrive",
    "cia402_od",
    "cia402_state",
]

CW_DISABLE_VOLTAGE, CW_SHUTDOWN, CW_SWITCH_ON = 0x00, 0x06, 0x07
CW_ENABLE, CW_FAULT_RESET = 0x0F, 0x80
NMT_START, NMT_OPERATIONAL, NMT_PRE_OPERATIONAL = 0x01, 0x05, 0x7F
_TYPES = {"u8": UNSIGNED8, "u16": UNSIGNED16, "i16": INTEGER16}


class Cia402State:
    """Names of the CiA 402 power states (decoded from the statusword)."""

    NOT_READY = "not_ready"
    SWITCH_ON_DISABLED = "switch_on_disabled"
    READY = "ready_to_switch_on"
    SWITCHED_ON = "switched_on"
    ENABLED = "operation_enabled"
    QUICK_STOP = "quick_stop_active"
    FAULT = "fault"


def cia402_state(sw: int) -> str:
    """CiA 402 state from statusword bits 0-3, 5, 6 (standard masks 0x4F / 0x6F)."""
    if sw & 0x4F == 0x08 or sw & 0x4F == 0x0F:
        return Cia402State.FAULT
    if sw & 0x4F == 0x40:
        return Cia402State.SWITCH_ON_DISABLED
    if sw & 0x6F == 0x21:
        return Cia402State.READY
    if sw & 0x6F == 0x23:
        return Cia402State.SWITCHED_ON
    if sw & 0x6F == 0x27:
        return Cia402State.ENABLED
    if sw & 0x6F == 0x07:
        return Cia402State.QUICK_STOP
    return Cia402State.NOT_READY


def cia402_od() -> ObjectDictionary:
    """The CiA 402 objects the PDOs map, as a canopen ObjectDictionary."""
    od = ObjectDictionary()
    for name, index, dtype in (
        ("controlword", 0x6040, UNSIGNED16),
        ("statusword", 0x6041, UNSIGNED16),
        ("modes_of_operation", 0x6060, INTEGER8),
        ("target_torque", 0x6071, INTEGER16),
        ("torque_actual", 0x6077, INTEGER16),
    ):
        v = ODVariable(name, index, 0)
        v.data_type = dtype
        od.add_object(v)
    return od


class FaulhaberDrive:
    """Host side of the drive: CiA 402 enable sequence, RPDO1 payload, TPDO1/heartbeat/EMCY."""

    def __init__(self, cmap: CanMap, report: Report) -> None:
        d = cmap.devices.get("motor", {})
        try:
            self.node_id = int(d["node_id"])
            self.host_node_id = int(d["host_node_id"])
            self.kt = float(d["torque_constant_nm_per_a"])
            self.hb_period = int(d["heartbeat_period_cycles"])
            self.hb_timeout = int(d["heartbeat_timeout_cycles"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CanMapError(f"devices.motor: {exc!r}") from None
        n = self.node_id
        checks = {
            "motor_rpdo1": 0x200 + n,
            "motor_tpdo1": 0x180 + n,
            "motor_emcy": 0x080 + n,
            "motor_heartbeat": 0x700 + n,
            "host_heartbeat": 0x700 + self.host_node_id,
            "sync": 0x080,
            "nmt": 0x000,
        }
        for name, cob in checks.items():
            if cmap.frame(name).id != cob:
                raise CanMapError(
                    f"frame '{name}': id 0x{cmap.frame(name).id:03X} must be the "
                    f"COB-ID 0x{cob:03X} of node {n}"
                )
        od = cia402_od()
        for name in ("motor_rpdo1", "motor_tpdo1"):
            for f in cmap.frame(name).fields:
                obj = od[f.od] if f.od and f.od in od else None
                if f.od and not (
                    isinstance(obj, ODVariable) and obj.data_type == _TYPES.get(f.type)
                ):
                    raise CanMapError(
                        f"frame '{name}' field '{f.name}': type {f.type} does not "
                        f"match CiA 402 object 0x{f.od:04X}"
                    )
        self.rpdo = FrameCodec(cmap.frame("motor_rpdo1"))
        self.tpdo = FrameCodec(cmap.frame("motor_tpdo1"))
        self.emcy = FrameCodec(cmap.frame("motor_emcy"))
        self.hb_codec = FrameCodec(cmap.frame("host_heartbeat"))
        self.nmt = FrameCodec(cmap.frame("nmt"))
        self.torque_limit = cmap.frame("motor_rpdo1").fields[1].range or (-1.0, 1.0)
        self._report = report
        self.pdo_age = AgeCheck(cmap.frame("motor_tpdo1").max_age_cycles)
        self.hb_age = AgeCheck(self.hb_timeout)
        self.statusword = 0
        self.torque_actual_nm = 0.0
        self.nmt_state = 0
        self.need_nmt_start = True
        self._fault_reset = False
        self.last_emcy: EmcyError | None = None

    @property
    def state(self) -> str:
        return cia402_state(self.statusword)

    def request_fault_reset(self) -> None:
        """Send one controlword 0x80 (fault reset) on the next cycle."""
        self._fault_reset = True

    def rpdo_payload(self, torque_nm: float | None) -> bytes:
        """RPDO1 for this cycle: the enable sequence, and the torque only when enabled;
        ``torque_nm=None`` (a fault) sends 0 N·m with controlword 0x07 (switched on, no torque)."""
        st = self.state
        if st == Cia402State.FAULT:
            cw = CW_FAULT_RESET if self._fault_reset else CW_DISABLE_VOLTAGE
            self._fault_reset = False
        elif st in (Cia402State.SWITCH_ON_DISABLED, Cia402State.NOT_READY):
            cw = CW_SHUTDOWN
        elif st == Cia402State.READY:
            cw = CW_SWITCH_ON
        else:
            cw = CW_ENABLE if torque_nm is not None else CW_SWITCH_ON
        tq = 0.0
        if torque_nm is not None and st == Cia402State.ENABLED:
            lo, hi = self.torque_limit
            tq = min(max(torque_nm, lo), hi)
        return self.rpdo.encode([cw, tq])

    def heartbeat_payload(self) -> bytes:
        return self.hb_codec.encode([NMT_OPERATIONAL])

    def nmt_start_payload(self) -> bytes:
        self.need_nmt_start = False
        return self.nmt.encode_raw([NMT_START, self.node_id])

    def on_tpdo(self, data: bytes, cycle: int) -> None:
        vals = self.tpdo.decode(data)
        bad = self.tpdo.out_of_range(vals)
        if bad:
            self._report(FaultCode.OUT_OF_RANGE, "motor_tpdo1", "; ".join(bad))
        self.statusword = int(vals[0])
        self.torque_actual_nm = vals[1]
        if self.state == Cia402State.FAULT:
            self._report(FaultCode.DRIVE_FAULT, "motor", f"statusword 0x{self.statusword:04X}")
        self.pdo_age.fresh(cycle)

    def on_heartbeat(self, data: bytes, cycle: int) -> None:
        (state,) = self.hb_codec.decode_raw(data)
        self.nmt_state = int(state)
        if state in (0x00, NMT_PRE_OPERATIONAL):  # boot-up or pre-operational: start it
            self.need_nmt_start = True
        self.hb_age.fresh(cycle)

    def on_emcy(self, data: bytes, cycle: int) -> None:
        code, register, _, _ = self.emcy.decode_raw(data)
        if code == 0:
            return  # "error reset / no error"
        err = EmcyError(int(code), int(register), bytes(data[3:]), 0.0)
        self.last_emcy = err
        self._report(
            FaultCode.EMCY, "motor", f"0x{code:04X} {err.get_desc()} (register 0x{register:02X})"
        )

    def check(self, cycle: int) -> None:
        if self.pdo_age.stale(cycle):
            self._report(
                FaultCode.STALE,
                "motor_tpdo1",
                f"no TPDO1 for {cycle - self.pdo_age.last_cycle} cycles",
            )
        if self.hb_age.stale(cycle):
            self._report(
                FaultCode.HEARTBEAT_LOST,
                "motor",
                f"no heartbeat for {cycle - self.hb_age.last_cycle} cycles "
                f"(timeout {self.hb_timeout})",
            )

    @property
    def current_a(self) -> float:
        """Motor current (A) = torque actual / kt."""
        return self.torque_actual_nm / self.kt
