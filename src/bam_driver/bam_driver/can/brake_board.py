"""The brake board (no ROS import): three current-regulated coil amplifiers for the Placid B15
magnetic-particle brakes, with its own command watchdog.

Host → board ``brake_cmd``: coil current setpoints (A) and a sequence counter. The setpoint of
each brake comes from its commanded shaft torque (N·m) through the driver's torque → current
look-up table (:class:`bam_driver.brake_lut.BrakeLut`, ``config/driver.yaml`` ``brake_lut``: the
one every backend uses; the paper's open-loop rendering uses such a LUT, section 4.1). Board → host
``brake_status``: measured coil currents (A), sequence counter, status (bit 0: the board's
watchdog tripped — informational; any other bit is a board fault). The board drops every coil
to 0 A when no ``brake_cmd`` arrived for ``watchdog_cycles`` of its own cycles.
"""

from __future__ import annotations

from collections.abc import Sequence

from bam_driver.brake_lut import BrakeLut
from bam_driver.can.codec import FrameCodec
from bam_driver.can.devices import AgeCheck, Report, SequenceCheck
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError

__all__ = ["BrakeBoard"]

STATUS_WATCHDOG = 0x01


class BrakeBoard:
    """Host side: :meth:`command_payload` for ``brake_cmd``, :attr:`currents` (A) measured.
    ``lut``: the driver's brake table (default: ``config/driver.yaml``'s defaults)."""

    def __init__(self, cmap: CanMap, report: Report, lut: BrakeLut | None = None) -> None:
        self.cmd_spec = cmap.frame("brake_cmd")
        self.status_spec = cmap.frame("brake_status")
        self.cmd_codec = FrameCodec(self.cmd_spec)
        self.status_codec = FrameCodec(self.status_spec)
        self.lut = lut if lut is not None else BrakeLut()
        hi = min(f.range[1] for f in self.cmd_spec.fields[:3] if f.range is not None)
        if self.lut.max_current_a > hi + 1e-12:
            raise CanMapError(
                f"brake_lut: largest current {self.lut.max_current_a} A "
                f"exceeds the brake_cmd range {hi} A"
            )
        self.safe_currents = self.cmd_codec.safe_values()[:3]
        self._report = report
        self._seq_out = 0
        self.seq = SequenceCheck()
        self.age = AgeCheck(self.status_spec.max_age_cycles)
        self.currents: list[float] = [0.0, 0.0, 0.0]
        self.status = 0

    def reset(self) -> None:
        self.seq.reset()

    def command_payload(self, torques_nm: Sequence[float] | None) -> bytes:
        """``brake_cmd`` for three shaft torques (N·m), or the safe currents when None."""
        if torques_nm is None:
            cur = list(self.safe_currents)
        else:
            cur = [self.lut.current(t) for t in torques_nm]
        self._seq_out = (self._seq_out + 1) & 0xFF
        return self.cmd_codec.encode([*cur, self._seq_out])

    def on_frame(self, data: bytes, cycle: int) -> None:
        vals = self.status_codec.decode(data)
        seq, status = int(vals[3]), int(vals[4])
        code = self.seq.update(seq, cycle)
        if code is not None:
            self._report(code, "brake_status", f"sequence {seq} after {self.seq.last}")
            return
        bad = self.status_codec.out_of_range(vals)
        if bad:
            self._report(FaultCode.OUT_OF_RANGE, "brake_status", "; ".join(bad))
        if status & ~STATUS_WATCHDOG:
            self._report(FaultCode.DEVICE_STATUS, "brake_status", f"status 0x{status:02X}")
        self.status = status
        self.currents = vals[:3]
        self.age.fresh(cycle)

    def check(self, cycle: int) -> None:
        if self.age.stale(cycle):
            self._report(
                FaultCode.STALE,
                "brake_status",
                f"no frame for {cycle - self.age.last_cycle} cycles (max {self.age.max_age})",
            )
