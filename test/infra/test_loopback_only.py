"""``tools/loopback-only`` ends what it started, and nothing else (issue #19).

Every ``ros2`` CLI command starts a ``ros2 daemon`` in the background unless told ``--no-daemon``;
before, each ``tools/loopback-only`` call that used one left it running (PPID 1, in a namespace
no one could reach any more). The wrapper runs the command in a namespace of its own when it can
make one (the calls below drop ``BAM_IN_NETNS`` so that it does, as a user's call would) or,
nested, in the caller's (``BAM_IN_NETNS=1``: this session's). Either way, when the wrapper
returns, nothing the command started may be left. "Started by this call" is told apart from
everything else by a probe: an environment variable of its own that every descendant, a
daemonized ``ros2 daemon`` too, inherits; where the call had a namespace of its own, only the
processes of that namespace are looked at.
"""

from __future__ import annotations

import os
import signal
import subprocess
import uuid
from pathlib import Path

import pytest
from ros_helpers import (
    DEFAULT_TIMEOUT,
    VENV_BIN,
    end_processes,
    marked_processes,
    process_command,
    session_domain_id,
    wait_for,
)

REPO = Path(__file__).resolve().parents[2]
WRAPPER = REPO / "tools" / "loopback-only"
DAEMON = "ros2cli.daemon"
"""In the command line of a ``ros2 daemon`` (``python -c 'from ros2cli.daemon.daemonize ...'``)."""
SHOW_NETNS = "stat -L -c 'netns %i' /proc/self/ns/net"
"""Prints the network namespace the command runs in (its inode)."""


def _env(probe: str, own_namespace: bool, domain: int) -> dict[str, str]:
    env = {**os.environ, probe: "1", "ROS_DOMAIN_ID": str(domain)}
    if own_namespace:
        env.pop("BAM_IN_NETNS", None)  # a user's call: the wrapper makes its namespace
    else:
        env["BAM_IN_NETNS"] = "1"  # nested in this session's: the wrapper makes none
    return env


def _netns(output: str) -> int:
    return int(next(ln.split()[1] for ln in output.splitlines() if ln.startswith("netns ")))


def in_namespace(netns: int, probe: str) -> list[int]:
    """Pids of the processes of network namespace ``netns`` carrying ``probe``."""
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            if os.stat(f"{entry.path}/ns/net").st_ino != netns:
                continue
            environ = Path(entry.path, "environ").read_bytes()
        except OSError:
            continue
        if f"{probe}=".encode() in environ:
            found.append(int(entry.name))
    return found


def _daemon_domain(own_namespace: bool) -> int:
    """A ROS domain whose daemon can only be this test's: the session's own namespace uses
    1..100 (its own namespace is this call's alone)."""
    return session_domain_id() if own_namespace else 101 + session_domain_id() % 100


@pytest.fixture
def probe():
    """A fresh environment variable name; whatever of this namespace still carries it at
    teardown is ended (a failed test leaves nothing either)."""
    name = f"BAM_TEST_PROBE_{uuid.uuid4().hex}"
    yield name
    end_processes(marked_processes(name))


@pytest.mark.ros  # the ros2 CLI runs rclpy
@pytest.mark.slow
@pytest.mark.parametrize("own_namespace", [True, False], ids=["own-namespace", "nested"])
def test_a_ros2_cli_call_leaves_no_daemon(probe, own_namespace):
    ros2 = VENV_BIN / "ros2"
    proc = subprocess.run(
        [
            str(WRAPPER),
            "bash",
            "-c",
            f"{SHOW_NETNS} && {ros2} topic list >/dev/null && {ros2} daemon status",
        ],
        env=_env(probe, own_namespace, _daemon_domain(own_namespace)),
        capture_output=True,
        text=True,
        timeout=DEFAULT_TIMEOUT * 4,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "The daemon is running" in proc.stdout, proc.stdout + proc.stderr  # one was started
    netns = _netns(proc.stdout)
    own = os.stat("/proc/self/ns/net").st_ino
    assert (netns != own) == own_namespace  # the wrapper made a namespace, or shared this one
    left = {p: process_command(p, 8) for p in in_namespace(netns, probe)}
    end_processes(list(left))  # not left behind by a failure either
    assert left == {}


@pytest.mark.ros
@pytest.mark.slow
def test_ctrl_c_ends_the_command_and_its_daemon(probe, launch):
    """SIGINT to the wrapper's process group (Ctrl-C; the test launcher's stop) while the
    command still runs: the command and the daemon it started are ended."""
    ros2 = VENV_BIN / "ros2"
    wrapper = launch(
        [
            str(WRAPPER),
            "bash",
            "-c",
            f"{SHOW_NETNS} && {ros2} daemon start && echo started && sleep 600",
        ],
        env=_env(probe, True, _daemon_domain(True)),
        name="loopback-only",
    )
    netns = _netns(wrapper.wait_for_output(r"netns \d+\n").group(0))
    wrapper.wait_for_output("started")
    running = wait_for(lambda: in_namespace(netns, probe), what="the command's processes")
    assert any(DAEMON in process_command(p, 8) for p in running), running
    os.killpg(wrapper.pid, signal.SIGINT)
    assert wrapper.wait() == -signal.SIGINT
    left = {p: process_command(p, 8) for p in in_namespace(netns, probe)}
    end_processes(list(left))  # not left behind by a failure either
    assert left == {}


@pytest.mark.slow
def test_nested_it_ends_only_what_it_started(probe):
    # Not started by the wrapper: a process of this test, in the same namespace.
    other = subprocess.Popen(["sleep", "600"], start_new_session=True)
    try:
        proc = subprocess.run(
            # setsid: the child leaves the wrapper's process group and session, as a daemon does
            [str(WRAPPER), "bash", "-c", "setsid sleep 600 & echo $!"],
            env=_env(probe, False, 0),
            capture_output=True,
            text=True,
            timeout=DEFAULT_TIMEOUT,
        )
        assert proc.returncode == 0, proc.stderr
        started = int(proc.stdout.split()[-1])
        assert marked_processes(probe) == [], process_command(started)
        assert other.poll() is None  # still running
    finally:
        other.kill()
        other.wait()


def test_the_exit_status_is_the_commands():
    env = {**os.environ, "BAM_IN_NETNS": "1"}
    for code in (0, 3):
        assert (
            subprocess.run([str(WRAPPER), "sh", "-c", f"exit {code}"], env=env).returncode == code
        )
    proc = subprocess.run([str(WRAPPER)], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("usage: tools/loopback-only")


def test_the_session_mark_finds_what_the_session_started(probe):
    """test/conftest.py's end-of-session clean-up: a detached child (a session of its own, like a
    daemon) that inherited the marked environment is found and ended; the rest is left alone."""
    detached = subprocess.Popen(
        ["sleep", "600"], env={**os.environ, probe: "1"}, start_new_session=True
    )
    unmarked = subprocess.Popen(["sleep", "600"], start_new_session=True)
    try:
        assert marked_processes(probe) == [detached.pid]
        assert end_processes(marked_processes(probe)) == [detached.pid]
        assert detached.wait(10) == -signal.SIGTERM
        assert unmarked.poll() is None
    finally:
        for p in (detached, unmarked):
            p.kill()
            p.wait()
