"""Fault states of the CAN backend (no ROS import).

Every detected problem becomes a :class:`Fault` (code, source, detail, cycle). The backend
latches faults in a :class:`FaultLatch` until ``reset_faults()``; while any is latched the
backend sends the safe command (motor torque 0, CiA 402 "switched on" without torque, brakes at
the map's safe currents) every cycle and ``read()`` raises :class:`CanFaultError`, which DriverCore
latches as its own fault (``"CanFaultError: <code> <source>: <detail>"``) and answers with its safe
command as well.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum

from bam_msgs_py.param_spec import check_fields, spec

__all__ = ["CanFaultError", "CanFaultLimits", "Fault", "FaultCode", "FaultLatch", "RateLimitedLog"]


@dataclass(frozen=True)
class CanFaultLimits:
    """The CAN backend's fault thresholds: the ``faults`` section of ``config/can_map.yaml``
    (every key there with this default; a test checks it). A map may leave keys out (these
    defaults apply) but not add unknown ones."""

    stall_cycles: int = spec(
        5,
        "host loop: more than this many periods between two cycles -> "
        "LOOP_STALL fault (off in lockstep; 1e9 cycles, 11.6 days at 1 kHz, "
        "= effectively off)",
        unit="cycles",
        range=(1, 1_000_000_000),
    )
    unknown_ids_per_window: int = spec(
        10,
        "unknown-id frames tolerated per window (counted + "
        "rate-limited log); more -> UNKNOWN_ID fault",
        unit="frames",
        range=(0, 1_000_000),
    )
    unknown_window_cycles: int = spec(
        1000, "window of the unknown-id and bus-error counts", unit="cycles", range=(1, 1_000_000)
    )
    bus_errors_per_window: int = spec(
        10,
        "error frames tolerated per window; more -> BUS_ERROR fault (bus-off faults at once)",
        unit="frames",
        range=(0, 1_000_000),
    )
    max_rx_frames_per_cycle: int = spec(
        64,
        "more frames in one cycle than this -> BABBLE fault",
        unit="frames",
        range=(1, 10_000_000),
    )
    log_every: int = spec(
        1000, "rate limit: log the 1st unknown id and then every log_every-th", range=(1, 1_000_000)
    )
    send_timeout_s: float = spec(
        0.001,
        "python-can send timeout (None would block on a full virtual queue)",
        unit="s",
        range=(0.0, 10.0),
    )

    def __post_init__(self) -> None:
        check_fields(self)


class FaultCode(StrEnum):
    """What went wrong (the ``/diagnostics`` key)."""

    WRONG_LENGTH = "wrong_length"  # len(data) differs from the map (dlc ignored)
    UNKNOWN_ID = "unknown_id"  # more unknown-id frames than tolerated per window
    STALE = "stale"  # no fresh rx frame for more than max_age_cycles
    FROZEN = "frozen"  # sequence counter stopped while frames keep coming
    REORDERED = "reordered"  # sequence went backwards / half-pair out of order
    DUPLICATE = "duplicate"  # the same sequence twice in one cycle / extra reply
    OUT_OF_RANGE = "out_of_range"  # a decoded value outside its range, or a jump
    FT_SATURATED = "ft_saturated"  # a gauge near full scale
    FT_STATUS = "ft_status"  # ATI status word != 0
    DEVICE_STATUS = "device_status"  # brake board status bits other than "watchdog"
    BUS_ERROR = "bus_error"  # error frames beyond the tolerated rate
    BUS_OFF = "bus_off"  # controller bus-off
    HEARTBEAT_LOST = "heartbeat_lost"  # CANopen heartbeat of the drive missing
    EMCY = "emcy"  # CANopen emergency message with an error code
    DRIVE_FAULT = "drive_fault"  # CiA 402 statusword reports "fault"
    SEND_FAILED = "send_failed"  # python-can send raised
    LOOP_STALL = "loop_stall"  # the host loop stalled for more than stall_cycles
    BABBLE = "babble"  # more frames per cycle than possible on a sane bus
    STARTUP = "startup"  # start-up configuration failed (SDO abort/timeout,
    # wrong calibration): sticky, reset_faults keeps it


@dataclass(frozen=True, slots=True)
class Fault:
    """One fault: ``code``; ``source`` (device or frame name); ``detail``; host ``cycle``."""

    code: FaultCode
    source: str
    detail: str
    cycle: int

    def __str__(self) -> str:
        return f"{self.code.value} {self.source}: {self.detail} (cycle {self.cycle})"


class CanFaultError(RuntimeError):
    """Raised by ``CanBackend.read()`` while faults are latched; ``faults`` lists them."""

    def __init__(self, faults: list[Fault]) -> None:
        self.faults = list(faults)
        first = faults[0]
        more = f" (+{len(faults) - 1} more)" if len(faults) > 1 else ""
        super().__init__(f"{first}{more}")


class FaultLatch:
    """Latched faults, first one first; one entry per (code, source)."""

    def __init__(self) -> None:
        self._faults: dict[tuple[FaultCode, str], Fault] = {}
        self.counts: dict[str, int] = {}

    def raise_fault(self, code: FaultCode, source: str, detail: str, cycle: int) -> None:
        """Latch a fault (kept once per code and source; counted every time)."""
        self.counts[code.value] = self.counts.get(code.value, 0) + 1
        self._faults.setdefault((code, source), Fault(code, source, detail, cycle))

    @property
    def active(self) -> list[Fault]:
        """Latched faults in the order they occurred."""
        return list(self._faults.values())

    def __bool__(self) -> bool:
        return bool(self._faults)

    def codes(self) -> set[FaultCode]:
        """The latched codes."""
        return {k[0] for k in self._faults}

    def clear(self) -> None:
        """Forget the latched faults (counts stay)."""
        self._faults.clear()


class RateLimitedLog:
    """Logs the 1st event and then every ``every``-th (unknown ids: counted, never a flood)."""

    def __init__(self, logger: logging.Logger, every: int) -> None:
        self.logger = logger
        self.every = max(1, int(every))
        self.count = 0

    def event(self, msg: str, *args: object) -> None:
        self.count += 1
        if self.count == 1 or self.count % self.every == 0:
            self.logger.warning(msg + " (%d so far)", *args, self.count)
