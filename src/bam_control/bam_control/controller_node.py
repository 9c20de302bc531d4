"""ROS 2 node of the interaction controller: one :class:`InteractionController` step per sample.

Every decision lives in :class:`bam_control.command_stage.CommandStage` (sample assembly by
:class:`bam_control.sample_assembler.SampleAssembler`, enable, watchdog, status); this node parses
the messages, passes them on with the node clock's now, and publishes the commands it gets back.

Inputs (best effort, depth 1): ``/bam/joint_states`` (q, q̇), ``/bam/wrench`` (f_u in
``bam_ft_sensor``), ``/bam/ve/wrench`` (f_ve in ``bam_base``). Output: ``/bam/command`` stamped with
the joint-state sample's stamp, so the driver can match the answer to its sample. All four are
received raw and published as bytes, through the CDR converters of :mod:`bam_msgs_py.convert`
(the same checks as the message converters, no message objects per sample).

Assembly by stamp (:mod:`bam_control.sample_assembler`): the driver publishes the wrench and the
joint state of one cycle with the same stamp S, a VE node answers with f_ve stamped S. The
parameter ``assembly`` says what a step waits for: ``same_sample`` steps S once the set is
complete (f_ve of S included), or with what is there when the next sample arrives;
``newest_ve`` steps S once its joint state and wrench are in, with the newest f_ve (at most
``ve_timeout_s`` old); ``auto`` (default) is ``same_sample`` under ``use_sim_time`` (lockstep)
and ``newest_ve`` in real time. ``/diagnostics`` says the mode (``assembly``) and the age of the
f_ve used (``ve_age_p50_us``, ``ve_age_p99_us``). Each
stamp is stepped at most once; inputs stamped in the future or too far in the past are rejected
and counted; a gap in sample time longer than ``sensor_timeout_s`` resets the integrators first.

Watchdog. When no joint state has arrived for ``sensor_timeout_s`` (steady clock) the node is
``stale``: it sends nothing (the driver's command watchdog applies its safe command) and says so
in its diagnostics and log; the next sample resumes control. Real time only: on simulated time
(lockstep) the device's time stands still while no sample comes, and the pending sample is the
one the driver waits for (:mod:`bam_control.command_stage`).

Services: ``~/enable`` (std_srvs/SetBool; disabled → all-zero commands, still one per sample;
re-enable resets the integrators and starts the enable ramp) and ``~/reset`` (std_srvs/Trigger).
Every :class:`ControllerParams` field is a ROS parameter (descriptors from its metadata); a set is
validated by ControllerParams (an invalid value is rejected with the reason, the old value stays)
and applied with ``InteractionController.set_params`` (no jump in u); a change of ``mode`` takes
effect at the first sample stamped after ``mode_switch_after_s`` (set both in one request to
schedule a switch at a device-time instant: ``bam demo`` does).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import State as LifecycleStateMsg
from lifecycle_msgs.msg import TransitionEvent
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from bam_control.command_stage import Command, CommandStage
from bam_control.params import ControllerParams
from bam_msgs_py.convert import command_cdr, joint_state_from_cdr, wrench_from_cdr
from bam_msgs_py.diagnostics import DiagnosticsPublisher, health_status, status_label
from bam_msgs_py.names import BASE_FRAME, FT_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.node_process import clock_ns, run_nodes
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.protections import COMPONENT as PROTECTIONS
from bam_msgs_py.protections import ProtectionLog, protections_health
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, STREAM_PUB_QOS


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
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self.stage = CommandStage(
            self._params.value,
            self.get_logger(),
            sim_time=sim_time,
            on_switch=lambda: self._diag.publish_now(),
        )
        self.controller = self.stage.controller
        self._now_ns = clock_ns(self.get_clock())
        self._pub = self.create_publisher(JointState, Topics.COMMAND, STREAM_PUB_QOS)
        for msg_type, topic, callback in (
            (JointState, Topics.JOINT_STATES, self._on_joint_state),
            (WrenchStamped, Topics.WRENCH, self._on_wrench),
            (WrenchStamped, Topics.VE_WRENCH, self._on_ve),
        ):
            self.create_subscription(msg_type, topic, callback, SENSOR_QOS, raw=True)
        self._driver_stopped = False  # the driver was stopped since its first activate
        self.create_subscription(
            TransitionEvent, Topics.DRIVER_TRANSITIONS, self._on_driver_transition, STATE_QOS
        )
        self.create_service(SetBool, "~/enable", self._srv_enable)
        self.create_service(Trigger, "~/reset", self._srv_reset)
        # graph query (VE publisher present?) and the stale-sensor check: 20 Hz, steady clock
        from rclpy.clock import Clock, ClockType

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watch = self.create_timer(0.05, self._watchdog, clock=steady)
        self.stage.set_ve_publishers(self.count_publishers(Topics.VE_WRENCH))
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(
            lambda: health_status(f"{status_label(self)}: state", self.stage.health()),
            "state",
        )
        self.protections = ProtectionLog(self.get_logger())
        self.protections.update(self.params.weakenings())
        self._diag.add(
            lambda: health_status(
                f"{status_label(self)}: {PROTECTIONS}", protections_health(self.protections.active)
            ),
            PROTECTIONS,
        )

    # ------------------------------------------------------------------ parameters / services
    @property
    def params(self) -> ControllerParams:
        return self._params.value

    def _on_params(self, p: ControllerParams) -> None:
        # A new mode comes on at the first sample stamped after mode_switch_after_s, like an
        # enable (ramped in, no bump); the stage then calls on_switch: /diagnostics says so at
        # once, with the sample it took effect at (mode_since_ns). A protection weakened or
        # restored is on /diagnostics, so in the bag, from that moment too.
        self.stage.set_params(p)
        if self.protections.update(p.weakenings()):
            self._diag.publish_now()

    def _on_driver_transition(self, event: TransitionEvent) -> None:
        """The driver active again after a stop (deactivate, or a fault's error path): reset and
        ramp in. Its first activate is not a resume (nothing wound up; and in lockstep a reset
        at whichever sample the event happens to arrive would make a run irreproducible)."""
        goal = event.goal_state.id
        if goal in (
            LifecycleStateMsg.PRIMARY_STATE_INACTIVE,
            LifecycleStateMsg.PRIMARY_STATE_UNCONFIGURED,
        ) and event.start_state.id in (
            LifecycleStateMsg.TRANSITION_STATE_DEACTIVATING,
            LifecycleStateMsg.TRANSITION_STATE_ERRORPROCESSING,
        ):
            self._driver_stopped = True
        elif goal == LifecycleStateMsg.PRIMARY_STATE_ACTIVE and self._driver_stopped:
            self._driver_stopped = False
            self.stage.driver_resumed()

    def _srv_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        resp.message = self.stage.set_enabled(bool(req.data))
        resp.success = True
        return resp

    def _srv_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.controller.reset()
        resp.success = True
        resp.message = "integrators and free-mode flags reset"
        return resp

    # ------------------------------------------------------------------ inputs
    def _on_joint_state(self, data: bytes) -> None:
        try:
            stamp, q, qd = joint_state_from_cdr(data)
        except ContractError as exc:
            self.stage.reject("rejected_joint_state", str(exc))
            return
        t0 = time.perf_counter_ns()
        now = self._now_ns()
        self._send(self.stage.joint_state(stamp, q, qd, now, time.monotonic()), t0)

    def _on_wrench(self, data: bytes) -> None:
        try:
            stamp, force, _ = wrench_from_cdr(data, FT_FRAME)
        except ContractError as exc:
            self.stage.reject("rejected_wrench", str(exc))
            return
        t0 = time.perf_counter_ns()
        self._send(self.stage.wrench(stamp, force, self._now_ns()), t0)

    def _on_ve(self, data: bytes) -> None:
        try:
            stamp, force, _ = wrench_from_cdr(data, BASE_FRAME)
        except ContractError as exc:
            self.stage.reject("rejected_ve", str(exc))
            return
        t0 = time.perf_counter_ns()
        self._send(self.stage.ve_force(stamp, force, self._now_ns()), t0)

    def _send(self, commands: list[Command], t0: int) -> None:
        """Publish the commands an input gave (its handling began at ``t0``, perf counter)."""
        for command in commands:
            try:
                data = command_cdr(command[0], command[1])
            except ContractError as exc:
                self.stage.reject("step_errors", f"command not sendable: {exc}")
                continue
            self._pub.publish(data)
            self.stage.sent(command, t0)

    def _watchdog(self) -> None:
        self.stage.set_ve_publishers(self.count_publishers(Topics.VE_WRENCH))
        self.stage.check_stale(time.monotonic())


def main(argv: Sequence[str] | None = None) -> int:
    """``controller --ros-args --params-file config/controller.yaml``."""
    return run_nodes(lambda _args: [ControllerNode()], argv)
