"""The demo's own small rclpy node (a ROS shell of :mod:`bam_bringup.demo`): it follows the
device time, schedules the controller's mode switch through its parameter service (the
controller applies it at a device-time instant: ``mode_switch_after_s``) and sees the lockstep
driver end its run (its loop status says ``ended``)."""

from __future__ import annotations

import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from bam_msgs_py.names import NodeNames, Topics
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS
from bam_msgs_py.run_node import BackgroundSpinner


class DemoOperator:
    """Node ``bam_demo`` in its own context, spun in a background thread. ``sim_time_s`` is the
    device time (s): ``/clock`` in lockstep, else the actuator-state stamps since the first one."""

    def __init__(self) -> None:
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bam_demo", context=self.context)
        self.sim_time_s = 0.0
        self.driver_ended = False
        """The lockstep driver has answered its last sample (``lockstep_end_s``) and holds."""
        self._t0_ns: int | None = None
        self._clocked = False
        self.node.create_subscription(Clock, Topics.CLOCK, self._on_clock, SENSOR_QOS)
        self.node.create_subscription(JointState, Topics.ACTUATOR_STATE, self._on_state, STATE_QOS)
        self.node.create_subscription(
            DiagnosticArray, Topics.DIAGNOSTICS, self._on_diagnostics, STATE_QOS
        )
        self._spinner = BackgroundSpinner(
            SingleThreadedExecutor(context=self.context), "bam_demo_spin"
        )
        self._spinner.executor.add_node(self.node)
        self._spinner.start()

    def _on_clock(self, msg: Any) -> None:
        self._clocked = True
        self.sim_time_s = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_state(self, msg: Any) -> None:
        if self._clocked:
            return  # lockstep: /clock is the device time
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._t0_ns is None:
            self._t0_ns = ns
        self.sim_time_s = max(self.sim_time_s, (ns - self._t0_ns) * 1e-9)

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == f"{NodeNames.DRIVER}: loop":
                values = {kv.key: kv.value for kv in status.values}
                if values.get("ended") == "true":
                    self.driver_ended = True

    def device_stamp_s(
        self, device_time_s: float, lockstep: bool, timeout_s: float = 30.0
    ) -> float:
        """The sample stamp (s, the samples' clock) at ``device_time_s`` of device time: the
        same in lockstep (sim time from 0), the first sample's stamp + it in real time (waits
        for a first actuator state, RuntimeError after ``timeout_s``)."""
        if lockstep:
            return device_time_s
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
        client = self.node.create_client(
            SetParametersAtomically, f"/{NodeNames.CONTROLLER}/set_parameters_atomically"
        )
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise RuntimeError("the controller's parameter service did not appear")
        req = SetParametersAtomically.Request(
            parameters=[
                Parameter("mode_switch_after_s", value=float(after_s)).to_parameter_msg(),
                Parameter("mode", value=mode).to_parameter_msg(),
            ]
        )
        future = client.call_async(req)
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise RuntimeError("the controller did not answer the mode change")
            time.sleep(0.01)
        result = future.result().result
        if not result.successful:
            raise RuntimeError(f"the controller refused mode {mode}: {result.reason}")

    def close(self) -> None:
        """Stop the spinner, destroy the node, shut the context down."""
        self._spinner.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
