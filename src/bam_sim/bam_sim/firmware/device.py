"""Simulated firmware: the device side of every frame in the map, with the simulated BAM behind
it and a fault-injection API (no ROS import). The device model only; it speaks through any
python-can buses it is given.

Nodes (one :meth:`SimulatedFirmware.step` = one firmware cycle of ``dt`` s):

- brake board: ``brake_cmd`` → coil currents (A) → the simulated brakes, whose current → torque
  truth is ``plant.brake`` (:mod:`bam_sim.brake`); its own watchdog drops every
  coil to 0 A after ``devices.brake_board.watchdog_cycles`` cycles without a command (status
  bit 0 set); ``brake_status`` every ``period_cycles`` with measured currents and a sequence;
- Faulhaber drive: NMT (pre-operational until "start", again after "enter pre-operational"),
  an expedited SDO server on its object dictionary (:mod:`bam_sim.firmware.configuration`: the
  host's start-up writes mode 10, heartbeats, cycle period; ``assume_configured=False`` starts
  it unconfigured), CiA 402 state machine driven by the controlword of RPDO1, applied on SYNC
  (transmission type 1), cyclic synchronous torque (enable operation only while 0x6060 = 10),
  TPDO1 after each SYNC, heartbeat every ``heartbeat_period_cycles``,
  heartbeat consumer of the host (timeout ``heartbeat_timeout_cycles``: fault, torque 0, EMCY
  0x8130 — the 0x1016/0x6007 behaviour);
- encoder board: 16-bit wrapped counts of the simulated encoders, sequence counter;
- ATI Mini45: answers each ``base|0x0`` poll with the two reply frames; gauges = C⁻¹ · wrench
  counts, status 0x4000 when the simulated sensor saturates (assumed bit; confirm); answers
  READ_MATRIX / READ_COUNTSPERU / serial / firmware requests from the map's calibration.

The plant is a :class:`bam_sim.backend.SimBackend` (operator model included), so for the
same seed the readings equal SimBackend's up to the frames' quantization.

Fault injection (each acts on the firmware's outgoing frames or state): :meth:`drop`,
:meth:`delay`, :meth:`duplicate`, :meth:`corrupt_length`, :meth:`freeze`, :meth:`jump`,
:meth:`saturate`, :meth:`emcy`, :meth:`stop_heartbeat`, :meth:`bus_off`,
:meth:`unknown_ids`, :meth:`babble`; start-up: :meth:`sdo_abort`, :meth:`sdo_no_answer`,
:meth:`sdo_value`, :meth:`ati_wrong_row`.

Two clocks:

- **wall-clocked** (default; :meth:`SimulatedFirmware.step` per tick of the map's rate): like the
  real device, the physics and every watchdog run on the firmware's own clock, whatever the host
  does; the frames of a tick are answered at its end.
- **SYNC-clocked** (``sync_clocked = True``, ``sim_firmware --sync-clocked``; for the driver's
  lockstep mode): one firmware cycle per SYNC received — RPDO and brake command applied, plant
  stepped by 1/rate_hz, TPDO, encoder and brake-status frames sent — and the n-th ATI poll is
  answered with the sample of the n-th SYNC (held if it overtook its SYNC on the other channel).
  Watchdogs and heartbeats count these cycles, so the device is a pure function of the frame
  stream: simulated time stands still while the host does (a killed host freezes the simulated
  world; the watchdog drills run wall-clocked). Deterministic for a seed however the processes
  are scheduled, which is what makes ``backend: can`` comparable with ``backend: sim``.

The firmware in its own process (``sim_firmware``): :mod:`bam_sim.firmware.cli`; its JSON control
channel (status and the injections from another process): :mod:`bam_sim.firmware.control`.

Over 500 lines because :class:`SimulatedFirmware` is one device model over one state: the four
nodes' frame handling, the two clocks' cycle and the fault injections all act on the same
outgoing-frame queues, watchdog counters and plant; the parts that stand apart (the drive's
object dictionary and the ATI calibration: :mod:`bam_sim.firmware.configuration`; the
transports; the CLI; the control channel) are modules of their own.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Mapping
from typing import Any

import can

from bam_driver.can.ati import AtiConfig
from bam_driver.can.buses import CAN_ERR_BUSOFF
from bam_driver.can.codec import FrameCodec
from bam_driver.can.faulhaber import CW_FAULT_RESET, NMT_OPERATIONAL, NMT_PRE_OPERATIONAL, NMT_START
from bam_driver.can.faulhaber import Cia402State as S
from bam_driver.can.frame_map import CanMap
from bam_driver.can.startup import NMT_ENTER_PRE_OPERATIONAL
from bam_sim.firmware.configuration import (
    ATI_REQUESTS,
    CIA402_CST,
    SimulatedAtiCalibration,
    SimulatedDriveOd,
)

__all__ = ["SimulatedFirmware"]

_STATUSWORD = {
    S.SWITCH_ON_DISABLED: 0x0040,
    S.READY: 0x0031,
    S.SWITCHED_ON: 0x0033,
    S.ENABLED: 0x0037,
    S.FAULT: 0x0008,
}
EMCY_HEARTBEAT = 0x8130
_SYNC_FIFO = 16
"""SYNC-clocked: samples kept for polls that have not arrived yet (and polls for SYNCs)."""
ATI_STATUS_SATURATED = 0x4000


class SimulatedFirmware:
    """Device side of the map over python-can buses (one per channel), module docstring.

    ``sim``: the plant (a SimBackend); default ``SimBackend(load_sim_params(), seed)``.
    ``on_event(dict)`` receives watchdog/heartbeat events (also kept in :attr:`events`)."""

    def __init__(
        self,
        cmap: CanMap,
        buses: Mapping[str, can.BusABC],
        sim: Any = None,
        seed: int = 0,
        on_event: Callable[[dict[str, Any]], None] | None = None,
        assume_configured: bool = True,
    ) -> None:
        if sim is None:
            from bam_sim.backend import SimBackend
            from bam_sim.params import load_sim_params

            sim = SimBackend(load_sim_params(), seed)
        self.sim = sim
        self.cmap = cmap
        self.buses = dict(buses)
        self.on_event = on_event
        self.events: list[dict[str, Any]] = []
        self.cycle = 0
        fr = cmap.frames
        self.codec = {n: FrameCodec(s) for n, s in fr.items()}
        self._by_id = {(s.channel, s.id): n for n, s in fr.items() if s.direction == "tx"}
        dev = cmap.devices
        self.enc_cpu = [float(x) for x in dev["encoders"]["counts_per_unit"]]
        self.watchdog_cycles = int(dev["brake_board"]["watchdog_cycles"])
        self.ati = AtiConfig(dev["ati"])
        m = dev["motor"]
        self.node_id = int(m["node_id"])
        self.hb_period = int(m["heartbeat_period_cycles"])
        self.hb_timeout = int(m["heartbeat_timeout_cycles"])
        # brake board
        self.setpoints_a = [0.0, 0.0, 0.0]
        self.last_brake_cmd_cycle: int | None = None
        self.brake_tripped = False
        self._brake_seq = 0
        # drive
        self.nmt_state = NMT_PRE_OPERATIONAL
        self.state = S.SWITCH_ON_DISABLED
        self._cw = 0
        self._pending_rpdo: tuple[int, float] | None = None
        self.target_torque_nm = 0.0
        self.last_host_hb_cycle: int | None = None
        self._sync = False
        # encoders / ati
        self._enc_seq = 0
        self._polls = 0
        # injection state
        self._drop: dict[str, int] = defaultdict(int)
        self._dup: dict[str, int] = defaultdict(int)
        self._freeze: dict[str, int] = defaultdict(int)
        self._delay: dict[str, int] = {}
        self._corrupt: dict[str, list[int]] = {}
        self._held: list[tuple[int, str, can.Message]] = []
        self._last_sent: dict[str, can.Message] = {}
        self._jump = [0, 0, 0]
        self._saturate = 0
        self._hb_stopped = False
        self._bus_off: set[str] = set()
        self._babble: dict[str, tuple[int, int]] = {}
        self._babble_id = 0x001
        self._unknown: list[tuple[str, int]] = []
        self._lock = threading.Lock()
        self.hold_until_host = False
        """Plant time stands still (device at rest at q0) until the first brake_cmd arrives."""
        self.sync_clocked = False
        """One firmware cycle per SYNC received instead of per wall-clock tick (module doc)."""
        self._sync_samples: deque[Any] = deque(maxlen=_SYNC_FIFO)
        self._polls_waiting = 0
        # start-up (bam_sim.firmware.configuration): the drive's SDO server, the ATI's calibration
        self.od = SimulatedDriveOd(cmap, assume_configured)
        self.od.dynamic[(0x6041, 0)] = lambda: _STATUSWORD.get(self.state, 0)
        self.od.on_write = self._on_sdo_write
        self.ati_startup = SimulatedAtiCalibration(self.ati)

    # ------------------------------------------------------------------ injection API
    def drop(self, frame: str, cycles: int = 1) -> None:
        """Do not send the next ``cycles`` instances of ``frame``."""
        self._drop[self._check(frame)] += cycles

    def delay(self, frame: str, cycles: int) -> None:
        """Hold the next instance of ``frame`` for ``cycles`` cycles (later ones overtake it)."""
        self._delay[self._check(frame)] = cycles

    def duplicate(self, frame: str, count: int = 1) -> None:
        """Send the next ``count`` instances of ``frame`` twice."""
        self._dup[self._check(frame)] += count

    def corrupt_length(self, frame: str, length: int, count: int = 1) -> None:
        """Send the next ``count`` instances with ``length`` data bytes (dlc left as mapped)."""
        self._corrupt[self._check(frame)] = [length, count]

    def freeze(self, frame: str, cycles: int) -> None:
        """Repeat the last sent instance of ``frame`` verbatim (same sequence) ``cycles`` times."""
        self._freeze[self._check(frame)] += cycles

    def jump(self, joint: int, counts: int) -> None:
        """Offset encoder ``joint`` (0 yaw, 1 pitch, 2 linear) by ``counts`` from now on."""
        self._jump[joint] += counts

    def saturate(self, cycles: int = 1) -> None:
        """Report full-scale gauges (32767) for ``cycles`` replies."""
        self._saturate += cycles

    def emcy(self, code: int = 0x2310, register: int = 0x03) -> None:
        """The drive signals an emergency (default 0x2310 continuous over-current) and faults."""
        self._enter_fault(code, register)

    def stop_heartbeat(self, stopped: bool = True) -> None:
        """Stop (or resume) the drive's heartbeat."""
        self._hb_stopped = stopped

    def bus_off(self, channel: str = "main") -> None:
        """The firmware's controller on ``channel`` goes bus-off: one error frame, then silence."""
        self._bus_off.add(channel)
        err = can.Message(
            arbitration_id=CAN_ERR_BUSOFF,
            is_error_frame=True,
            dlc=8,
            data=bytes(8),
            is_extended_id=False,
        )
        self.buses[channel].send(err, timeout=0.1)

    def unknown_ids(self, n: int = 1, fid: int = 0x7E5, channel: str = "main") -> None:
        """Send ``n`` frames with an id that is not in the map."""
        self._unknown += [(channel, fid)] * n

    def babble(
        self, channel: str = "main", frames_per_cycle: int = 200, cycles: int = 1, fid: int = 0x001
    ) -> None:
        """Flood ``channel`` with high-priority frames (a babbling node)."""
        self._babble[channel] = (frames_per_cycle, cycles)
        self._babble_id = fid

    def sdo_abort(self, index: int, code: int = 0x08000000) -> None:
        """The drive answers every SDO request to ``index`` with abort ``code`` (CiA 301)."""
        self.od.aborts[int(index)] = int(code)

    def sdo_no_answer(self, index: int | None = None) -> None:
        """The drive does not answer SDO requests to ``index`` (None: to any index)."""
        if index is None:
            self.od.silent_all = True
        else:
            self.od.silent.add(int(index))

    def sdo_value(self, index: int, subindex: int, value: int) -> None:
        """SDO reads of ``index``:``subindex`` answer ``value`` (e.g. 0x6061, 0x6076)."""
        self.od.overrides[(int(index), int(subindex))] = int(value)

    def ati_wrong_row(self, row: int, delta: float = 0.01, entry: int | None = None) -> None:
        """READ_MATRIX reports row ``row`` off by ``delta`` (every entry, or only ``entry``)."""
        if entry is None:
            self.ati_startup.row_offsets[row] += delta
        else:
            self.ati_startup.row_offsets[row, entry] += delta

    def _check(self, frame: str) -> str:
        spec = self.cmap.frame(frame)
        if spec.direction != "rx":
            raise ValueError(f"{frame} is not sent by the device")
        return frame

    def _event(self, kind: str, **kw: Any) -> None:
        ev = {"event": kind, "cycle": self.cycle, **kw}
        self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)

    # ------------------------------------------------------------------ sending
    def _out(self, name: str, data: bytes) -> None:
        spec = self.cmap.frames[name]
        if spec.channel in self._bus_off:
            return
        if self._drop[name] > 0:
            self._drop[name] -= 1
            return
        msg = can.Message(arbitration_id=spec.id, data=data, is_extended_id=False)
        if self._freeze[name] > 0 and name in self._last_sent:
            self._freeze[name] -= 1
            msg = self._last_sent[name]
        self._last_sent[name] = msg
        if name in self._corrupt:
            length, count = self._corrupt[name]
            msg = can.Message(
                arbitration_id=spec.id,
                dlc=spec.length,
                is_extended_id=False,
                data=(bytes(data) + bytes(8))[:length],
            )
            if count <= 1:
                del self._corrupt[name]
            else:
                self._corrupt[name][1] = count - 1
        if name in self._delay:
            self._held.append((self.cycle + self._delay.pop(name), spec.channel, msg))
            return
        self._send(spec.channel, msg)
        if self._dup[name] > 0:
            self._dup[name] -= 1
            self._send(spec.channel, msg)

    def _send(self, channel: str, msg: can.Message) -> None:
        with contextlib.suppress(can.CanError):  # a full/vanished listener: the device goes on
            self.buses[channel].send(msg, timeout=0.01)

    # ------------------------------------------------------------------ receiving
    def _receive(self) -> None:
        for ch, bus in self.buses.items():
            while (msg := bus.recv(0.0)) is not None:
                self._dispatch(ch, msg)

    def _dispatch(self, ch: str, msg: can.Message) -> None:
        if msg.is_error_frame:
            return
        name = self._by_id.get((ch, msg.arbitration_id))
        if name is None:
            return
        data = bytes(msg.data)
        if len(data) != self.cmap.frames[name].length:
            return  # a real node discards malformed frames
        self._on(name, data)

    def _on(self, name: str, data: bytes) -> None:
        c = self.codec[name]
        if name == "brake_cmd":
            vals = c.decode(data)
            self.setpoints_a = [max(0.0, v) for v in vals[:3]]
            self.last_brake_cmd_cycle = self.cycle
            if self.brake_tripped:
                self.brake_tripped = False
                self._event("brake_watchdog_cleared")
        elif name == "nmt":
            cmd, node = c.decode_raw(data)
            if node in (0, self.node_id) and cmd == NMT_START:
                self.nmt_state = NMT_OPERATIONAL
            elif node in (0, self.node_id) and cmd == NMT_ENTER_PRE_OPERATIONAL:
                self.nmt_state = NMT_PRE_OPERATIONAL
        elif name == "motor_sdo_request":
            self._on_sdo(data)
        elif name in ATI_REQUESTS:
            for reply, payload in self.ati_startup.answer(name, data):
                self._out(reply, payload)
        elif name == "motor_rpdo1":
            cw, tq = c.decode(data)
            self._pending_rpdo = (int(cw), tq)
        elif name == "sync":
            self._sync = True
            if self.sync_clocked:
                self.cycle += 1
                self._cycle_body(1.0 / self.cmap.rate_hz)
        elif name == "host_heartbeat":
            self.last_host_hb_cycle = self.cycle
        elif name == "ati_poll":
            if not self.sync_clocked:
                self._polls += 1
            elif self._sync_samples:
                self._ati_reply(self._sync_samples.popleft())
            else:
                self._polls_waiting = min(self._polls_waiting + 1, _SYNC_FIFO)

    # ------------------------------------------------------------------ drive
    def _on_sdo(self, data: bytes) -> None:
        """One SDO request (CiA 301 expedited): the answer goes out at once."""
        answer = self.od.handle(data)
        if answer is not None:
            self._out("motor_sdo_response", answer)

    def _on_sdo_write(self, index: int, subindex: int, value: int) -> None:
        """Objects that change the simulated drive's behaviour when written."""
        per_ms = self.cmap.rate_hz / 1000.0
        if (index, subindex) == (0x1016, 1):  # consumer heartbeat: (node << 16) | time ms
            ms = value & 0xFFFF
            self.hb_timeout = max(1, round(ms * per_ms)) if ms else 10**9
        elif (index, subindex) == (0x1017, 0):  # producer heartbeat time, ms (0 = off)
            self.hb_period = max(1, round(value * per_ms)) if value else 10**9
        self._event("sdo_write", index=f"0x{index:04X}", subindex=subindex, value=value)

    def _enter_fault(self, code: int, register: int) -> None:
        self.state = S.FAULT
        self.target_torque_nm = 0.0
        if "main" not in self._bus_off:
            self._out("motor_emcy", self.codec["motor_emcy"].encode_raw([code, register, 0, 0]))
        self._event("drive_fault", emcy=f"0x{code:04X}")

    def _controlword(self, cw: int) -> None:
        st, prev = self.state, self._cw
        self._cw = cw
        if st == S.FAULT:
            if cw & CW_FAULT_RESET and not prev & CW_FAULT_RESET:
                self.state = S.SWITCH_ON_DISABLED
            return
        if not cw & 0x02:  # disable voltage
            self.state = S.SWITCH_ON_DISABLED
        elif cw & 0x0F == 0x06:
            self.state = S.READY
        elif cw & 0x0F == 0x07 and st in (S.READY, S.SWITCHED_ON, S.ENABLED):
            self.state = S.SWITCHED_ON
        elif (
            cw & 0x0F == 0x0F and st in (S.SWITCHED_ON, S.ENABLED) and self.od.mode == CIA402_CST
        ):  # no torque unless configured for CST
            self.state = S.ENABLED

    # ------------------------------------------------------------------ cycle
    def step(self, dt_s: float) -> None:
        """One firmware cycle: receive, watchdogs, plant step, send."""
        with self._lock:
            self._step(dt_s)

    def _step(self, dt_s: float) -> None:
        if self.sync_clocked:
            self._receive()  # every SYNC in it is a cycle (_on)
            return
        self.cycle += 1
        self._sync = False
        self._polls = 0
        self._receive()
        self._cycle_body(dt_s)

    def _cycle_body(self, dt_s: float) -> None:
        """Watchdogs, drive, plant step of ``dt_s``, outgoing frames: after this cycle's input."""
        cyc = self.cycle
        # brake board watchdog (its own cycles)
        last = self.last_brake_cmd_cycle
        if last is not None and cyc - last > self.watchdog_cycles and not self.brake_tripped:
            self.brake_tripped = True
            self.setpoints_a = [0.0, 0.0, 0.0]
            self._event("brake_watchdog", last_command_cycle=last)
        # drive: RPDO applied on SYNC, heartbeat consumer
        operational = self.nmt_state == NMT_OPERATIONAL
        if self._sync and operational and self._pending_rpdo is not None:
            cw, tq = self._pending_rpdo
            self._controlword(cw)
            self.target_torque_nm = tq
        hb = self.last_host_hb_cycle
        if operational and hb is not None and cyc - hb > self.hb_timeout and self.state != S.FAULT:
            self._event("heartbeat_consumer_timeout", last_host_heartbeat_cycle=hb)
            self._enter_fault(EMCY_HEARTBEAT, 0x11)
        motor = self.target_torque_nm if (self.state == S.ENABLED and operational) else 0.0
        self.sim.apply_currents(list(self.setpoints_a), motor)
        if not (self.hold_until_host and self.last_brake_cmd_cycle is None):
            self.sim.advance(dt_s)
        raw = self.sim.read()
        self._send_all(raw, operational)
        if self.sync_clocked:
            self._sync = False
            if self._polls_waiting > 0:
                self._polls_waiting -= 1
                self._ati_reply(raw)
            else:
                self._sync_samples.append(raw)

    def _send_all(self, raw: Any, operational: bool) -> None:
        cyc = self.cycle
        fr = self.cmap.frames
        if self._sync and operational:
            tq_lim = fr["motor_tpdo1"].fields[1].range or (-1.0, 1.0)
            tq = min(max(self.sim.plant.motor_torque_nm, tq_lim[0]), tq_lim[1])
            self._out(
                "motor_tpdo1",
                self.codec["motor_tpdo1"].encode([_STATUSWORD.get(self.state, 0), tq]),
            )
        pos = list(raw.position)
        counts = [
            (round(p * k) + j) & 0xFFFF
            for p, k, j in zip(pos, self.enc_cpu, self._jump, strict=True)
        ]
        self._enc_seq = (self._enc_seq + 1) & 0xFF
        self._out("encoders", self.codec["encoders"].encode_raw([*counts, self._enc_seq]))
        if cyc % max(1, fr["brake_status"].period_cycles) == 0:
            self._brake_seq = (self._brake_seq + 1) & 0xFF
            cur = [min(max(c, 0.0), 0.6) for c in list(raw.currents)[:3]]
            self._out(
                "brake_status",
                self.codec["brake_status"].encode(
                    [*cur, self._brake_seq, 1 if self.brake_tripped else 0]
                ),
            )
        for _ in range(self._polls):
            self._ati_reply(raw)
        if (cyc % self.hb_period == 0) and not self._hb_stopped:
            self._out("motor_heartbeat", self.codec["motor_heartbeat"].encode_raw([self.nmt_state]))
        due = [h for h in self._held if h[0] <= cyc]
        self._held = [h for h in self._held if h[0] > cyc]
        for _, ch, msg in due:
            self._send(ch, msg)
        for ch, fid in self._unknown:
            self._send(ch, can.Message(arbitration_id=fid, data=bytes(8), is_extended_id=False))
        self._unknown = []
        for ch, (n, left) in list(self._babble.items()):
            for _ in range(n):
                self._send(
                    ch,
                    can.Message(
                        arbitration_id=self._babble_id, data=bytes(8), is_extended_id=False
                    ),
                )
            if left <= 1:
                del self._babble[ch]
            else:
                self._babble[ch] = (n, left - 1)

    def _ati_reply(self, raw: Any) -> None:
        status = ATI_STATUS_SATURATED if raw.ft_saturated else 0
        if self._saturate > 0:
            self._saturate -= 1
            g = [32767] * 6
        else:
            g = [
                int(min(max(round(x), -32768), 32767))
                for x in self.ati.gauges([*raw.force, *raw.torque])
            ]
        self._out("ati_reply0", self.codec["ati_reply0"].encode_raw([status, g[0], g[2], g[4]]))
        self._out("ati_reply1", self.codec["ati_reply1"].encode_raw([g[1], g[3], g[5]]))

    # ------------------------------------------------------------------ standalone
    def run(self, stop: threading.Event, max_cycles: int | None = None) -> None:
        """Step at ``cmap.rate_hz`` on the wall clock until ``stop`` is set (no catch-up), or,
        SYNC-clocked, run a cycle for every SYNC as it arrives."""
        if self.sync_clocked:
            self._run_sync_clocked(stop, max_cycles)
            return
        period = 1.0 / self.cmap.rate_hz
        nxt = time.monotonic()
        while not stop.is_set() and (max_cycles is None or self.cycle < max_cycles):
            self.step(period)
            nxt += period
            delay = nxt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -period:
                nxt = time.monotonic()  # stalled: continue without catching up

    def _run_sync_clocked(self, stop: threading.Event, max_cycles: int | None) -> None:
        """One reader thread per bus feeds one queue; frames are handled in arrival order."""
        import queue

        q: queue.Queue[tuple[str, can.Message]] = queue.Queue()

        def reader(ch: str, bus: can.BusABC) -> None:
            while not stop.is_set():
                try:
                    msg = bus.recv(0.1)
                except (can.CanError, OSError, ValueError):
                    if stop.is_set():
                        return
                    continue
                if msg is not None:
                    q.put((ch, msg))

        threads = [
            threading.Thread(target=reader, args=(ch, bus), name=f"fw_rx_{ch}", daemon=True)
            for ch, bus in self.buses.items()
        ]
        for t in threads:
            t.start()
        try:
            while not stop.is_set() and (max_cycles is None or self.cycle < max_cycles):
                try:
                    ch, msg = q.get(timeout=0.1)
                except queue.Empty:
                    continue
                with self._lock:
                    self._dispatch(ch, msg)
        finally:
            stop.set()
            for t in threads:
                t.join(1.0)
