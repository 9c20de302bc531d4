"""BackgroundSpinner: its thread runs callbacks, and stop() joins it before anything is torn down
(a thread left inside rclpy at exit aborts the process: ros2/rclpy#1484)."""

from __future__ import annotations

import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from bam_msgs_py.node_process import BackgroundSpinner

pytestmark = pytest.mark.ros


def test_spinner_runs_callbacks_and_stop_joins_the_thread() -> None:
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("bam_test_spinner", context=ctx)
        ticked = threading.Event()
        node.create_timer(0.01, ticked.set)
        spinner = BackgroundSpinner(SingleThreadedExecutor(context=ctx), "bam_test_spin")
        spinner.executor.add_node(node)
        spinner.start()
        assert ticked.wait(10.0), "the spinner thread ran no timer callback"
        names = {t.name for t in threading.enumerate()}
        assert "bam_test_spin" in names
        assert not spinner.stopping
        assert spinner.stop() is True
        assert spinner.stopping
        assert "bam_test_spin" not in {t.name for t in threading.enumerate()}
        assert spinner.error is None
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_spinner_ends_when_the_context_shuts_down() -> None:
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("bam_test_spinner2", context=ctx)
    spinner = BackgroundSpinner(SingleThreadedExecutor(context=ctx), "bam_test_spin2").start()
    spinner.executor.add_node(node)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    assert spinner.stop(timeout_s=10.0) is True
