"""``bam_msgs_py.node_process.stop_with_launcher``: a node process started by bam's launch files
stops when its parent ends, however it ends (issue #19: ``ros2 launch`` on SIGTERM leaves its
processes running). The real thing, through ``ros2 launch``: test/labpc/test_ros2_launch.py."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap

import pytest
from ros_helpers import wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # node_process imports rclpy; other processes

CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    from pathlib import Path
    from bam_msgs_py.node_process import LAUNCHER_ENV, stop_with_launcher
    out = Path(sys.argv[1])
    signal.signal(signal.SIGTERM, lambda *_: (out.write_text("SIGTERM"), sys.exit(0)))
    pid = stop_with_launcher(lambda: (out.write_text("stopped at once"), sys.exit(0)))
    print(pid, os.environ.get(LAUNCHER_ENV), flush=True)
    out.write_text("running")
    time.sleep(600)
    """
)


def test_the_node_stops_when_its_launcher_is_killed(tmp_path):
    out = tmp_path / "child"
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import os, subprocess, sys\n"
            f"env = {{**os.environ, 'BAM_STOP_WITH_PID': str(os.getpid())}}\n"
            f"subprocess.Popen([sys.executable, '-c', {CHILD!r}, {str(out)!r}], env=env).wait()\n",
        ],
        start_new_session=True,
    )
    try:
        wait_for(lambda: out.exists() and out.read_text() == "running", what="the child")
        os.kill(parent.pid, signal.SIGKILL)  # no chance to stop anything itself
        parent.wait(10)
        wait_for(lambda: out.read_text() == "SIGTERM", what="SIGTERM to the orphan")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(parent.pid, signal.SIGKILL)


def test_a_launcher_gone_before_the_child_asked_stops_it_at_once(tmp_path):
    gone = subprocess.Popen(["true"])
    gone.wait()
    out = tmp_path / "child"
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(out)],
        env={**os.environ, "BAM_STOP_WITH_PID": str(gone.pid)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == "stopped at once"


def test_without_a_launcher_nothing_changes(tmp_path):
    out = tmp_path / "child"
    env = {k: v for k, v in os.environ.items() if k != "BAM_STOP_WITH_PID"}
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(out)], env=env, stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout.readline().split() == ["None", "None"]
        wait_for(lambda: out.exists() and out.read_text() == "running", what="the child")
    finally:
        child.kill()
        child.wait()
