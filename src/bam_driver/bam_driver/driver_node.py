"""ROS 2 node of the BAM driver: the graph's one clock, wrapping :class:`DriverCore`.

Each cycle serves the tare/reset requests (:class:`~bam_driver.handshake.CoreRequests`), runs
``DriverCore.cycle_lists`` with the newest command (watchdog, validation, backend step, velocity,
tare), then publishes ``/bam/wrench`` (``bam_ft_sensor``) and ``/bam/joint_states`` stamped with
the cycle time (as CDR bytes: :mod:`bam_msgs_py.convert`), and every
``actuator_state_decimation``-th cycle ``/bam/actuator_state``. A
command is taken only through the one-commander rule (:class:`~bam_driver.commander_policy.
CommanderPolicy`, graph check at 20 Hz, steady clock) and DriverCore's command-stamp gate.
Diagnostics at 1 Hz (:mod:`bam_driver.driver_status`): loop, state (with the command latency:
sample published → answering command received, steady clock), guard, commander, can.

Parameter ``lockstep``: false (default) runs :class:`bam_msgs_py.rt_loop.RtLoop` in a dedicated
thread at ``rate_hz`` (stamps: the node clock); true runs simulated time on ``/clock`` scheduled
by :class:`~bam_driver.lockstep.LockstepScheduler` (backend ``sim``, or ``can`` against
``sim_firmware --sync-clocked``; a real device's physics does not wait for the host). In
lockstep the start-up hold also waits for a recorder (``lockstep_wait_recorder``, or one matched
on ``/bam/recorder/progress``) to have sample 0 on every stream, and ``lockstep_end_s`` ends the
run at a device-time instant (the statuses are published once more when its last sample is
answered; then the driver holds).

Services ``~/tare`` (averages ``tare_samples`` F/T samples at rest; refused at once while
moving) and ``~/reset`` (clears the latched faults, also the backend's; says whether the fault
is gone one cycle later), std_srvs/Trigger, on the helper node
:class:`~bam_driver.services_node.DriverServices`. Backend (parameter ``backend``):
:mod:`bam_driver.backends`.

**A managed (lifecycle) node** (``rclpy.lifecycle``; ``ros2 lifecycle get/set /bam_driver``):

- *unconfigured*: parameters declared and validated (a refused value: the process says why and
  exits 2, before any state), no backend;
- *configure*: the backend opened and its devices checked (CAN: the start-up configuration);
  the loop starts: samples are published, the safe command applied every cycle;
- *activate*: commands accepted (a command held from before is dropped);
- *deactivate*: **the software stop**: the safe command (motor 0, brakes at their safe torque)
  from the next cycle on, commands refused (counted: ``commands_refused_inactive``); the samples
  keep coming, so a recording shows the stop;
- *cleanup* / *shutdown*: the loop stopped, the safe command applied, the backend closed.

A latched fault (a backend exception, a non-finite sample, a failed device start-up) is the
lifecycle's error path: the driver runs its own transition out of active (or inactive), which
ends in ErrorProcessing and then *unconfigured*, the fault named in ``<driver>: state``
(ERROR). There the backend stays open and the loop sends the safe command every cycle (a
closed bus would leave a CAN device to its own watchdogs); ``configure`` is the reset (the
backend's start-up runs again; ``~/reset`` does configure and activate in one call). With
``autostart`` (default true: ``ros2 run``) the node configures and activates itself at start;
the launch files set it false and drive the transitions with launch_ros lifecycle events. In
lockstep the first step also waits for the first activate, so the device time starts with the
first command that is applied, whenever the activate came (a run stays reproducible).

Shutdown (SIGINT/SIGTERM via :func:`bam_msgs_py.run_node.run_nodes`, or :meth:`close`): the
shutdown transition: stop the loop, apply the safe command (motor 0) to the backend, close it.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import State as LifecycleStateMsg
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from bam_driver.backends import make_backend
from bam_driver.commander_policy import CommanderPolicy
from bam_driver.driver_core import DriverCore, DriverParams, SensorFrame
from bam_driver.driver_status import can_health, guard_health, state_health
from bam_driver.handshake import CoreRequests
from bam_driver.lockstep import CommandSlot, LockstepScheduler, RecorderGate
from bam_driver.node_settings import DriverNodeSettings, describe, driver_defaults
from bam_driver.services_node import DriverServices
from bam_msgs_py.convert import (
    command_from_cdr,
    fill_actuator_state,
    joint_state_cdr,
    ns_to_stamp,
    stamp_to_ns,
    wrench_cdr,
)
from bam_msgs_py.diagnostics import DiagnosticsPublisher, health_status, loop_status, status_label
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import FT_FRAME, ContractError, NodeNames, StartupError, Topics
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.protections import COMPONENT as PROTECTIONS
from bam_msgs_py.protections import ProtectionLog, protections_health
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, STREAM_PUB_QOS, SWITCH_QOS
from bam_msgs_py.rt_loop import RtLoop
from bam_msgs_py.run_node import STARTUP_ERRORS, clock_ns, run_nodes, startup_of
from bam_msgs_py.settings import merge
from bam_msgs_py.target_switch import STATUS_NAME as SWITCH_STATUS
from bam_msgs_py.target_switch import TargetSwitch

_STATE_LABELS = {
    LifecycleStateMsg.PRIMARY_STATE_UNCONFIGURED: "unconfigured",
    LifecycleStateMsg.PRIMARY_STATE_INACTIVE: "inactive",
    LifecycleStateMsg.PRIMARY_STATE_ACTIVE: "active",
    LifecycleStateMsg.PRIMARY_STATE_FINALIZED: "finalized",
}


class DriverNode(LifecycleNode):
    """The BAM driver node (module docstring)."""

    def __init__(self, *, node_name: str = NodeNames.DRIVER, **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        # Both specs are read-only parameters (fixed at start-up: DriverCore caches them).
        # A refused setting or a backend that cannot be opened (a CAN bus): the process logs
        # "cannot start: <why>" as this node and exits 2 (run_nodes); with no backend there is
        # nothing to send a safe command through, and the device's own watchdogs hold it.
        with startup_of(self):
            core_defaults, node_defaults = driver_defaults()
            self._settings = ParameterBinding(
                self, node_defaults, validate=lambda m: merge(DriverNodeSettings(), m)
            )
            s = self._settings.value
            self._params = ParameterBinding(
                self, core_defaults, validate=lambda m: merge(DriverParams(), m)
            )
            p = self._params.value
        self._autostart = s.autostart
        self._open_error = ""  # why the last configure could not open the backend
        self._open_exc: BaseException | None = None
        self.backend: Any = None  # opened by configure
        self.core: DriverCore | None = None
        self.requests: CoreRequests | None = None
        self._active = False  # commands reach the backend (lifecycle active)
        self._hold = False  # unconfigured after a fault: backend open, loop sending safe commands
        self.commands_refused_inactive = 0
        self._mark_pending: bool | None = None  # a transition's first cycle is still to come
        self._ever_active = False  # lockstep: the first step waits for the first activate
        self._mark_cycles = 0  # the driver's cycle count at that transition
        self.lifecycle_since_ns = 0
        """Stamp of the first sample in the present commanding state (active or not)."""
        self.last_stop_cycles = -1
        """Cycles from the last deactivate to the first safe command applied (≤ 1)."""
        self.last_stop_motor_nm = float("nan")
        """The motor command that first cycle applied (N·m; 0 = the safe command)."""
        self.commander = CommanderPolicy(s.expected_commander, namespace=self.get_namespace())
        self.lockstep = s.lockstep
        self._decim = s.actuator_state_decimation
        self._stop = threading.Event()
        self.slot = CommandSlot(self._stop, notify=self.lockstep)
        self._published: tuple[int, int] = (-1, 0)  # (sample stamp, steady ns when published)
        self._latency = ExecStats()
        self._now_ns = clock_ns(self.get_clock())
        self.commands_rejected = 0  # /bam/command messages that break the contract
        self.last_error = ""
        self._frame: SensorFrame | None = None
        self._closed = False
        # wrench and joint state go out as CDR bytes (bam_msgs_py.convert); messages reused
        self._act = JointState()
        self._clk = Clock()
        self._pub_js = self.create_publisher(JointState, Topics.JOINT_STATES, STREAM_PUB_QOS)
        self._pub_wr = self.create_publisher(WrenchStamped, Topics.WRENCH, STREAM_PUB_QOS)
        self._pub_act = self.create_publisher(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
        self._pub_clk = (
            self.create_publisher(Clock, Topics.CLOCK, SENSOR_QOS) if self.lockstep else None
        )
        self.create_subscription(JointState, Topics.COMMAND, self._on_command, SENSOR_QOS, raw=True)
        # A backend whose world follows the dot (the sim backend's simulated operator) hears
        # when the task node changes it; the loop thread hands each change over between cycles.
        self._follow: deque[tuple[dict[str, Any], int]] = deque()
        if s.backend == "sim":  # the sim backend's world follows the dot
            self.create_subscription(
                DiagnosticArray, Topics.TARGET_TRAJECTORY, self._on_target_switch, SWITCH_QOS
            )
        self.gate = RecorderGate(
            s.lockstep_recorder_window_s, s.lockstep_recorder_stall_s, self._stop
        )
        self._progress_sub = (
            self.create_subscription(
                Time,
                Topics.RECORDER_PROGRESS,
                lambda t: self.gate.progress(stamp_to_ns(t)),
                STATE_QOS,
            )
            if self.lockstep
            else None
        )
        self._wait_recorder = s.lockstep_wait_recorder
        from rclpy.clock import Clock as RosClock
        from rclpy.clock import ClockType

        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._graph_timer = self.create_timer(0.05, self._check_commanders, clock=steady)
        self._loop, self.scheduler = self._make_loops()
        self._lock_thread: threading.Thread | None = None
        self._helper = DriverServices(self, self)
        self._diag = DiagnosticsPublisher(self)
        name = status_label(self)
        self._diag.add(self._loop_status, "loop")
        self._diag.add(lambda: health_status(f"{name}: state", self._state()), "state")
        self._diag.add(
            lambda: (
                None
                if self.core is None
                else health_status(f"{name}: guard", guard_health(self.core.guard))
            ),
            "guard",
        )
        self._diag.add(lambda: health_status(f"{name}: commander", self._commander()), "commander")
        # Read-only settings: a weakened protection lasts the driver's life; said once, loudly.
        self.protections = ProtectionLog(self.get_logger())
        self.protections.update(p.guard.weakenings())
        self._diag.add(
            lambda: health_status(
                f"{name}: {PROTECTIONS}", protections_health(self.protections.active)
            ),
            PROTECTIONS,
        )
        if s.backend == "can":
            self._diag.add(
                lambda: (
                    None
                    if self.backend is None
                    else health_status(f"{name}: can", can_health(self.backend))
                ),
                "can",
            )
        self.get_logger().info(describe(s, p))

    # ------------------------------------------------------------------ lifecycle
    @property
    def lifecycle_state(self) -> str:
        """The lifecycle's current state label (``unconfigured``, ``configuring``, ...)."""
        return str(self._state_machine.current_state[1])

    @property
    def commanding_state(self) -> str:
        """The primary state as far as the device is concerned (what ``<driver>: state`` says,
        also while a transition runs): ``active`` (commands applied), ``inactive`` (loop
        running, safe command), ``unconfigured`` (no backend, or the fault hold), ``finalized``."""
        if self._active:
            return "active"
        if self.core is None or self._hold:
            return "finalized" if self.lifecycle_state == "finalized" else "unconfigured"
        return "inactive"

    def start(self) -> None:
        """Called by run_nodes once the executor has the node: with ``autostart`` configure and
        activate (a configure that fails says why and leaves the node unconfigured, as any
        lifecycle manager's would)."""
        if not self._autostart:
            self.get_logger().info(
                "unconfigured; waiting for a lifecycle manager "
                "(ros2 lifecycle set <driver> configure, then activate)"
            )
            return
        self.trigger_configure()
        if self._open_exc is not None:  # asked to come up and cannot: one line, exit 2
            raise self._open_exc
        if self.lifecycle_state == "inactive":
            self.trigger_activate()

    def _make_loops(self) -> tuple[RtLoop, LockstepScheduler]:
        """A fresh real-time loop and lockstep scheduler (each configure: a stopped RtLoop is
        not restarted)."""
        s, p = self._settings.value, self._params.value
        period_ns = round(1e9 / p.rate_hz)
        loop = RtLoop(
            period_ns,
            self._rt_cycle,
            name=self.get_name(),
            realtime_priority=s.realtime_priority or None,
        )
        scheduler = LockstepScheduler(
            period_ns,
            timeout_s=s.lockstep_timeout_s,
            startup_timeout_s=s.lockstep_startup_timeout_s,
            wait_subscribers=s.lockstep_wait_subscribers,
            max_speed=s.lockstep_max_speed,
            wait_answer=self.slot.wait_for,
            subscribers=self._pub_js.get_subscription_count,
            stop=self._stop,
            gate=self.gate,
            ready=self._recorder_has,
            end_ns=round(s.lockstep_end_s * 1e9),
            on_end=self._on_end,
        )
        return loop, scheduler

    def _transition(self, what: str, body: Any) -> TransitionCallbackReturn:
        """Run a transition's body; an exception is logged with its reason (rclpy would turn
        it into a silent ERROR) and returned as ERROR."""
        try:
            result = body()
        except Exception as exc:
            self.last_error = f"{what} failed: {exc}"
            self.get_logger().error(self.last_error)
            return TransitionCallbackReturn.ERROR
        self._diag.publish_now()  # every state change is on /diagnostics at once
        return result

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the backend, check its devices, start the loop (safe command every cycle); after
        a fault (the backend still open) reset it: the backend's start-up runs again."""
        return self._transition("configure", self._configure)

    def _configure(self) -> TransitionCallbackReturn:
        if self._hold:
            ok, why = self._reset_in_place()
            if not ok:
                self.get_logger().error(f"configure: the fault is not cleared: {why}")
                return TransitionCallbackReturn.FAILURE
            self._hold = False
            self.get_logger().info(f"configured: fault reset ({why})")
            return TransitionCallbackReturn.SUCCESS
        self._open_error = ""
        self._open_exc = None
        try:
            self.backend = make_backend(self._settings.value, log=self.get_logger().info)
        except Exception as exc:  # a bus or file that cannot be opened
            self._open_exc = exc if isinstance(exc, STARTUP_ERRORS) else StartupError(str(exc))
            self._open_error = " ".join(str(exc).split()) or type(exc).__name__
            self.last_error = f"configure failed: {self._open_error}"
            if not self._autostart:  # a lifecycle manager's configure: stay, say how to retry
                self.get_logger().error(
                    f"{self.last_error}; unconfigured (retry: ros2 lifecycle set "
                    f"{self.get_fully_qualified_name()} configure)"
                )
            return TransitionCallbackReturn.FAILURE
        self.core = DriverCore(self.backend, self._params.value)
        self.requests = CoreRequests(self.core)
        self._stop.clear()
        self._closed = False
        self._loop, self.scheduler = self._make_loops()
        failed, text = self.core.start_backend()
        self._start_loop()
        if failed:  # latched in the backend: the loop sends only the safe frames
            self.last_error = text
            self.get_logger().error(f"configure: device start-up failed: {text}")
            self._hold = True
            return TransitionCallbackReturn.FAILURE
        if text:
            self.get_logger().info(text)
        self.get_logger().info(
            "configured: backend open, safe command applied; activate to command"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Accept commands (none held from before); refused while a fault is latched."""

        def body() -> TransitionCallbackReturn:
            assert self.core is not None
            if self.core.fault:
                self.get_logger().error(
                    f"activate refused: fault latched ({self.core.fault}); configure resets it"
                )
                return TransitionCallbackReturn.FAILURE
            self.slot.put(None)
            self._mark(True)
            self.get_logger().info("active: accepting commands")
            return TransitionCallbackReturn.SUCCESS

        return self._transition("activate", body)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The software stop: the safe command from the next cycle on, commands refused. With a
        fault latched this ends in the error path (ErrorProcessing, then unconfigured)."""

        def body() -> TransitionCallbackReturn:
            self._mark(False)
            self.slot.put(None)
            if self.core is not None and self.core.fault:
                return TransitionCallbackReturn.ERROR
            self.get_logger().warning(
                "inactive (software stop): safe command applied (motor 0), commands refused; "
                "activate resumes"
            )
            return TransitionCallbackReturn.SUCCESS

        return self._transition("deactivate", body)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the loop, apply the safe command, close the backend (a latched fault: the error
        path instead, the backend kept open)."""

        def body() -> TransitionCallbackReturn:
            if self.core is not None and self.core.fault:
                return TransitionCallbackReturn.ERROR
            self._teardown()
            return TransitionCallbackReturn.SUCCESS

        return self._transition("cleanup", body)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the loop, apply the safe command, close the backend."""

        def body() -> TransitionCallbackReturn:
            self._active = False
            self._hold = False
            self._teardown()
            return TransitionCallbackReturn.SUCCESS

        return self._transition("shutdown", body)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The error path (a latched fault): the safe command every cycle, the backend kept open,
        then unconfigured; configure resets the fault."""
        self._active = False
        self.slot.put(None)
        if self.core is not None:
            self._hold = True
            self.get_logger().error(
                f"fault latched ({self.core.fault or self.last_error}): unconfigured, safe "
                "command applied every cycle; configure (or ~/reset) resets it"
            )
        else:
            self.get_logger().error(f"error: unconfigured ({self.last_error})")
        self._diag.publish_now()
        return TransitionCallbackReturn.SUCCESS

    def _mark(self, active: bool) -> None:
        """Commands on or off from the next cycle on; that cycle's stamp becomes
        ``lifecycle_since_ns`` (the bag's evidence of the stop: segmentation cuts there)."""
        self._mark_cycles = 0 if self.core is None else self.core.counters["cycles"]
        self.lifecycle_since_ns = 0  # not known until that cycle (the status says so meanwhile)
        self._mark_pending = active
        self._active = active
        self._ever_active = self._ever_active or active

    def _start_loop(self) -> None:
        if self.lockstep:
            self._lock_thread = threading.Thread(
                target=self._lockstep_run, name="bam_driver_lockstep", daemon=True
            )
            self._lock_thread.start()
        else:
            self._loop.start()

    def _teardown(self) -> None:
        """Stop the loop, apply the safe command (motor 0), close the backend (if open)."""
        self._active = False
        self._stop.set()
        self.slot.wake()
        self.gate.wake()
        if self._lock_thread is not None:
            self._lock_thread.join(5.0)
            self._lock_thread = None
        self._loop.stop()
        if self.core is not None:
            self.core.close()  # DriverCore: safe command to the backend, then close it
            what = "stopped" if self._closed else "cleaned up"
            self.get_logger().info(f"{what}: safe command applied (motor 0), backend closed")
        self.core = None
        self.requests = None
        self.backend = None
        self._frame = None

    def _watch_fault(self) -> None:
        """A fault latched by the loop takes the lifecycle's error path (module doc)."""
        core = self.core
        if core is None or not core.fault or self._hold:
            return
        state = self.lifecycle_state
        if state == "active":
            self.trigger_deactivate()
        elif state == "inactive":
            self.trigger_cleanup()

    # ------------------------------------------------------------------ services
    def answer_tare(self, give_up: Any, **wait: Any) -> tuple[bool, str]:
        """``~/tare`` (the loop serves it between two cycles; refused without a loop)."""
        requests = self.requests
        if requests is None:
            return False, f"refused: the driver is {self.lifecycle_state} (configure it first)"
        return requests.answer_tare(give_up, **wait)

    def answer_reset(self, give_up: Any, **wait: Any) -> tuple[bool, str]:
        """``~/reset``: after a fault, configure (the fault reset) and activate; else clear what
        the core latched in place."""
        if self._hold:
            self.trigger_configure()
            if self.lifecycle_state != "inactive":
                return False, f"fault not cleared: {self.last_error or self.lifecycle_state}"
            self.trigger_activate()
            return self.lifecycle_state == "active", f"fault reset; {self.lifecycle_state}"
        if self.requests is None:
            return False, f"nothing to reset: the driver is {self.lifecycle_state}"
        return self.requests.answer_reset(give_up, **wait)

    def _reset_in_place(self) -> tuple[bool, str]:
        assert self.requests is not None
        return self.requests.answer_reset(lambda: self._closed)

    def close(self) -> None:
        """The shutdown transition (if not finalized yet), then the service helper. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self.lifecycle_state != "finalized":
            self.trigger_shutdown()
        if self.core is not None:  # a shutdown that did not run its callback
            self._teardown()
        self._helper.close()
        self._helper.destroy_node()

    # ------------------------------------------------------------------ command input
    def _check_commanders(self) -> None:
        """The one-commander rule (:class:`~bam_driver.commander_policy.CommanderPolicy`) on
        the graph's ``/bam/command`` publishers, 20 Hz on the steady clock."""
        self._watch_fault()
        infos = self.get_publishers_info_by_topic(Topics.COMMAND)
        event = self.commander.check([(i.node_namespace, i.node_name) for i in infos])
        if event == "fault":
            self.slot.put(None)
            why = self.commander.fault
            self.last_error = f"commands refused: {why}"
            self.get_logger().error(
                f"one-commander rule broken: {why}; refusing commands, "
                "safe command applied (motor 0)"
            )
            self._diag.publish_now()
        elif event == "recovered":
            self.get_logger().info("one commander again: accepting commands")
            self._diag.publish_now()

    def _on_command(self, data: bytes) -> None:
        if not self.commander.admits():
            return
        try:
            stamp, effort = command_from_cdr(data)
        except ContractError as exc:
            self.commands_rejected += 1
            self._warn_rejected(str(exc))
            return
        core = self.core
        if core is None:  # unconfigured: no loop to hand it to
            self.commands_refused_inactive += 1
            return
        pub_stamp, pub_mono = self._published
        why = core.admit_command(stamp, pub_stamp)
        if why:
            self._warn_rejected(why)
            return
        if stamp == pub_stamp:
            self._latency.record(time.monotonic_ns() - pub_mono)
        if not self._active:  # held for lockstep's answer check, never applied (_cycle)
            self.commands_refused_inactive += 1
        self.slot.put((stamp, effort))

    def _on_target_switch(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name != SWITCH_STATUS:
                continue
            try:
                switch = TargetSwitch.from_values({kv.key: kv.value for kv in status.values})
            except ValueError as exc:
                self.get_logger().warning(f"ignored a target switch: {exc}")
                continue
            self._follow.append((dict(switch.trajectory), switch.from_ns))

    def _warn_rejected(self, why: str) -> None:
        self.last_error = why
        self.get_logger().warning(f"rejected command: {why}", throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ cycles
    def _cycle(self, now: int, k: int) -> None:
        """Tare/reset requests, one DriverCore cycle (its list path) with the newest command,
        then the samples stamped ``now``."""
        core = self.core
        requests = self.requests
        if core is None or requests is None:
            return
        requests.between_cycles()
        while self._follow:
            trajectory, from_ns = self._follow.popleft()
            try:
                self.get_logger().info(self.backend.follow_target(trajectory, from_ns, now))
            except ValueError as exc:
                self.get_logger().warning(f"ignored a target switch: {exc}")
        cmd = self.slot.command if self._active else None  # inactive: the safe command
        r = (
            core.cycle_lists(now, None, None)
            if cmd is None
            else core.cycle_lists(now, cmd[1], cmd[0])
        )
        self._frame = frame = SensorFrame(now, *r)
        if self._mark_pending is not None:
            self.lifecycle_since_ns = now
            if not self._mark_pending:
                self.last_stop_cycles = core.counters["cycles"] - self._mark_cycles
                self.last_stop_motor_nm = float(r[6][3])
            self._mark_pending = None
        self._publish(frame, k)

    def _publish(self, frame: SensorFrame, k: int) -> None:
        stamp = frame.stamp_ns
        if self._pub_clk is not None:  # lockstep: the sim time first
            ns_to_stamp(stamp, self._clk.clock)
            self._pub_clk.publish(self._clk)
        wrench = wrench_cdr(stamp, FT_FRAME, frame.force, frame.torque)
        joint_state = joint_state_cdr(stamp, frame.position, frame.velocity)
        self._published = (stamp, time.monotonic_ns())
        self._pub_wr.publish(wrench)
        self._pub_js.publish(joint_state)
        if k % self._decim == 0:
            fill_actuator_state(self._act, stamp, frame.currents)
            self._pub_act.publish(self._act)

    def _rt_cycle(self, k: int, _deadline_ns: int) -> None:
        self._cycle(self._now_ns(), k)

    def _recorder_has(self, stamp_ns: int) -> bool:
        """The lockstep start-up hold: a recorder has written the sample stamped ``stamp_ns``
        on every stream it expects (its progress), or none is waited for
        (``lockstep_wait_recorder`` false) and none is matched on ``/bam/recorder/progress``."""
        if not self._ever_active:  # the first step waits for the first activate (module doc)
            return False
        rec = self.gate.recorded_ns
        if rec is not None and rec >= stamp_ns:
            return True
        sub = self._progress_sub
        return not self._wait_recorder and (sub is None or sub.get_publisher_count() == 0)

    def _on_end(self) -> None:
        """The lockstep run's last sample is answered (``lockstep_end_s``): the statuses go out
        once more, so a recording holds the run's final counts."""
        self.get_logger().info(
            f"lockstep: last sample (device time "
            f"{self.scheduler.stamp(self.scheduler.steps - 1) * 1e-9:.3f} s) answered; "
            "holding until stopped"
        )
        self._diag.publish_now()

    def _lockstep_run(self) -> None:
        try:
            self.scheduler.run(
                lambda k, now: self._cycle(now, k),
                lambda: self._publish(self._frame, 1),  # type: ignore[arg-type]
            )
        except Exception as exc:  # report; the node keeps serving diagnostics
            self.last_error = f"lockstep loop failed: {exc!r}"
            self.get_logger().error(self.last_error)

    # ------------------------------------------------------------------ diagnostics
    def _loop_status(self) -> Any:
        name = f"{status_label(self)}: loop"
        if self.lockstep:
            return health_status(name, self.scheduler.health())
        return loop_status(name, self._loop.stats())

    def _state(self) -> Any:
        frame = self._frame
        return state_health(
            self.core,
            None if frame is None else bool(frame.safe),
            {
                "commands_refused_inactive": self.commands_refused_inactive,
                "lifecycle_since_ns": self.lifecycle_since_ns,
                "last_stop_cycles": self.last_stop_cycles,
                "last_stop_motor_nm": self.last_stop_motor_nm,
                "backend": self._settings.value.backend,
                "lockstep": self.lockstep,
                "commands_rejected": self.commands_rejected,
                "lockstep_timeouts": self.scheduler.timeouts,
                "lockstep_steps": self.scheduler.steps,
                **self.commander.counts,
                "last_error": self.last_error,
                **self._latency.snapshot("latency"),
            },
            lifecycle=self.commanding_state,
        )

    def _commander(self) -> Any:
        counts = {} if self.core is None else self.core.command_counts
        return self.commander.health(counts, self.commands_rejected)


def main(argv: Sequence[str] | None = None) -> int:
    """``driver --ros-args --params-file config/driver.yaml [-p lockstep:=true ...]``."""
    return run_nodes(lambda _args: [DriverNode()], argv)
