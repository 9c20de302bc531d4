"""ROS 2 node of the BAM driver: the graph's one clock, wrapping :class:`DriverCore`.

Each cycle serves the tare/reset requests (:class:`~bam_driver.handshake.CoreRequests`), runs
``DriverCore.cycle_lists`` with the newest command (watchdog, validation, backend step, velocity,
tare), then publishes the samples (:mod:`bam_driver.driver_streams`: ``/bam/wrench``,
``/bam/joint_states``, every ``actuator_state_decimation``-th cycle ``/bam/actuator_state``). A
command is taken only through the one-commander rule (:class:`~bam_driver.commander_policy.
CommanderPolicy`, graph check at 20 Hz, steady clock) and DriverCore's command-stamp gate.
Diagnostics at 1 Hz (:mod:`bam_driver.driver_diagnostics`): loop, state (with the command
latency: sample published → answering command received, steady clock), guard, commander,
protections, can.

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

The lifecycle (a managed node; configure, activate, the software stop, the fault's error path):
:mod:`bam_driver.driver_lifecycle`.

Shutdown (SIGINT/SIGTERM via :func:`bam_msgs_py.node_process.run_nodes`, or :meth:`close`): the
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
from sensor_msgs.msg import JointState

from bam_driver.commander_policy import CommanderPolicy
from bam_driver.driver_core import DriverCore, SensorFrame
from bam_driver.driver_diagnostics import driver_diagnostics
from bam_driver.driver_lifecycle import ManagedDriver
from bam_driver.driver_params import DriverParams
from bam_driver.driver_streams import SampleStreams
from bam_driver.handshake import CoreRequests
from bam_driver.lockstep import CommandSlot, RecorderGate
from bam_driver.node_settings import DriverNodeSettings, describe, driver_defaults
from bam_driver.services_node import DriverServices
from bam_msgs_py.convert import command_from_cdr, stamp_to_ns
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import ContractError, NodeNames, Topics
from bam_msgs_py.node_process import clock_ns, run_nodes, startup_of
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.protections import ProtectionLog
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, SWITCH_QOS
from bam_msgs_py.settings import merge
from bam_msgs_py.target_switch import STATUS_NAME as SWITCH_STATUS
from bam_msgs_py.target_switch import TargetSwitch


class DriverNode(ManagedDriver):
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
        self._stop = threading.Event()
        self.slot = CommandSlot(self._stop, notify=self.lockstep)
        self._latency = ExecStats()
        self._now_ns = clock_ns(self.get_clock())
        self.commands_rejected = 0  # /bam/command messages that break the contract
        self.last_error = ""
        self._frame: SensorFrame | None = None
        self._closed = False
        self.streams = SampleStreams(
            self, decimation=s.actuator_state_decimation, lockstep=self.lockstep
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
        # Read-only settings: a weakened protection lasts the driver's life; said once, loudly.
        self.protections = ProtectionLog(self.get_logger())
        self.protections.update(p.guard.weakenings())
        self._diag = driver_diagnostics(self)
        self.get_logger().info(describe(s, p))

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
        pub_stamp, pub_mono = self.streams.published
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
        self.streams.publish(frame, k)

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
                lambda: self.streams.publish(self._frame, 1),  # type: ignore[arg-type]
            )
        except Exception as exc:  # report; the node keeps serving diagnostics
            self.last_error = f"lockstep loop failed: {exc!r}"
            self.get_logger().error(self.last_error)


def main(argv: Sequence[str] | None = None) -> int:
    """``driver --ros-args --params-file config/driver.yaml [-p lockstep:=true ...]``."""
    return run_nodes(lambda _args: [DriverNode()], argv)
