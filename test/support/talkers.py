"""Test publishers, one child process each: ``python -m talkers KIND [--rate HZ] ...``
(``Launcher.talker(KIND, ...)`` in ros_helpers starts one).

Every kind is a node publishing on the contract's topics from a timer at ``--rate`` Hz; it prints
``READY`` once spinning and ``published N`` (its samples) when it exits (0) on SIGINT or SIGTERM.

- ``joint_states`` (test_round_trip.py, test_recorder.py): /bam/joint_states, sample i stamped
  ``i·1 ms + 1 ns``, position ``(0.001 i, -0.002 i, 0.3)`` rad/rad/m, velocity ``(i, -i, 0.5)``,
  written with ``convert.fill_joint_state`` into one reused message; SENSOR_QOS, or with
  ``--reliable`` the stream publishers' STREAM_PUB_QOS.
- ``session`` (test_live_session.py): a synthetic viscous-pitch session. Sample i (stamp i / rate
  s): φ = 0.3 sin(π t) rad, r = 0.76 m, φ̇ = 0.3 π cos(π t) rad/s; the VE wrench
  f_ve = −44 · r φ̇ · e_φ N (bam_base) and the user's F/T reading 40 · r φ̇ N along the sensor's z
  (the elevation direction e_φ), so the rendered damping is exactly 40 N·s/m. /diagnostics every
  0.5 s with the controller state (mode on, enabled) and a loop status. Starts once every topic
  has a subscriber; prints ``PUBLISHED N`` after ``--announce`` samples.
- ``commander`` (test_one_commander.py): hostile but well-formed /bam/command messages (motor
  0.12 N·m, brakes 0) stamped with the node clock, from a node called ``--name``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import Any


def joint_states(node: Any, opts: argparse.Namespace) -> Callable[[int], bool]:
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state
    from bam_msgs_py.names import Topics
    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS

    qos = STREAM_PUB_QOS if opts.reliable else SENSOR_QOS
    pub = node.create_publisher(JointState, Topics.JOINT_STATES, qos)
    msg = JointState()

    def publish(i: int) -> bool:
        fill_joint_state(msg, i * 1_000_000 + 1, (0.001 * i, -0.002 * i, 0.3), (i, -i, 0.5))
        pub.publish(msg)
        return True

    return publish


def session(node: Any, opts: argparse.Namespace) -> Callable[[int], bool]:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state, fill_wrench
    from bam_msgs_py.diagnostics import dict_status
    from bam_msgs_py.names import BASE_FRAME, FT_FRAME, Topics
    from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS

    pubs = {
        t: node.create_publisher(c, t, q)
        for t, c, q in (
            (Topics.JOINT_STATES, JointState, SENSOR_QOS),
            (Topics.WRENCH, WrenchStamped, SENSOR_QOS),
            (Topics.VE_WRENCH, WrenchStamped, SENSOR_QOS),
            (Topics.DIAGNOSTICS, DiagnosticArray, STATE_QOS),
        )
    }
    js, wr, ve, diag = JointState(), WrenchStamped(), WrenchStamped(), DiagnosticArray()
    period_ns = round(1e9 / opts.rate)
    every = max(1, round(0.5 * opts.rate))

    def publish(i: int) -> bool:
        if i == 0 and not all(p.get_subscription_count() for p in pubs.values()):
            return False  # start the session once a recorder listens on every topic
        stamp = 1_000_000_000 + i * period_ns
        t = i * period_ns * 1e-9
        phi, phid, r = 0.3 * math.sin(math.pi * t), 0.3 * math.pi * math.cos(math.pi * t), 0.76
        v = r * phid  # grip speed along e_φ
        e_phi = (-math.sin(phi), 0.0, math.cos(phi))  # θ = 0
        fill_joint_state(js, stamp, (0.0, phi, r), (0.0, phid, 0.0))
        fill_wrench(wr, stamp, FT_FRAME, (0.0, 0.0, 40.0 * v))
        fill_wrench(ve, stamp, BASE_FRAME, tuple(-44.0 * v * e for e in e_phi))
        pubs[Topics.JOINT_STATES].publish(js)
        pubs[Topics.WRENCH].publish(wr)
        pubs[Topics.VE_WRENCH].publish(ve)
        if i % every == 0:
            diag.header.stamp.sec, diag.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            diag.status = [
                dict_status("bam_controller: state", {"mode": "on", "enabled": True}),
                dict_status(
                    "bam_driver: loop",
                    {"period_p50_us": 5000.0, "jitter_p99_us": 80.0, "missed": 0, "cycles": i},
                ),
            ]
            pubs[Topics.DIAGNOSTICS].publish(diag)
        if i + 1 == opts.announce:
            print(f"PUBLISHED {i + 1}", flush=True)
        return True

    return publish


def commander(node: Any, opts: argparse.Namespace) -> Callable[[int], bool]:
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_command
    from bam_msgs_py.names import Topics
    from bam_msgs_py.qos import STREAM_PUB_QOS

    pub = node.create_publisher(JointState, Topics.COMMAND, STREAM_PUB_QOS)
    msg = JointState()
    print(f"{opts.name}: publishing", flush=True)

    def publish(_i: int) -> bool:
        fill_command(msg, node.get_clock().now().nanoseconds, (0.0, 0.0, 0.0, 0.12))
        pub.publish(msg)
        return True

    return publish


KINDS = {"joint_states": joint_states, "session": session, "commander": commander}
"""Each kind: (node, options) -> ``publish(i)``, True when sample i went out."""
NODE_NAMES = {"joint_states": "bam_test_talker", "session": "bam_test_session_talker"}


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(prog="talkers")
    parser.add_argument("kind", choices=sorted(KINDS))
    parser.add_argument("--rate", type=float, default=200.0, help="samples per second")
    parser.add_argument("--reliable", action="store_true", help="joint_states: STREAM_PUB_QOS")
    parser.add_argument("--announce", type=int, default=600, help="session: PUBLISHED N at N")
    parser.add_argument("--name", default="rogue_commander", help="commander: its node name")
    opts = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])

    rclpy.init(args=argv)
    node = rclpy.create_node(NODE_NAMES.get(opts.kind, opts.name))
    publish = KINDS[opts.kind](node, opts)
    count = [0]

    def tick() -> None:
        if publish(count[0]):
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
