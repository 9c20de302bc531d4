"""A rogue /bam/command publisher for the one-commander test: ``rogue_commander_node.py NAME``.

Publishes hostile but well-formed commands (motor 0.12 N·m, brakes 0) stamped with the node
clock at ~200 Hz from a node called NAME, until SIGINT/SIGTERM."""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

from bam_msgs_py.convert import fill_command
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import STREAM_PUB_QOS


def main() -> int:
    name = sys.argv[1] if len(sys.argv) > 1 else "rogue_commander"
    rclpy.init()
    node = rclpy.create_node(name)
    pub = node.create_publisher(JointState, Topics.COMMAND, STREAM_PUB_QOS)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    msg = JointState()
    print(f"{name}: publishing", flush=True)
    while not stop:
        fill_command(msg, node.get_clock().now().nanoseconds, (0.0, 0.0, 0.0, 0.12))
        pub.publish(msg)
        time.sleep(0.005)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
