"""Child process for test_live_session.py: a synthetic viscous-pitch session on the bam topics.

Sample i (stamp i / rate s): φ = 0.3 sin(π t), r = 0.76 m, φ̇ = 0.3 π cos(π t); the VE wrench
f_ve = −44 · r φ̇ · e_φ (bam_base) and the user's F/T reading 40 · r φ̇ along the sensor's z (the
elevation direction e_φ), so the rendered damping is exactly 40 N·s/m. /diagnostics every 0.5 s
with the controller state (mode on, enabled) and a loop status. Starts once every topic has a
subscriber. Prints READY, ``PUBLISHED N`` after ``--announce`` samples, and ``published N`` when
it exits (0) on SIGINT.
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state, fill_wrench
    from bam_msgs_py.diagnostics import dict_status
    from bam_msgs_py.names import BASE_FRAME, FT_FRAME, Topics
    from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS

    args = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser()
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--announce", type=int, default=600, help="print PUBLISHED N at N")
    opts = parser.parse_args(args[1:])

    rclpy.init(args=sys.argv if argv is None else argv)
    node = rclpy.create_node("bam_test_session_talker")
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
    count = [0]
    period_ns = round(1e9 / opts.rate)
    every = max(1, round(0.5 * opts.rate))

    def tick() -> None:
        if count[0] == 0 and not all(p.get_subscription_count() for p in pubs.values()):
            return  # start the session once a recorder listens on every topic
        i = count[0]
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
        count[0] += 1
        if count[0] == opts.announce:
            print(f"PUBLISHED {count[0]}", flush=True)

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
