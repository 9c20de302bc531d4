"""The small rclpy node of ``bam demo`` and ``bam study`` (a ROS shell of :mod:`bam_bringup.demo`
and :mod:`bam_bringup.study_runner`): it follows the device time, sets parameters through the
nodes' parameter services (the controller applies a mode change at a device-time instant:
``mode_switch_after_s``; the task node a new dot: ``switch_after_s``), calls their services,
publishes a study's trial marks (:mod:`bam_msgs_py.study_marks`), keeps the latest of every
``/diagnostics`` status and sees the lockstep driver end its run (its loop status says
``ended``)."""

from __future__ import annotations

import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from bam_msgs_py.convert import ns_to_stamp
from bam_msgs_py.diagnostics import dict_status
from bam_msgs_py.names import NodeNames, Topics, label_in, namespace_of, resolve
from bam_msgs_py.node_process import BackgroundSpinner
from bam_msgs_py.qos import STATE_QOS
from bam_msgs_py.study_marks import STATUS_NAME as MARK_STATUS
from bam_msgs_py.study_marks import TrialMark

RESEND_AFTER_S = 2.0
"""Wall time (s) after which an unanswered parameter request is sent again (then 4, 8, ... s)."""


class DemoOperator:
    """Node ``bam_demo`` in its own context, spun in a background thread. ``sim_time_s`` is the
    device time (s) from ``/bam/actuator_state``'s stamps (the driver's decimated stream, 100 Hz
    at 1 kHz: a follower of the device time at 1 kHz, such as a ``/clock`` subscription, would
    cost this process a callback per cycle): in lockstep the stamps are the simulated time
    itself, in real time the time since the first one."""

    def __init__(self, name: str = "bam_demo", namespace: str = "/", lockstep: bool = True) -> None:
        self.namespace = namespace_of(namespace)
        """The graph's namespace: its topics, its nodes' services, its nodes' statuses."""
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, namespace=self.namespace, context=self.context)
        self.sim_time_s = 0.0
        self.stamp_ns: int | None = None
        """The newest device time seen (ns, the samples' clock: the actuator-state stamps); None
        before the first."""
        self.statuses: dict[str, dict[str, str]] = {}
        """The latest values of every ``/diagnostics`` status of the graph's nodes, by name
        (without the namespace: ``bam_driver: loop``)."""
        self._marks = self.node.create_publisher(DiagnosticArray, Topics.STUDY_TRIAL, STATE_QOS)
        self.driver_ended = False
        """The lockstep driver has answered its last sample (``lockstep_end_s``) and holds."""
        self._t0_ns: int | None = 0 if lockstep else None
        self.node.create_subscription(JointState, Topics.ACTUATOR_STATE, self._on_state, STATE_QOS)
        self.node.create_subscription(
            DiagnosticArray, Topics.DIAGNOSTICS, self._on_diagnostics, STATE_QOS
        )
        self._spinner = BackgroundSpinner(
            SingleThreadedExecutor(context=self.context), "bam_demo_spin"
        )
        self._spinner.executor.add_node(self.node)
        self._spinner.start()

    def _on_state(self, msg: Any) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._t0_ns is None:
            self._t0_ns = ns
        self.stamp_ns = max(self.stamp_ns or ns, ns)
        self.sim_time_s = max(self.sim_time_s, (ns - self._t0_ns) * 1e-9)

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            name = label_in(status.name, self.namespace)
            if name is None:  # another graph's node
                continue
            values = {kv.key: kv.value for kv in status.values}
            self.statuses[name] = values
            if name == f"{NodeNames.DRIVER}: loop" and values.get("ended") == "true":
                self.driver_ended = True

    def device_stamp_s(self, device_time_s: float, timeout_s: float = 30.0) -> float:
        """The sample stamp (s, the samples' clock) at ``device_time_s`` of device time: the
        same in lockstep (sim time from 0), the first sample's stamp + it in real time (waits
        for a first actuator state, RuntimeError after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        while self._t0_ns is None:
            if time.monotonic() > deadline:
                raise RuntimeError("no device time: no /bam/actuator_state came")
            time.sleep(0.01)
        return self._t0_ns * 1e-9 + device_time_s

    def schedule_controller_mode(self, mode: str, after_s: float, timeout_s: float = 30.0) -> None:
        """Set the controller's ``mode`` to take effect at the first sample stamped after
        ``after_s`` (``mode_switch_after_s``, one atomic set); RuntimeError if it does not
        answer in ``timeout_s`` or refuses (with its reason)."""
        self.set_parameters(
            NodeNames.CONTROLLER,
            {"mode_switch_after_s": float(after_s), "mode": mode},
            timeout_s,
        )

    def _call(
        self,
        srv_type: Any,
        name: str,
        request: Any,
        timeout_s: float,
        resend_after_s: float | None = None,
    ) -> Any:
        """Call ``name`` once and wait for its answer; with ``resend_after_s`` (an idempotent
        request only) send it again each time that long passes unanswered, the wait doubling,
        and take the first answer. A fresh client can lose its first request or its answer:
        the service is "ready" once the request's path is matched, and the answer's path may
        not be yet, or the match is a server that just exited (a VE node swapped for one of
        the same name)."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise RuntimeError(f"the service {name} did not appear")
            futures = [client.call_async(request)]
            now = time.monotonic()
            deadline = now + timeout_s
            wait_s = resend_after_s
            resend_at = now + wait_s if wait_s is not None else None
            while not any(f.done() for f in futures):
                now = time.monotonic()
                if now > deadline:
                    sent = f" (sent {len(futures)} times)" if len(futures) > 1 else ""
                    raise RuntimeError(f"{name} did not answer in {timeout_s:g} s{sent}")
                if resend_at is not None and wait_s is not None and now > resend_at:
                    futures.append(client.call_async(request))
                    wait_s *= 2.0
                    resend_at = now + wait_s
                time.sleep(0.01)
            return next(f for f in futures if f.done()).result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(
        self, node_name: str, values: dict[str, Any], timeout_s: float = 30.0
    ) -> None:
        """Set ``values`` on ``node_name`` in one atomic request; RuntimeError if it does not
        answer in ``timeout_s`` or refuses (with its reason)."""
        req = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        result = self._call(
            SetParametersAtomically,
            f"{resolve(node_name, self.namespace)}/set_parameters_atomically",
            req,
            timeout_s,
            resend_after_s=RESEND_AFTER_S,  # setting the same values twice is harmless
        ).result
        if not result.successful:
            raise RuntimeError(f"{node_name} refused {sorted(values)}: {result.reason}")

    def trigger(self, service: str, timeout_s: float = 30.0) -> str:
        """Call the std_srvs/Trigger ``service``; its message (RuntimeError if it failed)."""
        from std_srvs.srv import Trigger

        resp = self._call(Trigger, service, Trigger.Request(), timeout_s)
        if not resp.success:
            raise RuntimeError(f"{service}: {resp.message}")
        return str(resp.message)

    def publish_mark(self, mark: TrialMark) -> None:
        """A study's trial mark on ``/bam/study/trial``, stamped with its device time."""
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_stamp(mark.stamp_ns, msg.header.stamp)
        msg.status = [dict_status(MARK_STATUS, mark.to_values())]
        self._marks.publish(msg)

    def wait_for(self, predicate: Any, what: str, timeout_s: float, stop: Any = None) -> None:
        """Poll ``predicate()`` until true; RuntimeError naming ``what`` after ``timeout_s`` (s
        of wall time), or InterruptedError when ``stop`` (an Event) is set."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if stop is not None and stop.is_set():
                raise InterruptedError(what)
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out after {timeout_s:g} s waiting for {what}")
            time.sleep(0.02)

    def close(self) -> None:
        """Stop the spinner, destroy the node, shut the context down."""
        self._spinner.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
