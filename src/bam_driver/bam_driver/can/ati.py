"""ATI Mini45 over its Net CAN OEM protocol (no ROS import).

11-bit id = (base_id << 4) | opcode (ATI Net CAN manual; base 0x3E here, the default 0x20
collides with CANopen RPDOs). Polled: the host sends ``base|0x0`` with no data; the sensor answers
``base|0x0`` (8 bytes big-endian: status u16, sg0, sg2, sg4 i16) and ``base|0x1`` (6 bytes: sg1,
sg3, sg5). The two replies are paired by cycle: a first half waits for its second half; a second
half without a first is reordered; a pair with no outstanding poll, or a first half twice in
one cycle, is a duplicate. Wrench = C · gauges (6×6 calibration matrix, ``READ_MATRIX`` rows,
SI-290-10 certificate) divided by counts per force / counts per torque (``READ_COUNTSPERU``).
Status ≠ 0 is an error (ATI convention: out of range, gauge broken, supply, temperature); a gauge
with |count| ≥ ``saturation_counts`` is saturation. Force f_u (N) and torque (N·m) in
``bam_ft_sensor``.

Calibration (``devices.ati.calibration_source``): ``sensor`` (default) — the matrix and the counts
per unit are read from the sensor at start-up (:mod:`bam_driver.can.startup`), the map's values,
if given, are a cross-check; ``config`` — the map's values are used as they are. Until a
calibration is known (sensor source, start-up not run, no map values) every reply pair is a
``startup`` fault: no wrench without a calibration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from bam_driver.can.codec import FrameCodec
from bam_driver.can.devices import AgeCheck, Report
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError

__all__ = [
    "OP_READ_COUNTSPERU",
    "OP_READ_FIRMWARE",
    "OP_READ_MATRIX",
    "OP_READ_SERIAL",
    "OP_READ_SG",
    "AtiConfig",
    "AtiMini45",
]

OP_READ_SG = 0x0
OP_READ_MATRIX = 0x2  # replies on opcodes 0x2, 0x3, 0x4 (gauges 0-1, 2-3, 4-5)
OP_READ_SERIAL = 0x5
OP_READ_COUNTSPERU = 0x7
OP_READ_FIRMWARE = 0xF


class AtiConfig:
    """``devices.ati`` of the map, validated (the matrix must be 6×6 and invertible).

    With ``calibration_source: sensor`` the matrix and counts per unit may be left out of the map
    (:attr:`calibrated` is then False until :meth:`set_calibration`)."""

    def __init__(self, d: Mapping[str, Any]) -> None:
        self.calibration_source = d.get("calibration_source", "sensor")
        if self.calibration_source not in ("sensor", "config"):
            raise CanMapError(
                f"devices.ati.calibration_source: sensor or config, got {self.calibration_source!r}"
            )
        given = [
            k for k in ("calibration_matrix", "counts_per_force", "counts_per_torque") if k in d
        ]
        if (self.calibration_source == "config" and len(given) < 3) or 0 < len(given) < 3:
            raise CanMapError(
                "devices.ati: calibration_matrix, counts_per_force and "
                "counts_per_torque are needed together (all three, or none with "
                "calibration_source: sensor)"
            )
        try:
            self.base_id = int(d["base_id"])
            self.saturation_counts = int(d["saturation_counts"])
            self.tolerance = float(d.get("calibration_tolerance", 1e-4))
        except (KeyError, TypeError, ValueError) as exc:
            raise CanMapError(f"devices.ati: {exc!r}") from None
        if not 0 < self.saturation_counts <= 32767:
            raise CanMapError("devices.ati.saturation_counts: must be in (0, 32767]")
        if not 0 <= self.base_id <= 0x7F:
            raise CanMapError("devices.ati.base_id: must fit 7 bits (id = base << 4 | opcode)")
        if not 0.0 <= self.tolerance < 1.0:
            raise CanMapError("devices.ati.calibration_tolerance: must be in [0, 1)")
        self.calibrated = False
        self.matrix = np.eye(6)
        self._inverse = np.eye(6)
        self.counts_per_force = self.counts_per_torque = 1.0
        self.scale = np.ones(6)
        self.map_calibration: tuple[np.ndarray, float, float] | None = None
        if given:
            try:
                m = np.asarray(d["calibration_matrix"], dtype=float)
                cf, ct = float(d["counts_per_force"]), float(d["counts_per_torque"])
            except (TypeError, ValueError) as exc:
                raise CanMapError(f"devices.ati: {exc!r}") from None
            self.set_calibration(m, cf, ct, "devices.ati")
            self.map_calibration = (self.matrix.copy(), cf, ct)

    def set_calibration(
        self,
        matrix: Any,
        counts_per_force: float,
        counts_per_torque: float,
        where: str = "ATI calibration",
    ) -> None:
        """Install a calibration (6×6 finite invertible matrix, counts/N, counts/(N·m) > 0)."""
        m = np.asarray(matrix, dtype=float)
        if m.shape != (6, 6) or not np.all(np.isfinite(m)):
            raise CanMapError(
                f"{where}.calibration_matrix: expected 6x6 finite, got shape {m.shape}"
            )
        if abs(np.linalg.det(m)) < 1e-12:
            raise CanMapError(f"{where}.calibration_matrix: singular")
        if not (counts_per_force > 0 and counts_per_torque > 0):
            raise CanMapError(f"{where}: counts per unit must be > 0")
        self.matrix = m
        self._inverse = np.linalg.inv(m)  # once: no LAPACK call per simulated sensor reading
        self.counts_per_force, self.counts_per_torque = (
            float(counts_per_force),
            float(counts_per_torque),
        )
        self.scale = np.array(
            [1.0 / self.counts_per_force] * 3 + [1.0 / self.counts_per_torque] * 3
        )
        self.calibrated = True

    def wrench(self, gauges: Sequence[float]) -> np.ndarray:
        """(6,) Fx Fy Fz (N), Tx Ty Tz (N·m) from gauges sg0..sg5 (counts)."""
        return (self.matrix @ np.asarray(gauges, dtype=float)) * self.scale

    def gauges(self, wrench: Sequence[float]) -> np.ndarray:
        """Inverse of :meth:`wrench` (float gauge counts), for the simulated sensor.

        A product with the inverse computed at calibration, not ``np.linalg.solve`` per call:
        numpy 1.26's OpenBLAS (Ubuntu 24.04's numpy) runs that LAPACK solve on a thread pool
        whose spinning threads, once per 1 kHz cycle in ``sim_firmware``, starve the graph on
        two cores (controller stale events, `make test-jazzy`)."""
        return self._inverse @ (np.asarray(wrench, dtype=float) / self.scale)


class AtiMini45:
    """Host side of the polled ATI: :attr:`force` (N), :attr:`torque` (N·m), :attr:`saturated`."""

    def __init__(self, cmap: CanMap, report: Report) -> None:
        self.cfg = AtiConfig(cmap.devices.get("ati", {}))
        self.poll_spec = cmap.frame("ati_poll")
        self.r0_spec = cmap.frame("ati_reply0")
        self.r1_spec = cmap.frame("ati_reply1")
        base = self.cfg.base_id << 4
        for spec, op in ((self.poll_spec, 0), (self.r0_spec, 0), (self.r1_spec, 1)):
            if spec.id != base | op:
                raise CanMapError(
                    f"frame '{spec.name}': id 0x{spec.id:03X} != (base_id << 4) | "
                    f"{op} = 0x{base | op:03X}"
                )
        self.r0 = FrameCodec(self.r0_spec)
        self.r1 = FrameCodec(self.r1_spec)
        self._report = report
        self.age = AgeCheck(max(self.r0_spec.max_age_cycles, self.r1_spec.max_age_cycles))
        self._pending: tuple[tuple[int | float, ...], int] | None = None
        self._last_r1: tuple[bytes, int] | None = None
        self.outstanding = 0
        self.force: list[float] = [0.0, 0.0, 0.0]
        self.torque: list[float] = [0.0, 0.0, 0.0]
        self.saturated = False
        self.pairs = 0

    def reset(self) -> None:
        """After a fault reset: forget a half pair (outstanding polls stay counted)."""
        self._pending = None

    def polled(self) -> None:
        """The host sent a poll this cycle."""
        self.outstanding = min(self.outstanding + 1, self.age.max_age + 2)

    def on_reply0(self, data: bytes, cycle: int) -> None:
        raw = self.r0.decode_raw(data)
        if self._pending is not None and self._pending[1] == cycle and self._pending[0] == raw:
            self._report(FaultCode.DUPLICATE, "ati", "first reply twice in one cycle")
            return
        self._pending = (raw, cycle)

    def on_reply1(self, data: bytes, cycle: int) -> None:
        raw1 = self.r1.decode_raw(data)
        if self._pending is None:
            if self._last_r1 == (bytes(data), cycle):
                self._report(FaultCode.DUPLICATE, "ati", "second reply twice in one cycle")
            else:
                self._report(FaultCode.REORDERED, "ati", "second reply without a first")
            return
        (status, sg0, sg2, sg4), _ = self._pending
        self._pending = None
        self._last_r1 = (bytes(data), cycle)
        if self.outstanding <= 0:
            self._report(FaultCode.DUPLICATE, "ati", "reply pair without an outstanding poll")
            return
        self.outstanding -= 1
        if not self.cfg.calibrated:
            self._report(
                FaultCode.STARTUP,
                "ati",
                "no calibration (calibration_source: sensor and the start-up read did not run)",
            )
            return
        sg1, sg3, sg5 = raw1
        g = (sg0, sg1, sg2, sg3, sg4, sg5)
        if status != 0:
            self._report(FaultCode.FT_STATUS, "ati", f"status 0x{status:04X}")
        lim = self.cfg.saturation_counts
        self.saturated = any(abs(x) >= lim for x in g)
        if self.saturated:
            self._report(FaultCode.FT_SATURATED, "ati", f"gauges {g} (limit {lim})")
        w = self.cfg.wrench(g).tolist()
        self.force, self.torque = w[:3], w[3:]
        self.pairs += 1
        self.age.fresh(cycle)

    def check(self, cycle: int) -> None:
        if self.age.stale(cycle):
            self._report(
                FaultCode.STALE,
                "ati",
                f"no reply pair for {cycle - self.age.last_cycle} cycles (max {self.age.max_age})",
            )
