"""Child process for test_round_trip.py: publishes /bam/joint_states with a known pattern.

Sample i (i = 0, 1, ...) has stamp ``i·1 ms + 1 ns``, position ``(0.001 i, -0.002 i, 0.3)`` and
velocity ``(i, -i, 0.5)``, written with ``convert.fill_joint_state`` into one reused message, at
``--rate`` Hz on the contract topic and QoS (``--reliable``: the stream publishers'
STREAM_PUB_QOS instead of SENSOR_QOS). Prints READY, exits 0 on SIGINT.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state
    from bam_msgs_py.names import Topics
    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS

    args = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser()
    parser.add_argument("--rate", type=float, default=100.0)
    parser.add_argument("--reliable", action="store_true")
    opts = parser.parse_args(args[1:])

    rclpy.init(args=sys.argv if argv is None else argv)
    node = rclpy.create_node("bam_test_talker")
    pub = node.create_publisher(
        JointState, Topics.JOINT_STATES, STREAM_PUB_QOS if opts.reliable else SENSOR_QOS
    )
    msg = JointState()
    count = [0]

    def tick() -> None:
        i = count[0]
        fill_joint_state(msg, i * 1_000_000 + 1, (0.001 * i, -0.002 * i, 0.3), (i, -i, 0.5))
        pub.publish(msg)
        count[0] += 1

    node.create_timer(1.0 / opts.rate, tick)
    print("READY", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f"published {count[0]}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
