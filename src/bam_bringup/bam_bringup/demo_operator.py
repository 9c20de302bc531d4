"""The demo's own small rclpy node (a ROS shell of :mod:`bam_bringup.demo`): it follows the
device time and switches the controller's mode through its parameter service."""

from __future__ import annotations

import time
from typing import Any

import rclpy
from rcl_interfaces.srv import SetParameters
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
        self._t0_ns: int | None = None
        self._clocked = False
        self.node.create_subscription(Clock, Topics.CLOCK, self._on_clock, SENSOR_QOS)
        self.node.create_subscription(JointState, Topics.ACTUATOR_STATE, self._on_state, STATE_QOS)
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

    def set_controller_mode(self, mode: str, timeout_s: float = 30.0) -> None:
        """Set the controller's ``mode`` parameter; RuntimeError if it does not answer in
        ``timeout_s`` or refuses (with its reason)."""
        client = self.node.create_client(SetParameters, f"/{NodeNames.CONTROLLER}/set_parameters")
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise RuntimeError("the controller's parameter service did not appear")
        req = SetParameters.Request(parameters=[Parameter("mode", value=mode).to_parameter_msg()])
        future = client.call_async(req)
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise RuntimeError("the controller did not answer the mode change")
            time.sleep(0.01)
        result = future.result().results[0]
        if not result.successful:
            raise RuntimeError(f"the controller refused mode {mode}: {result.reason}")

    def close(self) -> None:
        """Stop the spinner, destroy the node, shut the context down."""
        self._spinner.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
