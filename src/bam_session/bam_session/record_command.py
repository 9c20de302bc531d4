"""Session recorder: every bam topic and /diagnostics to an MCAP rosbag2 bag, no silent drops.

The process around the recorder node: the ``recorder`` executable (``ros2 run bam_session
recorder``) and ``bam record`` run :class:`~bam_session.recorder_node.RecorderNode` here, in a
process of its own (never in the 1 kHz container), until the duration (node clock) or SIGINT /
SIGTERM; then the drain, the parameters in force into the bag's metadata and the summary. A bag
that lost published samples says INCOMPLETE, and only then the process exits 1 (``ros2 launch``
reports any non-zero exit as "process has died"); 2 when the recorder cannot start; a stop by
SIGINT / SIGTERM is exit 0 otherwise::

    tools/loopback-only .venv/bin/recorder --out out/session --duration 30
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from pathlib import Path

import rclpy
import rclpy.executors

from bam_msgs_py.node_process import (
    BackgroundSpinner,
    quiet_if_orphaned,
    stop_with_launcher,
    use_bam_dds_profile,
)
from bam_session.recorder_core import end_lines, recorder_options, wait_for_end
from bam_session.recorder_node import RecorderNode


def record(
    out: Path,
    duration_s: float | None,
    args: list[str] | None = None,
    progress_s: float = 2.0,
    compression: str = "zstd",
) -> int:
    """Record until ``duration_s`` (node clock) elapses or SIGINT/SIGTERM; print the summary.

    Every ``progress_s`` (wall clock) one line says how many messages are in the bag so far.
    ``compression``: the bag's MCAP chunk compression (:data:`~bam_session.session_bag.
    COMPRESSIONS`)."""
    use_bam_dds_profile()
    rclpy.init(args=args)
    try:
        node = RecorderNode(out, compression)
    except Exception as exc:
        print(f"recorder: {exc}", file=sys.stderr)
        rclpy.shutdown()
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    launcher = stop_with_launcher(stop.set)  # ros2 launch gone: SIGTERM, the bag is closed
    spinner = BackgroundSpinner(rclpy.executors.SingleThreadedExecutor(), "bam_recorder_spin")
    spinner.executor.add_node(node)
    spinner.start()
    node.get_logger().info("ready")
    start = node.get_clock().now()
    params: dict[str, dict[str, object]] | None = None
    try:
        wait_for_end(
            stop,
            lambda: (node.get_clock().now() - start).nanoseconds * 1e-9,
            duration_s,
            progress_s,
            node.message_count,
            lambda line: print(line, flush=True),
        )
        # the session ends here (what was sent before now is still recorded: drain); asking for
        # parameters afterwards must not add to it
        for line in end_lines(node.drain(), node.taken_unwoken):
            print(line, flush=True)
        params = node.ledger.in_force(node.collect_parameters(timeout_s=1.0))
    finally:
        # The bag is finished and its summary printed before anything of rclpy is torn down.
        quiet_if_orphaned(launcher)
        summary = node.close(params)
        print(summary.describe())
        print(json.dumps({"recording": summary.as_dict()}), flush=True)
        if not spinner.stop():
            print("recorder: executor thread did not end", file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if summary.complete else 1


def main(argv: list[str] | None = None) -> int:
    """``recorder --out DIR [--duration S] [--ros-args ...]``: exit 1 when the bag lost published
    samples (INCOMPLETE), else 0."""
    argv = sys.argv[1:] if argv is None else argv
    opts, ros_args = recorder_options(argv, __doc__.splitlines()[0])
    return record(opts.out, opts.duration, ["recorder", *ros_args], opts.progress, opts.compression)


if __name__ == "__main__":
    sys.exit(main())
