"""Joint encoders behind the encoder board frame (no ROS import).

The board sends the three positions as 16-bit wrapped counts (CiA 406 encoders report position
in 0x6004; 16-bit counts are fine at 1 kHz when the host unwraps them — hardware notes). Host
side: unwrap (nearest branch to the previous count; the first sample is put on the branch nearest
``home_position``), convert with ``counts_per_unit`` (counts/rad, counts/rad, counts/m; confirm
from the encoder datasheets), check the sequence counter, the step size (``max_step_counts``, a
jump is an out-of-range value) and the joint range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from bam_driver.can.codec import FrameCodec
from bam_driver.can.devices import AgeCheck, Report, SequenceCheck
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError

__all__ = ["EncoderBoard", "EncoderConfig", "unwrap16"]

WRAP = 1 << 16


def unwrap16(raw: int, previous: int) -> int:
    """The unwrapped count nearest ``previous`` whose low 16 bits equal ``raw``."""
    d = (raw - previous) % WRAP
    if d >= WRAP // 2:
        d -= WRAP
    return previous + d


class EncoderConfig:
    """``devices.encoders`` of the map, validated."""

    def __init__(self, d: Mapping[str, Any]) -> None:
        try:
            self.counts_per_unit = [float(x) for x in d["counts_per_unit"]]
            self.home_position = [float(x) for x in d["home_position"]]
            self.position_range = [(float(a), float(b)) for a, b in d["position_range"]]
            self.max_step_counts = int(d["max_step_counts"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CanMapError(f"devices.encoders: {exc!r}") from None
        if len(self.counts_per_unit) != 3 or min(self.counts_per_unit) <= 0:
            raise CanMapError("devices.encoders.counts_per_unit: 3 positive values")
        if len(self.home_position) != 3 or len(self.position_range) != 3:
            raise CanMapError("devices.encoders: home_position and position_range need 3 joints")


class EncoderBoard:
    """Host side of the ``encoders`` frame: :attr:`position` (rad, rad, m)."""

    def __init__(self, cmap: CanMap, report: Report) -> None:
        self.spec = cmap.frame("encoders")
        self.codec = FrameCodec(self.spec)
        self.cfg = EncoderConfig(cmap.devices.get("encoders", {}))
        self._report = report
        self.seq = SequenceCheck()
        self.age = AgeCheck(self.spec.max_age_cycles)
        self._counts: list[int] | None = None
        c = self.cfg
        self.position: list[float] = list(c.home_position)

    def reset(self) -> None:
        """After a fault reset: restart the sequence check (unwrapping keeps its branch)."""
        self.seq.reset()

    def on_frame(self, data: bytes, cycle: int) -> None:
        yaw, pitch, lin, seq = self.codec.decode_raw(data)
        code = self.seq.update(int(seq), cycle)
        if code is not None:
            self._report(code, "encoders", f"sequence {seq} after {self.seq.last}")
            return
        self._update([int(yaw), int(pitch), int(lin)])
        self.age.fresh(cycle)

    def _update(self, raw: Sequence[int]) -> None:
        c = self.cfg
        if self._counts is None:
            home = [round(h * k) for h, k in zip(c.home_position, c.counts_per_unit, strict=True)]
            counts = [unwrap16(r, h) for r, h in zip(raw, home, strict=True)]
        else:
            counts = [unwrap16(r, p) for r, p in zip(raw, self._counts, strict=True)]
            for i, (n, last) in enumerate(zip(counts, self._counts, strict=True)):
                if abs(n - last) > c.max_step_counts:
                    self._report(
                        FaultCode.OUT_OF_RANGE,
                        "encoders",
                        f"joint {i} jumped {n - last} counts in one frame "
                        f"(max {c.max_step_counts})",
                    )
        self._counts = counts
        pos = [n / k for n, k in zip(counts, c.counts_per_unit, strict=True)]
        for i, (p, (lo, hi)) in enumerate(zip(pos, c.position_range, strict=True)):
            if not lo <= p <= hi:
                self._report(
                    FaultCode.OUT_OF_RANGE, "encoders", f"joint {i} at {p:.5g} outside [{lo}, {hi}]"
                )
        self.position = pos

    def check(self, cycle: int) -> None:
        if self.age.stale(cycle):
            self._report(
                FaultCode.STALE,
                "encoders",
                f"no frame for {cycle - self.age.last_cycle} cycles (max {self.age.max_age})",
            )
