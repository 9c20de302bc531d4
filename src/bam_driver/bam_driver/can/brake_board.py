"""The brake board (no ROS import): three current-regulated coil amplifiers for the Placid B15
magnetic-particle brakes, with its own command watchdog.

Host → board ``brake_cmd``: coil current setpoints (A) and a sequence counter. The setpoint of
each brake comes from its commanded shaft torque (N·m) through the torque → current look-up
table ``devices.brake_board.lut_torque_nm`` / ``lut_current_a`` (linear interpolation, clamped;
the paper's open-loop rendering uses such a LUT, section 3; B15 torque is roughly proportional
to current with hysteresis — confirm the curve and the rated current). Board → host
``brake_status``: measured coil currents (A), sequence counter, status (bit 0: the board's
watchdog tripped — informational; any other bit is a board fault). The board drops every coil
to 0 A when no ``brake_cmd`` arrived for ``watchdog_cycles`` of its own cycles.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from bam_driver.can.codec import FrameCodec
from bam_driver.can.devices import AgeCheck, Report, SequenceCheck
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError

__all__ = ["BrakeBoard", "BrakeLut"]

STATUS_WATCHDOG = 0x01


class BrakeLut:
    """Torque (N·m, brake shaft) ↔ coil current (A), piecewise linear, both ascending."""

    def __init__(self, d: Mapping[str, Any]) -> None:
        try:
            self.torque_nm = np.asarray(d["lut_torque_nm"], dtype=float)
            self.current_a = np.asarray(d["lut_current_a"], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise CanMapError(f"devices.brake_board: {exc!r}") from None
        t, c = self.torque_nm, self.current_a
        if t.ndim != 1 or t.shape != c.shape or len(t) < 2:
            raise CanMapError(
                "devices.brake_board: lut_torque_nm and lut_current_a need the same length >= 2"
            )
        if np.any(np.diff(t) <= 0) or np.any(np.diff(c) < 0) or t[0] < 0 or c[0] < 0:
            raise CanMapError("devices.brake_board: the LUT must be ascending and >= 0")
        self._t, self._c = t.tolist(), c.tolist()

    def current(self, torque_nm: float) -> float:
        """Coil current (A) for a shaft torque (N·m), clamped to the table."""
        return float(np.interp(torque_nm, self._t, self._c))

    def torque(self, current_a: float) -> float:
        """Inverse (N·m for A), for reporting."""
        return float(np.interp(current_a, self._c, self._t))


class BrakeBoard:
    """Host side: :meth:`command_payload` for ``brake_cmd``, :attr:`currents` (A) measured."""

    def __init__(self, cmap: CanMap, report: Report) -> None:
        self.cmd_spec = cmap.frame("brake_cmd")
        self.status_spec = cmap.frame("brake_status")
        self.cmd_codec = FrameCodec(self.cmd_spec)
        self.status_codec = FrameCodec(self.status_spec)
        d = cmap.devices.get("brake_board", {})
        self.lut = BrakeLut(d)
        hi = min(f.range[1] for f in self.cmd_spec.fields[:3] if f.range is not None)
        if self.lut.current_a[-1] > hi + 1e-12:
            raise CanMapError(
                f"devices.brake_board: LUT current {self.lut.current_a[-1]} A "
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
            cur = [self.lut.current(max(0.0, t)) for t in torques_nm]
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
