"""ROS 2 node of the interaction controller: one :class:`InteractionController` step per sample.

Inputs (best effort, depth 1): ``/bam/joint_states`` (q, q̇), ``/bam/wrench`` (f_u in
``bam_ft_sensor``), ``/bam/ve/wrench`` (f_ve in ``bam_base``). Output: ``/bam/command`` stamped with
the joint-state sample's stamp, so the driver can match the answer to its sample.

Assembly by stamp. The driver publishes the wrench and the joint state of one cycle with the same
stamp S; a VE node answers the joint state with f_ve stamped S. The node steps for S as soon as
the set is complete (joint state + wrench, + f_ve while a VE publisher exists), or, if it is not
complete, when the next joint-state sample arrives ("use what is there": the newest wrench, and
f_ve only if it is at most ``ve_timeout_s`` older than S, else None = free motion). A wrench older
than ``sensor_timeout_s`` at S gives no command (counted). Each stamp is stepped at most once.

Watchdog. When no joint state has arrived for ``sensor_timeout_s`` (steady clock) the node is
``stale``: it sends nothing (the driver's command watchdog applies its safe command) and says so
in its diagnostics and log; the next sample resumes control. A gap in sample time longer than
``sensor_timeout_s`` resets the integrators first (judged on stamps, not on the wall clock, so a
lockstep run stays reproducible through machine stalls).

Services: ``~/enable`` (std_srvs/SetBool; disabled → all-zero commands, still one per sample;
re-enable resets the integrators and starts the enable ramp) and ``~/reset`` (std_srvs/Trigger).
Every :class:`ControllerParams` field is a ROS parameter (descriptors from its metadata); a set is
validated by ControllerParams (an invalid value is rejected with the reason, the old value stays)
and applied with ``InteractionController.set_params`` (no jump in u).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_msgs_py.convert import fill_command, joint_state_from_msg, wrench_from_msg
from bam_msgs_py.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, dict_status
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import BASE_FRAME, FT_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
from bam_msgs_py.run_node import clock_ns, run_nodes

_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_DT_NOMINAL_S = 0.001
_DT_MAX_S = 0.05
"""A step after a longer gap integrates at most this long (s): a stall must not kick the
integrators."""
_FUTURE_TOL_NS = 250_000_000
"""An input stamped more than this after the node clock's now is from the future: rejected and
counted (the driver stamps with the same clock, or with the sim time this node reads on /clock),
so a forged far-future stamp cannot make every later real sample look like a duplicate."""


class ControllerNode(Node):
    """The interaction controller as an event-driven node (module docstring)."""

    def __init__(self, *, node_name: str = NodeNames.CONTROLLER, **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self._params = ParameterBinding(
            self,
            ControllerParams(),
            validate=ControllerParams.from_mapping,
            on_change=self._on_params,
        )
        p = self._params.value
        self.controller = InteractionController(p)
        self._timeout_ve_ns = round(p.ve_timeout_s * 1e9)
        self._timeout_sensor_ns = round(p.sensor_timeout_s * 1e9)
        self.enabled = True
        self.counts = {
            "samples": 0,
            "steps": 0,
            "steps_complete": 0,
            "steps_partial": 0,
            "rejected_joint_state": 0,
            "rejected_wrench": 0,
            "rejected_ve": 0,
            "no_wrench": 0,
            "ve_absent_steps": 0,
            "step_errors": 0,
            "stale_events": 0,
            "duplicates": 0,
            "gap_resets": 0,
            "rejected_stamp_future": 0,
            "rejected_stamp_past": 0,
        }
        self.last_error = ""
        self._exec = ExecStats()
        self._now_ns = clock_ns(self.get_clock())
        # pending joint sample (stamp, q, qd) not yet stepped; newest wrench and VE samples
        self._pending: tuple[int, Any, Any] | None = None
        self._wrench: tuple[int, Any] | None = None
        self._ve: tuple[int, Any] | None = None
        self._last_step_stamp: int | None = None
        self._last_arrival = time.monotonic()
        self._seen_sample = False
        self.stale = False
        self._ve_publishers = 0
        self._last_out: Any = None
        self._msg = JointState()
        self._pub = self.create_publisher(JointState, Topics.COMMAND, STREAM_PUB_QOS)
        self.create_subscription(JointState, Topics.JOINT_STATES, self._on_joint_state, SENSOR_QOS)
        self.create_subscription(WrenchStamped, Topics.WRENCH, self._on_wrench, SENSOR_QOS)
        self.create_subscription(WrenchStamped, Topics.VE_WRENCH, self._on_ve, SENSOR_QOS)
        self.create_service(SetBool, "~/enable", self._srv_enable)
        self.create_service(Trigger, "~/reset", self._srv_reset)
        # graph query (VE publisher present?) and the stale-sensor check: 20 Hz, steady clock
        from rclpy.clock import Clock, ClockType

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watch = self.create_timer(0.05, self._watchdog, clock=steady)
        self._refresh_graph()
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(self._status, "state")

    # ------------------------------------------------------------------ parameters / services
    @property
    def params(self) -> ControllerParams:
        return self._params.value

    def _on_params(self, p: ControllerParams) -> None:
        old_mode = self.controller.params.mode
        self.controller.set_params(p)
        self._timeout_ve_ns = round(p.ve_timeout_s * 1e9)
        self._timeout_sensor_ns = round(p.sensor_timeout_s * 1e9)
        self.get_logger().info("controller parameters changed")
        if p.mode != old_mode:
            # A new mode comes on like an enable (ramped in, no bump), and /diagnostics says so at
            # once, so a recording's segments start where the mode really changed.
            self.controller.start_ramp()
            self._diag.publish_now()

    def _srv_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        want = bool(req.data)
        if want and not self.enabled:
            self.controller.reset()
            self.controller.start_ramp()
        self.enabled = want
        resp.success = True
        resp.message = "enabled" if want else "disabled: all-zero commands"
        self.get_logger().info(resp.message)
        return resp

    def _srv_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.controller.reset()
        resp.success = True
        resp.message = "integrators and free-mode flags reset"
        return resp

    # ------------------------------------------------------------------ inputs
    def _reject(self, key: str, why: str) -> None:
        self.counts[key] += 1
        self.last_error = why
        self.get_logger().warning(f"{key}: {why}", throttle_duration_sec=1.0)

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            s = joint_state_from_msg(msg)
        except ContractError as exc:
            self._reject("rejected_joint_state", str(exc))
            return
        if self._bad_stamp(s.stamp_ns, "joint state"):
            return
        last = self._last_step_stamp
        pending = self._pending
        if (last is not None and s.stamp_ns < last) or (
            pending is not None and s.stamp_ns < pending[0]
        ):
            # older than what was stepped/pending: reordered or replayed; never displaces the
            # pending sample
            self._reject(
                "rejected_stamp_past",
                f"joint state stamp {s.stamp_ns} ns is older than the newest sample",
            )
            return
        self._last_arrival = time.monotonic()  # only valid samples keep the watchdog quiet
        self.counts["samples"] += 1
        if self.stale:
            self.stale = False
            self.get_logger().info("sensor data back: resuming control")
        last = self._last_step_stamp
        if last is not None and s.stamp_ns - last > self._timeout_sensor_ns:
            # a gap in *sample time* (not wall time, so lockstep runs stay reproducible through
            # machine stalls): the integrators hold a stale history, start from zero
            self.controller.reset()
            self.counts["gap_resets"] += 1
        self._seen_sample = True
        pending = self._pending
        if pending is not None and pending[0] < s.stamp_ns:
            self._step(pending, complete=False)  # newer sample: use what is there
        self._pending = (s.stamp_ns, s.position, s.velocity)
        self._try_step()

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            w = wrench_from_msg(msg, FT_FRAME)
        except ContractError as exc:
            self._reject("rejected_wrench", str(exc))
            return
        if self._bad_stamp(w.stamp_ns, "wrench"):
            return
        self._wrench = (w.stamp_ns, w.force)
        self._try_step()

    def _on_ve(self, msg: WrenchStamped) -> None:
        try:
            w = wrench_from_msg(msg, BASE_FRAME)
        except ContractError as exc:
            self._reject("rejected_ve", str(exc))
            return
        if self._bad_stamp(w.stamp_ns, "VE wrench"):
            return
        self._ve = (w.stamp_ns, w.force)
        self._try_step()

    def _bad_stamp(self, stamp_ns: int, what: str) -> bool:
        """Reject (and count) an input stamped in the future, or older than the newest joint
        sample by more than sensor_timeout_s (it could only displace a current one)."""
        now = self._now_ns()
        if stamp_ns > now + _FUTURE_TOL_NS:
            self._reject(
                "rejected_stamp_future",
                f"{what} stamped {(stamp_ns - now) * 1e-9:.3f} s in the future",
            )
            return True
        newest = self._pending[0] if self._pending is not None else self._last_step_stamp
        if newest is not None and stamp_ns < newest - self._timeout_sensor_ns:
            self._reject(
                "rejected_stamp_past",
                f"{what} stamped {(newest - stamp_ns) * 1e-9:.3f} s before the newest sample",
            )
            return True
        return False

    def _try_step(self) -> None:
        pending = self._pending
        if pending is None:
            return
        stamp = pending[0]
        if self._wrench is None or self._wrench[0] != stamp:
            return
        if self._ve_publishers > 0 and (self._ve is None or self._ve[0] != stamp):
            return
        self._step(pending, complete=True)

    # ------------------------------------------------------------------ the step
    def _step(self, pending: tuple[int, Any, Any], complete: bool) -> None:
        self._pending = None
        stamp, q, qd = pending
        last = self._last_step_stamp
        if last is not None and stamp <= last:
            self.counts["duplicates"] += 1
            return
        t0 = time.perf_counter_ns()
        wrench = self._wrench
        if wrench is None or abs(stamp - wrench[0]) > self._timeout_sensor_ns:
            self.counts["no_wrench"] += 1
            return
        ve = self._ve
        f_ve = None
        if ve is not None and self._ve_publishers > 0 and 0 <= stamp - ve[0] <= self._timeout_ve_ns:
            f_ve = ve[1]
        if f_ve is None:
            self.counts["ve_absent_steps"] += 1
        dt = _DT_NOMINAL_S if last is None else min((stamp - last) * 1e-9, _DT_MAX_S)
        self._last_step_stamp = stamp
        if self.enabled:
            try:
                out = self.controller.step_lists(dt, q, qd, wrench[1], f_ve)
            except ValueError as exc:
                self._reject("step_errors", str(exc))
                return
            self._last_out = out
            effort = out[0]
        else:
            effort = _ZERO4
        try:
            fill_command(self._msg, stamp, effort)
        except ContractError as exc:
            self._reject("step_errors", f"command not sendable: {exc}")
            return
        self._pub.publish(self._msg)
        self.counts["steps"] += 1
        self.counts["steps_complete" if complete else "steps_partial"] += 1
        self._exec.record(time.perf_counter_ns() - t0)

    # ------------------------------------------------------------------ watchdog / status
    def _refresh_graph(self) -> None:
        n = self.count_publishers(Topics.VE_WRENCH)
        if n != self._ve_publishers:
            self.get_logger().info(
                f"VE publishers on {Topics.VE_WRENCH}: {n}" + ("" if n else " (free motion)")
            )
        self._ve_publishers = n

    def _watchdog(self) -> None:
        self._refresh_graph()
        if not self._seen_sample:
            return
        age = time.monotonic() - self._last_arrival
        if age > self.params.sensor_timeout_s and not self.stale:
            self.stale = True
            self.counts["stale_events"] += 1
            self._pending = None
            self.get_logger().warning(
                f"no joint state for {age * 1e3:.0f} ms (> sensor_timeout_s): not commanding; "
                "the driver's watchdog applies its safe command"
            )

    def _status(self) -> Any:
        out = self._last_out  # a step_lists result: (actuator, u, u_raw, e, free, motor, F)
        free = out[4] if out is not None else (False, False, False)
        values: dict[str, Any] = {
            "mode": self.params.mode,
            "enabled": self.enabled,
            "stale": self.stale,
            "ve_publishers": self._ve_publishers,
            "free_yaw": free[0],
            "free_pitch": free[1],
            "free_linear": free[2],
            "motor_mode": bool(out[5]) if out is not None else False,
            "ramp": self.controller.ramp,
            **self.counts,
            "last_error": self.last_error,
        }
        values.update(self._exec.snapshot("step"))
        if self.stale:
            return dict_status(
                f"{self.get_name()}: state",
                values,
                ERROR,
                "ERROR: sensor data stale, not commanding",
            )
        bad = (
            self.counts["rejected_joint_state"]
            + self.counts["rejected_wrench"]
            + self.counts["rejected_ve"]
            + self.counts["step_errors"]
            + self.counts["rejected_stamp_future"]
            + self.counts["rejected_stamp_past"]
        )
        level = WARN if bad or not self.enabled else OK
        msg = "disabled" if not self.enabled else (f"{bad} rejected inputs" if bad else "")
        return dict_status(f"{self.get_name()}: state", values, level, msg)


def main(argv: Sequence[str] | None = None) -> int:
    """``controller --ros-args --params-file config/controller.yaml``."""
    return run_nodes(lambda _args: [ControllerNode()], argv)
