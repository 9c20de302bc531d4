"""CanBackend: the DriverCore ``Backend`` protocol over one or more python-can buses (no ROS
import). The interface is whatever the bus factory builds — ``virtual`` in unit tests,
``remote``/``socketcand`` on loopback across processes, ``socketcan`` on the lab PC.

Construction (what the driver node does for ``backend: can``)::

    backend = CanBackend.from_config("config/can_map.yaml")            # buses from the map
    backend = CanBackend.from_config(path, bus_factory=my_factory)     # my_factory(name, kwargs)
    core = DriverCore(backend, params)

One cycle (DriverCore calls apply → advance → read):

- ``apply(cmd)`` (a second call before ``read()`` only resends RPDO1 and ``brake_cmd``, as
  DriverCore does with its safe command when a fault appears): loop-stall check on the clock;
  encode and send RPDO1 (controlword, target torque), ``brake_cmd`` (LUT currents), SYNC, the
  ATI poll, and the host heartbeat / NMT start when due. While faults are latched the safe
  frames go out instead (0 N·m, controlword 0x07, the map's safe brake currents) — every
  cycle, whatever the command.
- ``advance(dt)``: calls ``on_advance(dt)`` if given (the in-process simulated firmware); real
  hardware: nothing.
- ``read()``: drain every bus without blocking, dispatch by (channel, id, actual data length),
  run the age/heartbeat checks, and raise :class:`CanFaultError` while any fault is latched; else a
  :class:`RawSample` (encoder positions, F/T, brake currents + motor current).

Lockstep (``lockstep=True``; the driver's ``lockstep`` mode against ``sim_firmware
--sync-clocked``, whose plant steps once per SYNC): ``read()`` also *waits* (at most
``reply_timeout_s`` of wall time, counted in ``sync_timeouts``) until this cycle's encoder frame
and ATI reply pair are in, so every sample answers this cycle's SYNC and poll — the same
sequence as a SimBackend stepped by the same commands, however slowly the processes run. The
host-stall check is off in lockstep (the host's cycles are simulated time and cannot stall).

Start-up (:mod:`bam_driver.can.startup`): before the first cycle :meth:`start` configures the
drive by SDO (NMT pre-operational, the map's ``devices.motor.startup_sdo``: mode 10, cycle period,
heartbeats, abort-connection option, rated torque) and reads the ATI calibration from the sensor
(``devices.ati.calibration_source: sensor``). ``from_config`` backends run it on their first
``apply`` (``startup=True``; or call :meth:`start` earlier); a backend built directly runs it only
when :meth:`start` is called (tests of the cyclic frames skip it). A failure raises
:class:`~bam_driver.can.startup.CanStartupError` from :meth:`start` and latches a sticky
``startup`` fault (``reset_faults`` keeps it): safe frames only, never motor output.

Faults (:mod:`bam_driver.can.faults`; thresholds: the map's ``faults`` section, validated as
:class:`~bam_driver.can.faults.CanFaultLimits`, ``fault_limits`` / ``limits``): :meth:`faults`
lists them, :meth:`reset_faults` clears them (and sends a CiA 402 fault reset if the drive is in
fault). ``counters`` counts frames, unknown ids, error frames, lost sequence numbers.

The buses are opened by :mod:`bam_driver.can.buses`; the start-up's SDO and ATI sequence is
:mod:`bam_driver.can.startup` (its validated settings: :mod:`bam_driver.can.startup_config`).
Over 500 lines because :class:`CanBackend` is one cycle over one shared state: ``apply``,
``read``'s drain, dispatch and lockstep reply wait, the fault latch and the start-up hooks all
read and write the same per-cycle counters, devices and latch; what stands apart (opening the
buses, the start-up sequence and its settings) lives in the modules above.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import can
import numpy as np
from numpy.typing import NDArray

from bam_driver.backends import RawSample
from bam_driver.brake_lut import BrakeLut, BrakeLutParams
from bam_driver.can.ati import AtiMini45
from bam_driver.can.brake_board import BrakeBoard
from bam_driver.can.buses import (
    CAN_ERR_BUSOFF,
    BusFactory,
    default_bus_factory,
    open_buses,
    override_bus_factory,
)
from bam_driver.can.codec import LengthError
from bam_driver.can.encoders import EncoderBoard
from bam_driver.can.faulhaber import FaulhaberDrive
from bam_driver.can.faults import (
    CanFaultError,
    CanFaultLimits,
    Fault,
    FaultCode,
    FaultLatch,
    RateLimitedLog,
)
from bam_driver.can.frame_map import CanMap, load_can_map
from bam_driver.can.startup import CanStartupError, run_startup
from bam_driver.can.startup_config import AtiStartupConfig, MotorStartupConfig
from bam_msgs_py.settings import build, to_dict

__all__ = ["CanBackend", "from_node_settings"]

log = logging.getLogger("bam_driver.can")


class CanBackend:
    """The real device (or the simulated firmware) over CAN; module docstring.

    ``ft_tared`` (:class:`bam_driver.driver_core.Backend`): False, the ATI's readings carry a
    bias until the driver's ~/tare; True only for sim_firmware's bias-free sensor (node setting
    ``can_ft_bias_free``)."""

    ft_tared = False

    def __init__(
        self,
        cmap: CanMap,
        buses: Mapping[str, can.BusABC],
        clock_ns: Callable[[], int] = time.monotonic_ns,
        on_advance: Callable[[float], None] | None = None,
        own_buses: bool = False,
        lockstep: bool = False,
        reply_timeout_s: float = 1.0,
        startup: bool = False,
        brake_lut: BrakeLutParams | None = None,
    ) -> None:
        missing = set(cmap.channels) - set(buses)
        if missing:
            raise ValueError(f"no bus for channel(s) {sorted(missing)}")
        self.cmap = cmap
        self.buses = dict(buses)
        self._own = own_buses
        self.clock_ns = clock_ns
        self.on_advance = on_advance
        self.fault_limits = build(CanFaultLimits, cmap.faults, prefix="faults")
        self.limits: dict[str, Any] = to_dict(self.fault_limits)
        self._period_ns = 1e9 / cmap.rate_hz
        self.latch = FaultLatch()
        self.cycle = 0
        rep = self._report
        self.encoders = EncoderBoard(cmap, rep)
        self.brakes = BrakeBoard(cmap, rep, BrakeLut(brake_lut))
        self.ati = AtiMini45(cmap, rep)
        self.motor = FaulhaberDrive(cmap, rep)
        fr = cmap.frames
        self._tx = {
            n: (fr[n].channel, fr[n].id)
            for n in ("sync", "motor_rpdo1", "brake_cmd", "ati_poll", "host_heartbeat", "nmt")
        }
        self._rx: dict[tuple[str, int], dict[int, Callable[[bytes, int], None]]] = {}
        handlers = {
            "encoders": self.encoders.on_frame,
            "brake_status": self.brakes.on_frame,
            "ati_reply0": self.ati.on_reply0,
            "ati_reply1": self.ati.on_reply1,
            "motor_tpdo1": self.motor.on_tpdo,
            "motor_heartbeat": self.motor.on_heartbeat,
            "motor_emcy": self.motor.on_emcy,
        }
        self._enc_handler = handlers["encoders"]
        self._ati_handler = handlers["ati_reply1"]
        for name, h in handlers.items():
            s = fr[name]
            self._rx.setdefault((s.channel, s.id), {})[s.length] = h
        self._unknown_log = RateLimitedLog(log, self.fault_limits.log_every)
        self._unknown_window: list[int] = []
        self._error_window: list[int] = []
        self.counters: dict[str, int] = {
            "rx_frames": 0,
            "tx_frames": 0,
            "unknown_ids": 0,
            "error_frames": 0,
            "wrong_length": 0,
            "send_failures": 0,
            "stalls": 0,
            "discarded_at_start": 0,
        }
        self.counters["sync_timeouts"] = 0
        self.lockstep = bool(lockstep)
        self._arrived_enc = 0  # lockstep: encoder frames / ATI second replies received
        self._arrived_ati = 0
        self._polls_sent = 0
        self._silent = False
        if not reply_timeout_s > 0.0:
            raise ValueError(f"reply_timeout_s must be > 0, got {reply_timeout_s!r}")
        self.reply_timeout_s = float(reply_timeout_s)
        self._last_apply_ns: int | None = None
        self._applied = False
        self._closed = False
        self.startup_motor = MotorStartupConfig(cmap)  # validates devices.motor.startup_sdo
        self.startup_ati = AtiStartupConfig(cmap, self.ati.cfg)
        self._startup_pending = bool(startup)
        self._started = False
        self.startup_error: CanStartupError | None = None
        self.startup_info: dict[str, Any] = {}

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(
        cls,
        can_map_path: str | Path | None = None,
        bus_factory: BusFactory | None = None,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        on_advance: Callable[[float], None] | None = None,
        fault_overrides: Mapping[str, Any] | None = None,
        lockstep: bool = False,
        reply_timeout_s: float = 1.0,
        startup: bool = True,
        brake_lut: BrakeLutParams | None = None,
    ) -> CanBackend:
        """Load and validate the frame map (default ``config/can_map.yaml``), open one bus per
        channel with ``bus_factory(name, kwargs)`` (default :func:`default_bus_factory`:
        ``can.Bus(**kwargs)``), and build the backend. The buses are closed by :meth:`close`.
        A channel that cannot be opened raises :class:`~bam_driver.can.buses.CanBusError` (one
        line: which channel, its interface and channel, why), after closing the ones already
        open (:func:`~bam_driver.can.buses.open_buses`).
        ``fault_overrides`` replaces keys of the map's ``faults`` section; ``lockstep`` and
        ``reply_timeout_s`` (s): module docstring; ``startup``: run :meth:`start` on the first
        ``apply`` (default; False only for tests without a device); ``brake_lut``: the driver's
        torque → current table (:mod:`bam_driver.brake_lut`; default ``config/driver.yaml``'s)."""
        cmap = load_can_map(can_map_path)
        if fault_overrides:
            from dataclasses import replace

            cmap = replace(cmap, faults={**cmap.faults, **fault_overrides})
        return cls(
            cmap,
            open_buses(cmap, bus_factory or default_bus_factory),
            clock_ns=clock_ns,
            on_advance=on_advance,
            own_buses=True,
            lockstep=lockstep,
            reply_timeout_s=reply_timeout_s,
            startup=startup,
            brake_lut=brake_lut,
        )

    # ------------------------------------------------------------------ faults
    def _report(self, code: FaultCode, source: str, detail: str) -> None:
        if not self.latch:
            log.error("CAN fault %s %s: %s (cycle %d)", code.value, source, detail, self.cycle)
        self.latch.raise_fault(code, source, detail, self.cycle)

    def faults(self) -> list[Fault]:
        """Latched faults, first first (empty when healthy)."""
        return self.latch.active

    def reset_faults(self) -> None:
        """Clear the latched faults; the drive gets a CiA 402 fault reset if it is in fault.
        A condition that persists latches again on the next cycle. After a failed start-up the
        whole start-up runs again first (e.g. the drive was powered on late); only if it now
        succeeds can the ``startup`` fault clear — until then it stays latched (no output)."""
        if self.startup_error is not None:
            self._retry_startup()
        self.latch.clear()
        if self.startup_error is not None:  # sticky: a failed start-up never allows output
            self._report(FaultCode.STARTUP, self.startup_error.device, str(self.startup_error))
        for dev in (self.encoders, self.brakes, self.ati):
            dev.reset()
        self.motor.request_fault_reset()
        self._last_apply_ns = None

    # ------------------------------------------------------------------ start-up
    def start(self) -> dict[str, Any]:
        """Run the start-up configuration once, before the first cycle (module docstring;
        :func:`bam_driver.can.startup.run_startup`). Returns what was read (``startup_info``).
        Raises :class:`CanStartupError` (and latches the sticky ``startup`` fault) on failure;
        a second call returns the first result or raises the first error again."""
        if self.startup_error is not None:
            raise self.startup_error
        if self._started:
            return self.startup_info
        if self.cycle > 0:
            raise RuntimeError("CanBackend.start() must run before the first cycle")
        exc = self._run_startup()
        if exc is not None:
            self._report(FaultCode.STARTUP, exc.device, str(exc))
            raise exc
        log.info("CAN start-up done: %s", self.startup_info)
        return self.startup_info

    def _run_startup(self) -> CanStartupError | None:
        """One run of the start-up sequence; the error (also kept in ``startup_error``)."""
        self._startup_pending = False
        self._started = True
        try:
            self.startup_info = run_startup(self, self.startup_motor, self.startup_ati)
        except CanStartupError as exc:
            self.startup_error = exc
            return exc
        self.startup_error = None
        return None

    def _retry_startup(self) -> None:
        """Run the start-up again after a failure (between two cycles; the drive then needs
        its NMT start again). Success clears ``startup_error``; a new failure replaces it."""
        exc = self._run_startup()
        if exc is not None:
            log.error("CAN start-up retry failed: %s", exc)
            return
        self.motor.need_nmt_start = True
        log.info("CAN start-up retry done: %s", self.startup_info)

    def _start_if_pending(self) -> None:
        """``from_config`` backends: the start-up on the first ``apply`` (a failure is the
        latched ``startup`` fault; this cycle and every later one sends the safe frames)."""
        if self._startup_pending:
            with contextlib.suppress(CanStartupError):  # latched; logged by _report
                self.start()

    # ------------------------------------------------------------------ Backend protocol
    def _send(self, name: str, data: bytes) -> None:
        ch, fid = self._tx[name]
        msg = can.Message(arbitration_id=fid, data=data, is_extended_id=False)
        try:
            self.buses[ch].send(msg, timeout=self.limits["send_timeout_s"])
            self.counters["tx_frames"] += 1
        except (can.CanError, OSError) as exc:  # BrokenPipeError of a dead socketcand peer too
            self.counters["send_failures"] += 1
            self._report(FaultCode.SEND_FAILED, name, f"{type(exc).__name__}: {exc}")

    def apply(self, command: NDArray[np.float64] | list[float]) -> None:
        """Send this cycle's frames for the (4,) command (N·m; brakes ≥ 0, motor signed)."""
        if self._closed:
            raise RuntimeError("CanBackend is closed")
        c = command.tolist() if isinstance(command, np.ndarray) else list(command)
        if len(c) != 4:
            raise ValueError(f"command must have 4 values, got {len(c)}")
        self._start_if_pending()
        live = not self.latch
        if self._applied:
            # a second apply in the same cycle (DriverCore's best-effort safe command after a
            # fault): resend the command frames only, no new cycle, SYNC or poll
            self._send("motor_rpdo1", self.motor.rpdo_payload(float(c[3]) if live else None))
            self._send("brake_cmd", self.brakes.command_payload(c[:3] if live else None))
            return
        self._applied = True
        if self.cycle == 0:
            self._drain_backlog()
        self.cycle += 1
        now = self.clock_ns()
        if self._last_apply_ns is not None and not self.lockstep:
            gap = (now - self._last_apply_ns) / self._period_ns
            if gap > self.limits["stall_cycles"]:
                self.counters["stalls"] += 1
                self._report(
                    FaultCode.LOOP_STALL,
                    "host",
                    f"{gap:.1f} cycles since the last one (max {self.limits['stall_cycles']})",
                )
        self._last_apply_ns = now
        live = not self.latch
        if self.motor.need_nmt_start:
            self._send("nmt", self.motor.nmt_start_payload())
        self._send("motor_rpdo1", self.motor.rpdo_payload(float(c[3]) if live else None))
        self._send("brake_cmd", self.brakes.command_payload(c[:3] if live else None))
        self._send("sync", b"")
        self._send("ati_poll", b"")
        self._polls_sent += 1
        self.ati.polled()
        if self.cycle % self.motor.hb_period == 1 or self.motor.hb_period == 1:
            self._send("host_heartbeat", self.motor.heartbeat_payload())

    def _drain_backlog(self) -> None:
        """Before the first cycle: discard what a running device sent between the buses being
        opened and now (not this host's cycle; it would read as babble or stale data)."""
        for bus in self.buses.values():
            for _ in range(100_000):
                try:
                    if bus.recv(0.0) is None:
                        break
                except (can.CanError, OSError):
                    break
                self.counters["discarded_at_start"] += 1

    def advance(self, dt_s: float) -> None:
        """In-process simulated firmware: ``on_advance(dt_s)``; hardware: nothing."""
        if self.on_advance is not None:
            self.on_advance(dt_s)

    def read(self) -> RawSample:
        """Drain the buses, run the checks; :class:`CanFaultError` while faults are latched."""
        cyc = self.cycle
        self._applied = False
        n = sum(self._drain(ch, bus, cyc) for ch, bus in self.buses.items())
        if self.lockstep:
            n += self._await_replies(cyc)
        self.counters["rx_frames"] += n
        if n > self.limits["max_rx_frames_per_cycle"]:
            self._report(
                FaultCode.BABBLE,
                "bus",
                f"{n} frames in one cycle (max {self.limits['max_rx_frames_per_cycle']})",
            )
        self.encoders.check(cyc)
        self.brakes.check(cyc)
        self.ati.check(cyc)
        self.motor.check(cyc)
        if self.latch:
            raise CanFaultError(self.latch.active)
        return RawSample(
            list(self.encoders.position),
            list(self.ati.force),
            list(self.ati.torque),
            self.ati.saturated,
            [*self.brakes.currents, self.motor.current_a],
        )

    def _drain(self, ch: str, bus: can.BusABC, cyc: int, first_timeout_s: float = 0.0) -> int:
        """Dispatch what ``bus`` has (the first receive may wait ``first_timeout_s``); count."""
        n = 0
        timeout = first_timeout_s
        while True:
            try:
                msg = bus.recv(timeout)
            except (can.CanError, OSError) as exc:
                self._report(FaultCode.BUS_ERROR, ch, f"receive: {type(exc).__name__}: {exc}")
                return n
            if msg is None:
                return n
            timeout = 0.0
            n += 1
            self._dispatch(ch, msg, cyc)

    def _await_replies(self, cyc: int) -> int:
        """Lockstep: wait until an encoder frame has arrived for every SYNC sent and an ATI
        reply pair for every poll (accepted or not: a fault is the checks' business), at most
        ``reply_timeout_s`` (counted in ``sync_timeouts``). After a timeout the device counts
        as silent and later cycles do not wait until it answers in full again (a dead device
        must not slow the safe state down to one cycle per timeout)."""
        enc_ch = self.encoders.spec.channel
        ati_ch = self.ati.r1_spec.channel
        deadline = time.monotonic() + (0.0 if self._silent else self.reply_timeout_s)
        n = 0
        while True:
            missing = [
                ch
                for ch, got, want in (
                    (enc_ch, self._arrived_enc, self.cycle),
                    (ati_ch, self._arrived_ati, self._polls_sent),
                )
                if got < want
            ]
            if not missing:
                self._silent = False
                return n
            left = deadline - time.monotonic()
            if left <= 0.0:
                if not self._silent:
                    self.counters["sync_timeouts"] += 1
                    log.warning(
                        "lockstep: no full reply to cycle %d within %.3f s; not "
                        "waiting again until the device answers",
                        cyc,
                        self.reply_timeout_s,
                    )
                self._silent = True
                return n
            n += self._drain(missing[0], self.buses[missing[0]], cyc, min(left, 0.005))
            for ch, bus in self.buses.items():
                if ch != missing[0]:
                    n += self._drain(ch, bus, cyc)

    def _window(self, events: list[int], cyc: int) -> int:
        w = self.limits["unknown_window_cycles"]
        events.append(cyc)
        while events and events[0] <= cyc - w:
            events.pop(0)
        return len(events)

    def _dispatch(self, ch: str, msg: can.Message, cyc: int) -> None:
        if msg.is_error_frame:
            self.counters["error_frames"] += 1
            if msg.arbitration_id & CAN_ERR_BUSOFF:
                self._report(FaultCode.BUS_OFF, ch, f"error frame 0x{msg.arbitration_id:X}")
            elif self._window(self._error_window, cyc) > self.limits["bus_errors_per_window"]:
                self._report(
                    FaultCode.BUS_ERROR,
                    ch,
                    f"{len(self._error_window)} error frames "
                    f"in {self.limits['unknown_window_cycles']} cycles",
                )
            return
        by_len = self._rx.get((ch, msg.arbitration_id)) if not msg.is_extended_id else None
        if by_len is None:
            self.counters["unknown_ids"] += 1
            self._unknown_log.event("unknown CAN id 0x%X on %s", msg.arbitration_id, ch)
            if self._window(self._unknown_window, cyc) > self.limits["unknown_ids_per_window"]:
                self._report(
                    FaultCode.UNKNOWN_ID,
                    ch,
                    f"{len(self._unknown_window)} unknown-id "
                    f"frames in {self.limits['unknown_window_cycles']} cycles (last "
                    f"0x{msg.arbitration_id:X})",
                )
            return
        data = bytes(msg.data)  # the actual length, never msg.dlc
        handler = by_len.get(len(data))
        if handler is None:
            self.counters["wrong_length"] += 1
            self._report(
                FaultCode.WRONG_LENGTH,
                f"0x{msg.arbitration_id:03X}",
                f"{len(data)} data bytes (dlc {msg.dlc}); the map has {sorted(by_len)}",
            )
            return
        if handler == self._enc_handler:
            self._arrived_enc += 1
        elif handler == self._ati_handler:
            self._arrived_ati += 1
        try:
            handler(data, cyc)
        except LengthError as exc:  # pragma: no cover - guarded by the length dispatch
            self._report(FaultCode.WRONG_LENGTH, f"0x{msg.arbitration_id:03X}", str(exc))

    def close(self) -> None:
        """Send the safe frames once (motor 0, safe brake currents) and shut down own buses."""
        if self._closed:
            return
        try:
            self._send("motor_rpdo1", self.motor.rpdo_payload(None))
            self._send("brake_cmd", self.brakes.command_payload(None))
        finally:
            self._closed = True
            if self._own:
                for b in self.buses.values():
                    b.shutdown()


def from_node_settings(settings: Any, log: Callable[[str], None] | None = None) -> CanBackend:
    """The driver's ``backend: can`` (entry point ``bam_driver.backends``): a CanBackend over the
    map ``settings.can_map`` ('' = config/can_map.yaml) with the node's bus overrides —
    ``can_interface`` for every channel, ``can_channel_main`` / ``can_channel_ft`` (a
    ``socketcand://HOST:PORT/CHANNEL`` channel selects the socketcand interface),
    ``can_stall_cycles`` (0 = the map's), ``lockstep`` and ``can_reply_timeout_s``;
    ``can_ft_bias_free`` sets :attr:`CanBackend.ft_tared`. ``log`` receives one line per bus
    opened. A bus that cannot be opened raises :class:`~bam_driver.can.buses.CanBusError`."""
    factory = override_bus_factory(
        settings.can_interface,
        {"main": settings.can_channel_main, "ft": settings.can_channel_ft},
        log,
    )
    overrides = {"stall_cycles": settings.can_stall_cycles} if settings.can_stall_cycles else None
    backend = CanBackend.from_config(
        settings.can_map or None,
        bus_factory=factory,
        fault_overrides=overrides,
        lockstep=settings.lockstep,
        reply_timeout_s=settings.can_reply_timeout_s,
        brake_lut=settings.brake_lut,
    )
    backend.ft_tared = bool(settings.can_ft_bias_free)
    return backend
