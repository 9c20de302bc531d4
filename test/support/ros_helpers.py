"""Helpers for ROS-level tests: real node processes, a test-side rclpy node, patient waiting.

The fixtures in ``test/conftest.py`` wrap these (``launch``, ``ros_context``); tests import the
plain functions from here (``from ros_helpers import wait_for``). Nothing here imports rclpy at
module import time (the unit run, test/support/unit_run.py, blocks rclpy).

This VM stalls 65-170 ms at random and DDS discovery takes a second or two, so every wait has a
generous timeout (scaled by ``$BAM_TEST_TIMEOUT_SCALE``) and tests assert on counts, states and
values, never on wall-clock timing.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from bam_bringup.processes import Child, stop_children

REPO = Path(__file__).resolve().parents[2]
SUPPORT = Path(__file__).resolve().parent
"""This folder (``test/support``): on ``sys.path`` (pyproject's pythonpath) and on every child's
``$PYTHONPATH`` (test/conftest.py)."""
VENV_BIN = Path(sys.executable).parent
"""The folder of the running interpreter: ``.venv/bin`` (console scripts live here too)."""
TIMEOUT_SCALE = float(os.environ.get("BAM_TEST_TIMEOUT_SCALE", "1"))
DEFAULT_TIMEOUT = 30.0 * TIMEOUT_SCALE
"""Seconds any wait may take before a test fails (discovery + VM stalls, with a wide margin)."""

T = TypeVar("T")


def session_domain_id(pid: int | None = None) -> int:
    """The ROS_DOMAIN_ID of this test session: 1..100 from the pytest process id.

    ``$BAM_TEST_DOMAIN_ID`` overrides it. Parallel sessions get different ids (unless their pids
    collide modulo 100), so their nodes do not see each other even over shared memory. A
    pytest-xdist worker N of a session takes the id N + 1 places after its session's (the
    workers of one session never share a domain, nor with their controller).
    """
    env = os.environ.get("BAM_TEST_DOMAIN_ID")
    if env:
        return int(env)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if pid is None and worker.startswith("gw") and worker[2:].isdigit():
        return 1 + (os.getppid() + 1 + int(worker[2:])) % 100
    return 1 + (os.getpid() if pid is None else pid) % 100


def ros_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child ROS process: loopback discovery, the session's domain, unbuffered."""
    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(session_domain_id())
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONFAULTHANDLER"] = "1"  # a crash (abort, segfault) logs every thread's stack
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
    if extra:
        env.update(extra)
    return env


def wait_for(
    predicate: Callable[[], T],
    timeout: float = DEFAULT_TIMEOUT,
    interval: float = 0.02,
    what: str | Callable[[], str] | None = None,
) -> T:
    """Poll ``predicate`` until it returns something truthy; return that value.

    Raises AssertionError after ``timeout`` s, naming ``what`` (a string or a callable giving
    details at failure time, e.g. a process log tail).
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            detail = what() if callable(what) else (what or getattr(predicate, "__name__", ""))
            raise AssertionError(f"timed out after {timeout:.1f} s waiting for {detail}")
        time.sleep(interval)


# --------------------------------------------------------------------------- processes


def marked_processes(mark: str) -> list[int]:
    """Pids of the processes of this network namespace (this one aside) whose environment holds
    the variable ``mark``: what a process that set it before starting children started, however
    far down (a daemonized ``ros2 daemon`` too). Only this namespace's processes are read."""
    me, needle = os.getpid(), f"{mark}=".encode()
    try:
        netns = os.stat("/proc/self/ns/net").st_ino
    except OSError:
        return []
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit() or int(entry.name) == me:
            continue
        try:
            if os.stat(f"{entry.path}/ns/net").st_ino != netns:
                continue
            environ = Path(entry.path, "environ").read_bytes()
        except OSError:  # gone, or not ours to read
            continue
        if any(v.startswith(needle) for v in environ.split(b"\0")):
            found.append(int(entry.name))
    return found


def child_processes(pid: int) -> list[int]:
    """The child processes of ``pid`` (those of every thread)."""
    kids: list[int] = []
    with contextlib.suppress(OSError):
        for task in Path(f"/proc/{pid}/task").iterdir():
            with contextlib.suppress(OSError):
                kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


def process_command(pid: int, words: int = 4) -> str:
    """The first ``words`` words of a process's command line ('' if it is gone)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return ""
    return " ".join(a.decode(errors="replace") for a in argv[:words] if a)


def end_processes(pids: Sequence[int], grace_s: float = 5.0) -> list[int]:
    """SIGTERM to ``pids``, SIGKILL to those still there after ``grace_s``; the pids that were
    running."""
    running = []
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGTERM)
            running.append(pid)
    deadline = time.monotonic() + grace_s
    left = list(running)
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = [p for p in left if process_running(p)]
    for pid in left:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGKILL)
    return running


def process_running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (ended, not yet reaped)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return not re.search(r"^State:\s+Z", status, re.M)


class Proc(Child):
    """A launched child process (:class:`bam_bringup.processes.Child`: its own process group,
    stdout and stderr in a log file), with the tests' patient waits."""

    def describe(self) -> str:
        state = "running" if self.alive else f"exited with {self.returncode}"
        return f"process {self.name!r} ({state}), log {self.log_path}:\n{self.tail()}"

    def wait_for_output(self, pattern: str, timeout: float = DEFAULT_TIMEOUT) -> re.Match:
        """Wait until the log matches the regular expression ``pattern``; return the match."""
        rx = re.compile(pattern)

        def found() -> re.Match | None:
            m = rx.search(self.output())
            if m is None and not self.alive:
                raise AssertionError(f"waiting for /{pattern}/ but {self.describe()}")
            return m

        return wait_for(found, timeout, 0.05, lambda: f"/{pattern}/ in {self.describe()}")

    def wait(self, timeout: float = DEFAULT_TIMEOUT) -> int:
        """Wait for the process to exit by itself; its return code."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired as exc:
            raise AssertionError(f"still running after {timeout} s: {self.describe()}") from exc

    def stop(self, sigint_s: float = 10.0, sigterm_s: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL (to the process group; graces scaled by
        ``$BAM_TEST_TIMEOUT_SCALE``); the exit code."""
        return super().stop(sigint_s * TIMEOUT_SCALE, sigterm_s * TIMEOUT_SCALE)


class Launcher:
    """Starts child processes for one test and stops them all at the end."""

    _counter = itertools.count()

    def __init__(self, log_dir: Path):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: list[Proc] = []

    def __call__(
        self,
        cmd: Sequence[str | os.PathLike[str]] | str,
        *,
        name: str | None = None,
        env: Mapping[str, str] | None = None,
        cwd: str | os.PathLike[str] | None = None,
    ) -> Proc:
        """Start ``cmd`` (a list; a string is split on whitespace) with :func:`ros_env`.

        A bare console-script name (e.g. ``"bam"``) is looked up in ``.venv/bin`` first.
        """
        argv = [str(c) for c in (cmd.split() if isinstance(cmd, str) else cmd)]
        if os.sep not in argv[0] and (VENV_BIN / argv[0]).exists():
            argv[0] = str(VENV_BIN / argv[0])
        label = name or Path(argv[0]).name
        safe = re.sub(r"[^\w.-]", "_", label)
        log_path = self.log_dir / f"{next(self._counter):02d}_{safe}.log"
        proc = Proc(
            label,
            argv,
            log_path,
            env=ros_env(env),
            cwd=REPO if cwd is None else cwd,
            header=False,
        )
        self.procs.append(proc)
        return proc

    def python(self, *args: str | os.PathLike[str], **kwargs: Any) -> Proc:
        """Start ``.venv/bin/python ARGS...``."""
        kwargs.setdefault("name", Path(str(args[0])).stem if args else "python")
        return self([sys.executable, *(str(a) for a in args)], **kwargs)

    def talker(self, kind: str, *args: str, **kwargs: Any) -> Proc:
        """Start the test publisher ``kind`` of ``test/support/talkers.py`` with ``args``."""
        kwargs.setdefault("name", kind)
        return self.python("-m", "talkers", kind, *args, **kwargs)

    def stop_all(self) -> None:
        """Stop every process still running, together (SIGINT, SIGTERM, SIGKILL)."""
        stop_children(self.procs, 10.0 * TIMEOUT_SCALE, 5.0 * TIMEOUT_SCALE)


# --------------------------------------------------------------------------- test-side node


class MessageCollector:
    """Messages received by a subscription of the test node (thread-safe)."""

    def __init__(self, keep: int = 10_000):
        self._lock = threading.Lock()
        self._msgs: list[Any] = []
        self._keep = keep
        self.subscription: Any = None

    def __call__(self, msg: Any) -> None:
        with self._lock:
            self._msgs.append(msg)
            if len(self._msgs) > self._keep:
                del self._msgs[: len(self._msgs) - self._keep]

    @property
    def messages(self) -> list[Any]:
        with self._lock:
            return list(self._msgs)

    def __len__(self) -> int:
        with self._lock:
            return len(self._msgs)

    @property
    def latest(self) -> Any:
        with self._lock:
            return self._msgs[-1] if self._msgs else None

    def clear(self) -> None:
        with self._lock:
            self._msgs.clear()

    def wait_for_count(self, n: int, timeout: float = DEFAULT_TIMEOUT) -> list[Any]:
        """Wait until at least ``n`` messages arrived; return them."""
        wait_for(lambda: len(self) >= n, timeout, what=lambda: f"{n} messages (got {len(self)})")
        return self.messages


class RosTestContext:
    """An initialized rclpy context (own, not the default), one node, an executor in a thread."""

    _counter = itertools.count()

    def __init__(self, domain_id: int | None = None, node_name: str | None = None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.domain_id = session_domain_id() if domain_id is None else domain_id
        self.context = Context()
        rclpy.init(
            context=self.context,
            domain_id=self.domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        name = node_name or f"bam_test_{os.getpid()}_{next(self._counter)}"
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.spin_error: BaseException | None = None
        self._thread = threading.Thread(target=self._spin, name="ros_test_executor", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                return
            except BaseException as exc:  # keep it for the test to see
                self.spin_error = exc
                return

    def subscribe(
        self, msg_type: type, topic: str, qos: Any, keep: int = 10_000
    ) -> MessageCollector:
        """Subscribe the test node; messages accumulate in the returned collector."""
        collector = MessageCollector(keep)
        collector.subscription = self.node.create_subscription(msg_type, topic, collector, qos)
        return collector

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = DEFAULT_TIMEOUT) -> int:
        """Wait until the graph shows at least ``n`` publishers on ``topic``."""
        return wait_for(
            lambda: self.node.count_publishers(topic) >= n and self.node.count_publishers(topic),
            timeout,
            what=f"{n} publisher(s) on {topic}",
        )

    def wait_for_node(self, name: str, timeout: float = DEFAULT_TIMEOUT) -> None:
        """Wait until a node of that name (without namespace) is in the graph."""
        wait_for(lambda: name in self.node.get_node_names(), timeout, what=f"node {name}")

    def call(
        self,
        srv_type: type,
        service: str,
        request: Any,
        timeout: float = DEFAULT_TIMEOUT,
        resend_s: float | None = None,
    ) -> Any:
        """Call a service and wait for the response (the executor thread does the spinning).

        ``resend_s``, for a read-only service only: the request is sent again when no response
        came within that time. Fast DDS drops a response that the server sends before it has
        matched the client's response reader ("failed to send response (timeout)" in the
        server's log), although the client already sees the service as ready; on a loaded host
        that window is long enough to lose the one request.
        """
        client = self.node.create_client(srv_type, service)
        try:
            wait_for(client.service_is_ready, timeout, 0.05, f"service {service}")
            deadline = time.monotonic() + timeout
            future = client.call_async(request)
            while resend_s is not None and time.monotonic() < deadline - resend_s:
                resend_at = time.monotonic() + resend_s
                while not future.done() and time.monotonic() < resend_at:
                    time.sleep(0.01)
                if future.done():
                    break
                future = client.call_async(request)
            wait_for(
                future.done, max(deadline - time.monotonic(), 0.0), 0.01, f"response of {service}"
            )
            if future.exception() is not None:
                raise future.exception()
            return future.result()
        finally:
            self.node.destroy_client(client)

    def get_parameters(
        self, node_name: str, names: Sequence[str], timeout: float = DEFAULT_TIMEOUT
    ) -> dict[str, Any]:
        """Values of another node's parameters (via its ``get_parameters`` service)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        req = GetParameters.Request(names=list(names))
        resp = self.call(GetParameters, f"/{node_name}/get_parameters", req, timeout, resend_s=5.0)
        return {n: parameter_value_to_python(v) for n, v in zip(names, resp.values, strict=True)}

    def set_parameters(
        self, node_name: str, values: Mapping[str, Any], timeout: float = DEFAULT_TIMEOUT
    ) -> list[Any]:
        """Set another node's parameters one by one; the SetParametersResult of each."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        return list(self.call(SetParameters, f"/{node_name}/set_parameters", req, timeout).results)

    def set_parameters_atomically(
        self, node_name: str, values: Mapping[str, Any], timeout: float = DEFAULT_TIMEOUT
    ) -> Any:
        """Set another node's parameters in one request, all or none; its SetParametersResult."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter

        req = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        srv = f"/{node_name}/set_parameters_atomically"
        return self.call(SetParametersAtomically, srv, req, timeout).result

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self.executor.wake()
        self._thread.join(10)
        self.executor.shutdown(timeout_sec=5)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
