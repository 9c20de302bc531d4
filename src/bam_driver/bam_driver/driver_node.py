"""ROS 2 node of the BAM driver: the graph's one clock, wrapping :class:`DriverCore`.

Each cycle: take the newest command (handed over from the subscription callback by one attribute
assignment), ``DriverCore.cycle`` (watchdog, validation, backend step, velocity, tare), then
publish ``/bam/wrench`` (``bam_ft_sensor``) and ``/bam/joint_states`` stamped with the cycle time,
and every ``actuator_state_decimation``-th cycle ``/bam/actuator_state``. Diagnostics at 1 Hz:
loop statistics, DriverCore counters, watchdog state, command latency (sample published →
answering command received, steady clock).

Two modes (parameter ``lockstep``):

- **real time** (default): :class:`bam_msgs_py.rt_loop.RtLoop` in a dedicated thread at
  ``rate_hz`` with absolute deadlines and missed-cycle counts; stamps are the node clock's time.
- **lockstep**: simulated time (backend ``sim``, or ``can`` against ``sim_firmware
  --sync-clocked``, whose plant steps once per SYNC; the backend waits for each cycle's
  replies). Step k has stamp ``k / rate_hz`` and publishes
  ``/clock`` first; before step k+1 the loop waits for the command answering sample k (stamp
  match) for at most ``lockstep_timeout_s`` (a timeout is counted; DriverCore then gets the
  newest command it has, and its watchdog decides between it and the safe command). The first
  sample is re-published until it is answered and ``lockstep_wait_subscribers`` subscriptions of
  ``/bam/joint_states`` are matched (at most ``lockstep_startup_timeout_s``), so a run starts only
  once the graph (and e.g. a recorder) is up. The run is as fast as the graph answers and does
  not depend on
  machine stalls: the same seed gives the same joint-state sequence.

Service ``~/tare`` (std_srvs/Trigger): averages ``tare_samples`` F/T samples while the device is at
rest; refused at once while moving. It answers after the averaging completes without blocking
the node's executor: the service lives on a helper node (``<name>_services``, the service name is
still ``/<name>/tare``) spun by its own small executor thread, whose callback waits for the
loop thread to finish the averaging (rclpy's EventsExecutor runs no coroutine callbacks, so a
deferred answer on the main executor is not possible).

Service ``~/reset`` (std_srvs/Trigger, on the same helper node): the loop thread clears the
latched faults between two cycles (``DriverCore.reset_faults``, which also resets the backend's
latch) and the answer says whether the fault is gone one cycle later. Faults stay latched until
then; meanwhile every cycle applies the safe command.

Backend (parameter ``backend``): ``sim`` (SimBackend) or ``can`` (``CanBackend.from_config``
with ``can_map``; ``can_interface``, ``can_channel_main``, ``can_channel_ft`` override the map's
buses, e.g. ``socketcan``/``can0``/``can1`` on the lab PC, ``remote``/``ws://127.0.0.1:P/``
against ``sim_firmware``); with ``lockstep`` the device must be SYNC-clocked (a real device
is not: its physics does not wait for the host). Its latched faults and frame counters are the
``<name>: can`` diagnostics status.

Shutdown (SIGINT/SIGTERM via :func:`bam_msgs_py.run_node.run_nodes`, or :meth:`close`): stop the
loop, apply the safe command (motor 0) to the backend, close it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from bam_driver.backends import make_backend
from bam_driver.driver_core import DriverCore, DriverParams, SensorFrame
from bam_driver.node_settings import DriverNodeSettings, load_driver_config
from bam_msgs_py.convert import (
    command_from_msg,
    fill_actuator_state,
    fill_joint_state,
    fill_wrench,
    ns_to_stamp,
)
from bam_msgs_py.diagnostics import (
    ERROR,
    OK,
    WARN,
    DiagnosticsPublisher,
    dict_status,
    loop_status,
)
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import FT_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, STREAM_PUB_QOS
from bam_msgs_py.rt_loop import RtLoop
from bam_msgs_py.run_node import BackgroundSpinner, clock_ns, run_nodes
from bam_msgs_py.settings import SettingsError, merge

_UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""What the graph reports as the node name of an endpoint discovered before its node."""
_RECOVER_CHECKS = 10
"""One-commander recovery: the graph must be right this many checks (20 Hz) in a row."""


def _file_defaults() -> tuple[DriverParams, DriverNodeSettings]:
    """Both specs' defaults as ``config/driver.yaml`` gives them (the same as the dataclasses'
    defaults, a test checks it); the dataclasses' if the file cannot be found or read."""
    try:
        return load_driver_config()
    except (FileNotFoundError, SettingsError):
        return DriverParams(), DriverNodeSettings()


class _TareServer(Node):
    """Helper node serving ``/<driver>/tare`` on its own executor thread (see module doc)."""

    def __init__(self, driver: DriverNode) -> None:
        super().__init__(
            f"{driver.get_name()}_services",
            namespace=driver.get_namespace(),
            context=driver.context,
        )
        from rclpy.executors import SingleThreadedExecutor

        self._driver = driver
        name = f"{driver.get_fully_qualified_name()}/tare"
        self.create_service(Trigger, name, self._on_tare)
        self.create_service(Trigger, f"{driver.get_fully_qualified_name()}/reset", self._on_reset)
        self._spinner = BackgroundSpinner(
            SingleThreadedExecutor(context=driver.context), "bam_driver_services"
        )
        self._spinner.executor.add_node(self)
        self._spinner.start()

    def _on_tare(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        # Runs on this helper's own executor thread: waiting here never blocks the driver's
        # executor (command subscription) nor its loop thread, which does the averaging.
        generation = self._driver.request_tare()
        p = self._driver.core.params
        deadline = time.monotonic() + p.tare_samples / p.rate_hz + 10.0
        result = None
        while result is None and time.monotonic() < deadline and not self._spinner.stopping:
            time.sleep(0.01)
            result = self._driver.tare_outcome(generation)
        if result is None:
            result = (False, "tare did not complete (driver loop not running?)")
        resp.success, resp.message = result
        return resp

    def _on_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        # The loop thread clears the faults between two cycles (never during one) and reports
        # the fault state one cycle later; this helper thread waits for it.
        generation = self._driver.request_reset()
        deadline = time.monotonic() + 5.0
        fault = None
        while fault is None and time.monotonic() < deadline and not self._spinner.stopping:
            time.sleep(0.005)
            fault = self._driver.reset_outcome(generation)
        if fault is None:
            resp.success, resp.message = False, "reset did not complete (driver loop not running?)"
        elif fault:
            resp.success, resp.message = False, f"reset done, but the fault latched again: {fault}"
        else:
            resp.success, resp.message = True, "faults cleared"
        return resp

    def close(self) -> None:
        if not self._spinner.stop():
            self.get_logger().error("service executor thread did not end")


class DriverNode(Node):
    """The BAM driver node (module docstring)."""

    def __init__(self, *, node_name: str = NodeNames.DRIVER, **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        # Both specs are read-only parameters (fixed at start-up: DriverCore caches them).
        core_defaults, node_defaults = _file_defaults()
        self._settings = ParameterBinding(
            self, node_defaults, validate=lambda m: merge(DriverNodeSettings(), m)
        )
        s = self._settings.value
        self._params = ParameterBinding(
            self, core_defaults, validate=lambda m: merge(DriverParams(), m)
        )
        p = self._params.value
        self.backend = make_backend(s, log=self.get_logger().info)
        self.core = DriverCore(self.backend, p)
        self.lockstep = s.lockstep
        self._period_ns = round(1e9 / p.rate_hz)
        self._decim = s.actuator_state_decimation
        # command hand-off: (stamp_ns, effort) replaced as a whole by the subscription callback
        self._cmd: tuple[int, Any] | None = None
        self._cond = threading.Condition()
        self._published: tuple[int, int] = (-1, 0)  # (sample stamp, steady ns when published)
        self._latency = ExecStats()
        self._now_ns = clock_ns(self.get_clock())
        self.counts = {
            "commands": 0,
            "commands_rejected": 0,
            "late_commands": 0,
            "lockstep_timeouts": 0,
            "lockstep_steps": 0,
        }
        self.last_error = ""
        self._frame: Any = None
        self._tare_gen = 0
        self._tare_req = 0
        self._tare_seen: tuple[int, Any] = (0, None)
        self._reset_gen = 0  # ~/reset requests (service thread) ...
        self._reset_done: tuple[int, str] = (0, "")  # ... and (generation, fault after it)
        self._closed = False
        # messages reused every cycle
        self._js, self._wr, self._act = JointState(), WrenchStamped(), JointState()
        self._clk = Clock()
        self._pub_js = self.create_publisher(JointState, Topics.JOINT_STATES, STREAM_PUB_QOS)
        self._pub_wr = self.create_publisher(WrenchStamped, Topics.WRENCH, STREAM_PUB_QOS)
        self._pub_act = self.create_publisher(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
        self._pub_clk = (
            self.create_publisher(Clock, Topics.CLOCK, SENSOR_QOS) if self.lockstep else None
        )
        self.create_subscription(JointState, Topics.COMMAND, self._on_command, SENSOR_QOS)
        self._init_safety(s, p)
        self._loop = RtLoop(
            self._period_ns,
            self._rt_cycle,
            name=node_name,
            realtime_priority=s.realtime_priority or None,
        )
        self._lock_thread: threading.Thread | None = None
        self._lock_stop = threading.Event()
        self._lock_start_mono = 0
        self._tare_server = _TareServer(self)
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(self._loop_status_source, "loop")
        self._diag.add(self._state_status, "state")
        self._diag.add(self._guard_status, "guard")
        self._diag.add(self._commander_status, "commander")
        if s.backend == "can":
            self._diag.add(self._can_status, "can")
        mode = "lockstep (sim time on /clock)" if self.lockstep else f"real time {p.rate_hz:g} Hz"
        if s.backend == "can":
            self.get_logger().info(f"backend can, map {s.can_map or 'config/can_map.yaml'}, {mode}")
        else:
            self.get_logger().info(
                f"backend sim, seed {s.seed}, operator "
                f"{'on' if s.operator_enabled else 'off'}, {mode}"
            )

    # ------------------------------------------------------------------ backend
    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the loop thread (called by run_nodes after the executor has the node); a CAN
        backend first runs its start-up configuration (SDO, ATI calibration), so the loop's
        first cycle is an ordinary one. A start-up failure is logged and stays latched: the loop
        runs and sends only the safe frames, and ``/diagnostics`` says why."""
        backend_start = getattr(self.core.backend, "start", None)
        if callable(backend_start):
            try:
                info = backend_start()
                self.get_logger().info(f"device start-up done: {info}")
            except Exception as exc:  # CanStartupError: latched in the backend, safe frames
                self.last_error = f"device start-up failed: {exc}"
                self.get_logger().error(
                    f"{self.last_error}; only safe frames are sent "
                    "(fix the device, then ~/reset runs the start-up again; a "
                    "wrong config/can_map.yaml needs a restart)"
                )
        if self.lockstep:
            self._lock_thread = threading.Thread(
                target=self._lockstep_run, name="bam_driver_lockstep", daemon=True
            )
            self._lock_start_mono = time.monotonic_ns()
            self._lock_thread.start()
        else:
            self._loop.start()

    def close(self) -> None:
        """Stop the loop, apply the safe command (motor 0), close the backend. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._lock_stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._lock_thread is not None:
            self._lock_thread.join(5.0)
        self._loop.stop()
        self.core.close()  # DriverCore: safe command to the backend, then close it
        self._tare_server.close()
        self._tare_server.destroy_node()
        self.get_logger().info("stopped: safe command applied (motor 0), backend closed")

    # ------------------------------------------------------------------ command input
    def _init_safety(self, s: DriverNodeSettings, p: DriverParams) -> None:
        """One commander (graph check at 20 Hz, steady clock) and stamp tolerances."""
        from rclpy.clock import Clock, ClockType

        self._expected_commander = s.expected_commander
        self._stamp_tol_ns = round(s.command_stamp_tolerance_s * 1e9)
        self._past_ns = round(p.command_timeout_s * 1e9)
        self.commander_fault = ""  # why commands are refused ("" = the graph is right)
        self._identifying = False  # a lone command publisher of still unknown name
        self._good_checks = 0
        self._commanders: list[str] = []
        self.counts.update(
            {
                "commands_future": 0,
                "commands_past": 0,
                "commands_refused": 0,
                "commander_faults": 0,
                "commander_recoveries": 0,
            }
        )
        self._graph_timer = self.create_timer(
            0.05, self._check_commanders, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _check_commanders(self) -> None:
        """Exactly one commander: refuse every command while /bam/command has more than one
        publisher or one from a node other than ``expected_commander`` (none is not a fault:
        the command watchdog handles silence). A lone publisher whose node name discovery has
        not delivered yet is refused without a fault event (every node starts that way);
        recovery needs the graph right for ``_RECOVER_CHECKS`` checks in a row (0.5 s), so a
        glitch of the graph cache does not let a rogue through."""
        infos = self.get_publishers_info_by_topic(Topics.COMMAND)
        names = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
        self._commanders = names
        why = ""
        unknown = len(infos) == 1 and infos[0].node_name == _UNKNOWN_NODE
        if len(names) > 1:
            why = f"{len(names)} publishers on {Topics.COMMAND}: {', '.join(names)}"
        elif names and not unknown and infos[0].node_name != self._expected_commander:
            why = (
                f"command publisher {names[0]} is not the expected commander "
                f"{self._expected_commander}"
            )
        if unknown and not self.commander_fault:
            self._identifying = True  # refuse until the name is known
            self._good_checks = 0
            return
        self._identifying = False
        if why:
            self._good_checks = 0
            if not self.commander_fault:
                self.counts["commander_faults"] += 1
                self._drop_command()
                self.last_error = f"commands refused: {why}"
                self.get_logger().error(
                    f"one-commander rule broken: {why}; refusing commands, "
                    "safe command applied (motor 0)"
                )
                self.commander_fault = why
                self._diag.publish_now()
            self.commander_fault = why
        elif self.commander_fault and not unknown:
            self._good_checks += 1
            if self._good_checks >= _RECOVER_CHECKS:
                self.commander_fault = ""
                self.counts["commander_recoveries"] += 1
                self.get_logger().info("one commander again: accepting commands")
                self._diag.publish_now()

    def _drop_command(self) -> None:
        if self.lockstep:
            with self._cond:
                self._cmd = None
                self._cond.notify_all()
        else:
            self._cmd = None

    def _reject_stamp(self, counter: str, why: str) -> None:
        self.counts[counter] += 1
        self.last_error = why
        self.get_logger().warning(f"rejected command: {why}", throttle_duration_sec=1.0)

    def _on_command(self, msg: JointState) -> None:
        if self.commander_fault or self._identifying:
            self.counts["commands_refused"] += 1
            return
        try:
            stamp, effort = command_from_msg(msg)
        except ContractError as exc:
            self.counts["commands_rejected"] += 1
            self.last_error = str(exc)
            self.get_logger().warning(f"rejected command: {exc}", throttle_duration_sec=1.0)
            return
        pub_stamp, pub_mono = self._published
        if stamp > pub_stamp + self._stamp_tol_ns:
            # a command answers a published sample: one stamped after the newest is forged
            ahead_s = (stamp - pub_stamp) * 1e-9
            self._reject_stamp(
                "commands_future",
                f"command stamped {ahead_s:.3f} s after the newest sample (from the future)",
            )
            return
        if stamp < pub_stamp - self._past_ns:
            behind_s = (pub_stamp - stamp) * 1e-9
            self._reject_stamp(
                "commands_past",
                f"command stamped {behind_s:.3f} s before the "
                "newest sample (older than command_timeout_s)",
            )
            return
        self.counts["commands"] += 1
        if stamp == pub_stamp:
            self._latency.record(time.monotonic_ns() - pub_mono)
        elif stamp < pub_stamp:
            self.counts["late_commands"] += 1
        if self.lockstep:
            with self._cond:
                self._cmd = (stamp, effort)
                self._cond.notify_all()
        else:
            self._cmd = (stamp, effort)

    # ------------------------------------------------------------------ tare (any thread)
    def request_tare(self) -> int:
        """Ask the loop thread to start a tare; returns the request's generation."""
        self._tare_gen += 1
        return self._tare_gen

    def tare_outcome(self, generation: int) -> tuple[bool, str] | None:
        """(success, message) once the tare of ``generation`` is done; None while collecting."""
        seen_gen, result = self._tare_seen
        if seen_gen < generation or result is None or result.status == "collecting":
            return None
        if result.status == "success":
            f = ", ".join(f"{v:.3f}" for v in result.bias_force)
            return True, f"tare done: force bias [{f}] N"
        return False, f"tare refused: {result.message}"

    # ------------------------------------------------------------------ reset (any thread)
    def request_reset(self) -> int:
        """Ask the loop thread to clear the latched faults; returns the request's generation."""
        self._reset_gen += 1
        return self._reset_gen

    def reset_outcome(self, generation: int) -> str | None:
        """None until the reset of ``generation`` was done, then the fault text ("" = clear)
        one cycle after it (a persisting condition latches again)."""
        done, fault = self._reset_done
        return fault if done >= generation else None

    def _handle_reset(self) -> None:
        gen = self._reset_gen
        done = self._reset_done[0]
        if gen != done and done >= 0:
            self.core.reset_faults()  # DriverCore and the backend's latch (CanBackend)
            self._reset_done = (-gen, "")  # report after the next cycle
        elif done < 0:
            self._reset_done = (-done, self.core.fault)

    def _handle_tare(self) -> None:
        gen = self._tare_gen
        if gen != self._tare_req:
            self._tare_req = gen
            self.core.request_tare()
        if self._tare_req:
            self._tare_seen = (self._tare_req, self.core.tare_result)

    # ------------------------------------------------------------------ cycles
    def _publish(self, frame: Any, k: int) -> None:
        stamp = frame.stamp_ns
        fill_wrench(self._wr, stamp, FT_FRAME, frame.force, frame.torque)
        fill_joint_state(self._js, stamp, frame.position, frame.velocity)
        self._published = (stamp, time.monotonic_ns())
        self._pub_wr.publish(self._wr)
        self._pub_js.publish(self._js)
        if k % self._decim == 0:
            fill_actuator_state(self._act, stamp, frame.currents)
            self._pub_act.publish(self._act)

    def _core_cycle(self, now: int, cmd: tuple[int, Any] | None) -> SensorFrame:
        """``DriverCore.cycle`` through its plain-list path (the same cycle; the message fill
        takes lists as they are, and no six numpy arrays are built per cycle just to be read
        back): the frame, with lists for the vectors."""
        core = self.core
        r = (
            core._cycle_lists(now, None, None)
            if cmd is None
            else core._cycle_lists(now, cmd[1], cmd[0])
        )
        if type(r) is SensorFrame:  # latched fault: the frame itself
            return r
        pos, vel, force, torque, cur, sat, applied, safe, fault = r  # type: ignore[misc]
        return SensorFrame(now, pos, vel, force, torque, cur, sat, applied, safe, fault)

    def _rt_cycle(self, k: int, _deadline_ns: int) -> None:
        now = self._now_ns()
        self._handle_reset()
        self._handle_tare()
        frame = self._core_cycle(now, self._cmd)
        self._frame = frame
        self._publish(frame, k)

    def _lockstep_run(self) -> None:
        try:
            self._lockstep_loop()
        except Exception as exc:  # report; the node keeps serving diagnostics
            self.last_error = f"lockstep loop failed: {exc!r}"
            self.get_logger().error(self.last_error)

    def _lockstep_loop(self) -> None:
        s = self._settings.value
        period = self._period_ns
        stop = self._lock_stop
        k = 0
        t0 = 0
        prev_stamp: int | None = None
        while not stop.is_set():
            now = (k + 1) * period  # sim time of step k; stamps > 0
            if prev_stamp is not None and not self._wait_answer(prev_stamp, s.lockstep_timeout_s):
                if stop.is_set():
                    return
                self.counts["lockstep_timeouts"] += 1
            self._handle_reset()
            self._handle_tare()
            frame = self._core_cycle(now, self._cmd)
            self._frame = frame
            ns_to_stamp(now, self._clk.clock)
            self._pub_clk.publish(self._clk)  # type: ignore[union-attr]
            self._publish(frame, k)
            if k == 0:  # start-up: re-publish sample 0 until the graph answers it
                deadline = time.monotonic() + s.lockstep_startup_timeout_s
                need = s.lockstep_wait_subscribers
                while (
                    not stop.is_set()
                    and time.monotonic() < deadline
                    and not (
                        self._wait_answer(now, 0.1)
                        and self._pub_js.get_subscription_count() >= need
                    )
                ):
                    self._pub_clk.publish(self._clk)  # type: ignore[union-attr]
                    self._publish(frame, 1)
            prev_stamp = now
            k += 1
            self.counts["lockstep_steps"] = k
            if s.lockstep_max_speed > 0.0:
                if k == 1:
                    t0 = time.monotonic_ns()
                ahead = t0 + int(k * period / s.lockstep_max_speed) - time.monotonic_ns()
                if ahead > 0:
                    stop.wait(ahead * 1e-9)

    def _wait_answer(self, stamp: int, timeout_s: float) -> bool:
        with self._cond:
            return (
                self._cond.wait_for(
                    lambda: (
                        self._lock_stop.is_set()
                        or (self._cmd is not None and self._cmd[0] == stamp)
                    ),
                    timeout_s,
                )
                and not self._lock_stop.is_set()
            )

    # ------------------------------------------------------------------ diagnostics
    def _loop_status_source(self) -> Any:
        name = f"{self.get_name()}: loop"
        if not self.lockstep:
            return loop_status(name, self._loop.stats())
        steps = self.counts["lockstep_steps"]
        elapsed = max((time.monotonic_ns() - self._lock_start_mono) * 1e-9, 1e-9)
        values = {
            "running": bool(self._lock_thread and self._lock_thread.is_alive()),
            "lockstep": True,
            "cycles": steps,
            "timeouts": self.counts["lockstep_timeouts"],
            "steps_per_s": steps / elapsed,
            "sim_time_s": steps * self._period_ns * 1e-9,
        }
        level = OK if values["running"] else ERROR
        return dict_status(name, values, level)

    def _state_status(self) -> Any:
        core = self.core
        frame = self._frame
        values: dict[str, Any] = {
            "backend": self._settings.value.backend,
            "lockstep": self.lockstep,
        }
        values.update(core.counters)
        values.update(self.counts)
        values["watchdog"] = "stale (safe command)" if frame is None or frame.safe else "commanding"
        values["safe"] = True if frame is None else bool(frame.safe)
        values["fault"] = core.fault
        tare = core.tare_result
        values["tare"] = "none" if tare is None else tare.status
        values["last_error"] = self.last_error
        values.update(self._latency.snapshot("latency"))
        if core.fault:
            return dict_status(f"{self.get_name()}: state", values, ERROR, f"fault: {core.fault}")
        if values["safe"]:
            return dict_status(
                f"{self.get_name()}: state",
                values,
                WARN,
                "WARN: no fresh command, safe command applied",
            )
        return dict_status(f"{self.get_name()}: state", values, OK)

    def _can_status(self) -> Any:
        """backend can: latched faults (code, source, detail, cycle), the latch's counts per
        code, the backend's frame counters and the drive's CiA 402 state."""
        b = self.backend
        faults = b.faults()
        values: dict[str, Any] = {
            "faults": len(faults),
            "fault_codes": ",".join(f.code.value for f in faults),
            "cycle": b.cycle,
            "drive_state": b.motor.state,
        }
        for i, f in enumerate(faults[:8]):
            values[f"fault_{i}"] = str(f)
        values.update(b.counters)
        values.update({f"latched_{k}": v for k, v in b.latch.counts.items()})
        name = f"{self.get_name()}: can"
        if faults:
            return dict_status(name, values, ERROR, f"latched: {faults[0]} (until ~/reset)")
        return dict_status(name, values, OK)

    def _guard_status(self) -> Any:
        """The passivity guard and energy tank of this session (bags carry them)."""
        g = self.core.guard
        st = g.state
        values: dict[str, Any] = {
            "enabled": g.params.enabled,
            "guard_cycles": st.cycles,
            "guard_clamped": st.clamped,
            "tank_limited": st.tank_limited,
            "tank_level_j": st.tank_level_j,
            "tank_max_j": g.params.tank_max_j,
            "injected_j": st.injected_j,
            "credited_j": st.credited_j,
            "net_motor_j": st.net_motor_j,
        }
        name = f"{self.get_name()}: guard"
        if not g.params.enabled:
            return dict_status(name, values, WARN, "passivity guard disabled")
        if st.clamped:
            return dict_status(name, values, WARN, f"{st.clamped} motor commands clamped")
        return dict_status(name, values, OK)

    def _commander_status(self) -> Any:
        values: dict[str, Any] = {
            "expected": self._expected_commander,
            "publishers": ", ".join(self._commanders),
            "refusing": bool(self.commander_fault),
            "reason": self.commander_fault,
            **{
                k: self.counts[k]
                for k in (
                    "commander_faults",
                    "commander_recoveries",
                    "commands_refused",
                    "commands_future",
                    "commands_past",
                    "commands_rejected",
                )
            },
        }
        name = f"{self.get_name()}: commander"
        if self.commander_fault:
            return dict_status(
                name, values, ERROR, f"refusing commands (safe state): {self.commander_fault}"
            )
        return dict_status(name, values, OK)


def main(argv: Sequence[str] | None = None) -> int:
    """``driver --ros-args --params-file config/driver.yaml [-p lockstep:=true ...]``."""
    return run_nodes(lambda _args: [DriverNode()], argv)
