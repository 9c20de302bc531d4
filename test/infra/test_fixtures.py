"""The test fixtures themselves: child environment, log capture, stop escalation, wait_for, and
the unit run's rclpy block (test/support/unit_run.py)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys

import pytest
from ros_helpers import process_running, session_domain_id, wait_for
from unit_run import BLOCKED_MESSAGE, block_rclpy, module_marks

IGNORE = (
    "import signal, sys, time\n"
    "for s in sys.argv[1:]: signal.signal(getattr(signal, s), signal.SIG_IGN)\n"
    "print('up', flush=True)\n"
    "time.sleep(600)\n"
)


@pytest.mark.slow
def test_child_environment_and_log(launch, ros_domain_id):
    code = (
        "import os; print(os.environ['ROS_DOMAIN_ID'], "
        "os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'], 'ROS_STATIC_PEERS' in os.environ)"
    )
    proc = launch([sys.executable, "-c", code], name="env", env={"ROS_STATIC_PEERS": "x"})
    assert proc.wait() == 0
    # Explicit env entries win over the defaults (a test may want static peers on purpose).
    assert proc.output().split() == [str(ros_domain_id), "LOCALHOST", "True"]
    assert ros_domain_id == session_domain_id() and 1 <= ros_domain_id <= 100


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ignored", "expected"),
    [
        ((), -signal.SIGINT),
        (("SIGINT",), -signal.SIGTERM),
        (("SIGINT", "SIGTERM"), -signal.SIGKILL),
    ],
)
def test_stop_escalates(launch, ignored, expected):
    proc = launch([sys.executable, "-c", IGNORE, *ignored])
    proc.wait_for_output("up")
    assert proc.stop(sigint_s=0.5, sigterm_s=0.5) == expected
    assert not proc.alive


def test_wait_for():
    assert wait_for(lambda: 42, timeout=1) == 42
    with pytest.raises(AssertionError, match=r"timed out after 0\.2 s waiting for nothing"):
        wait_for(lambda: False, timeout=0.2, what="nothing")


@pytest.mark.slow
def test_wait_for_output_fails_fast_when_the_process_died(launch):
    proc = launch([sys.executable, "-c", "print('bye')"])
    with pytest.raises(AssertionError, match="exited with 0"):
        proc.wait_for_output("never printed")


def test_unit_run_blocks_rclpy_in_child_processes(tmp_path):
    blocked = block_rclpy(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(blocked)}
    proc = subprocess.run(
        [sys.executable, "-c", "import rclpy"], capture_output=True, text=True, env=env, timeout=60
    )
    assert proc.returncode != 0 and BLOCKED_MESSAGE in proc.stderr


def test_unit_run_reads_module_marks_without_importing(tmp_path):
    path = tmp_path / "test_x.py"
    path.write_text(
        "import pytest\nimport rclpy\npytestmark = [pytest.mark.ros, pytest.mark.slow]\n",
        encoding="utf-8",
    )
    assert module_marks(path) == {"ros", "slow"}
    path.write_text("import pytest\n\n@pytest.mark.ros\ndef test_a(): ...\n", encoding="utf-8")
    assert module_marks(path) == set()


GRANDPARENT = (
    "import subprocess, sys, time\n"
    "ignore = 'import signal, time; [signal.signal(s, signal.SIG_IGN) for s in "
    '(signal.SIGINT, signal.SIGTERM)]; print("ignoring", flush=True); time.sleep(600)\'\n'
    "p = subprocess.Popen([sys.executable, '-c', ignore])\n"
    "print(p.pid, flush=True)\n"
    "time.sleep(600)\n"
)


@pytest.mark.slow  # a second of grace, child processes
def test_children_stop_together_and_take_their_group_with_them(tmp_path):
    """bam_bringup.processes (the one launcher of the tests, the bench, bam demo and bam study):
    the log starts with the command line, stop_all escalates per child, and what a child started
    in its process group is killed once the child ended."""
    from bam_bringup.processes import ChildProcesses

    procs = ChildProcesses(tmp_path)
    stubborn = procs.start("stubborn", [sys.executable, "-c", IGNORE, "SIGINT"])
    parent = procs.start("parent", [sys.executable, "-c", GRANDPARENT])
    wait_for(
        lambda: (
            "up" in stubborn.output().splitlines()
            and "ignoring" in parent.output().splitlines()
            and any(ln.isdigit() for ln in parent.output().splitlines())
        )
    )
    grandchild = next(int(ln) for ln in parent.output().splitlines() if ln.isdigit())
    assert procs.stop_all(grace_s=0.5) == {"stubborn": -signal.SIGTERM, "parent": -signal.SIGINT}
    argv = [sys.executable, "-c", IGNORE, "SIGINT"]
    assert procs.log("stubborn").startswith(f"$ {shlex.join(argv)}\nup\n")
    wait_for(lambda: not process_running(grandchild), timeout=5, what="the grandchild's end")
