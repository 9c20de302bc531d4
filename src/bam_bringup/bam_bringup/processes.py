"""Child processes, one way for ``bam demo``, ``bam study``, the tests and the benches: each in a
session (process group) of its own with its output in a log file, stopped SIGINT → SIGTERM →
SIGKILL to the whole group (no ROS import).

:class:`Child` is one started process; :class:`ChildProcesses` the named children of a run, their
logs in one folder (``<name>.log``).
"""

from __future__ import annotations

import contextlib
import os
import shlex
import signal
import subprocess
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, TypeVar

V = TypeVar("V")

__all__ = ["Child", "ChildProcesses", "keyed_params", "namespace_args", "stop_children"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
"""The order a child is stopped in: the clean stop (rclpy's Ctrl-C), then harder."""


class Child:
    """A process started in a new session, its stdout and stderr in ``log_path`` (``stdout=PIPE``:
    stdout stays a text pipe for the caller, stderr goes to the log).

    ``header``: the log's first line is ``$ ARGV`` (which executable ran)."""

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        log_path: Path,
        *,
        env: Mapping[str, str] | None = None,
        cwd: str | os.PathLike[str] | None = None,
        stdout: int | None = None,
        header: bool = True,
    ) -> None:
        self.name = name
        self.cmd = [str(a) for a in argv]
        self.log_path = Path(log_path)
        with open(self.log_path, "wb") as log:
            if header:
                log.write(f"$ {shlex.join(self.cmd)}\n".encode())
                log.flush()
            self.popen: subprocess.Popen[str] = subprocess.Popen(
                self.cmd,
                stdin=subprocess.DEVNULL,
                stdout=log if stdout is None else stdout,
                stderr=log,
                env=dict(os.environ if env is None else env),
                cwd=None if cwd is None else str(cwd),
                text=stdout is not None,
                start_new_session=True,
            )

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def stdout(self) -> IO[str] | None:
        """The stdout pipe (``stdout=subprocess.PIPE``), else None."""
        return self.popen.stdout

    @property
    def alive(self) -> bool:
        return self.popen.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def output(self) -> str:
        """Everything in the log so far."""
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return ""

    def tail(self, lines: int = 60) -> str:
        return "\n".join(self.output().splitlines()[-lines:])

    def signal(self, sig: int) -> None:
        """``sig`` to the child's process group (its own children too)."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.popen.pid, sig)

    def stop(self, sigint_s: float = 10.0, sigterm_s: float = 5.0) -> int:
        """SIGINT, SIGTERM after ``sigint_s`` s, SIGKILL after ``sigterm_s`` more; the exit code.
        Whatever of its group is left once it ended (grandchildren) is killed."""
        return stop_children([self], sigint_s, sigterm_s)[0]


def stop_children(
    children: Iterable[Child], sigint_s: float = 10.0, sigterm_s: float = 5.0
) -> list[int]:
    """Stop ``children`` together: SIGINT to every one, SIGTERM to those still running after
    ``sigint_s`` s, SIGKILL after ``sigterm_s`` more; their exit codes, in order."""
    kids = list(children)
    for sig, grace_s in zip(STOP_SIGNALS, (sigint_s, sigterm_s, 10.0), strict=True):
        running = [c for c in kids if c.alive]
        if not running:
            break
        for c in running:
            c.signal(sig)
        deadline = time.monotonic() + grace_s
        for c in running:
            with contextlib.suppress(subprocess.TimeoutExpired):
                c.popen.wait(max(0.0, deadline - time.monotonic()))
    for c in kids:
        c.signal(signal.SIGKILL)  # leftover grandchildren, if any
    return [c.popen.wait() for c in kids]


class ChildProcesses:
    """The named children of one run, their logs ``<name>.log`` in ``log_dir``; started in ``cwd``
    (default: this process's) with ``PYTHONUNBUFFERED=1`` and uncolored ROS logging on top of
    ``env`` (default: this process's environment as each one starts)."""

    def __init__(
        self,
        log_dir: Path,
        env: Mapping[str, str] | None = None,
        cwd: str | os.PathLike[str] | None = None,
    ) -> None:
        self.log_dir = Path(log_dir)
        self.env = env
        self.cwd = cwd
        self.procs: dict[str, Child] = {}

    def start(self, name: str, argv: Sequence[str], *, stdout: int | None = None) -> Child:
        """Start ``argv`` as child ``name`` (a name started again replaces its log)."""
        env = {
            **(os.environ if self.env is None else self.env),
            "PYTHONUNBUFFERED": "1",
            "RCUTILS_COLORIZED_OUTPUT": "0",
        }
        child = Child(
            name, argv, self.log_dir / f"{name}.log", env=env, cwd=self.cwd, stdout=stdout
        )
        self.procs[name] = child
        return child

    def alive(self, name: str) -> bool:
        return self.procs[name].alive

    def stop(self, name: str, grace_s: float = 10.0) -> int:
        """Stop child ``name``: SIGINT, SIGTERM ``grace_s`` s later, then SIGKILL; its exit code."""
        return self.procs[name].stop(sigint_s=grace_s)

    def stop_all(self, grace_s: float = 10.0) -> dict[str, int]:
        """Stop every child together; their exit codes by name."""
        codes = stop_children(self.procs.values(), sigint_s=grace_s)
        return dict(zip(self.procs, codes, strict=True))

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(encoding="utf-8", errors="replace")


def namespace_args(namespace: str) -> list[str]:
    """The ``--ros-args`` rules that put a bam process's nodes in ``namespace`` (every bam name
    is relative, so its topics follow) and its ``/clock`` with them, as the launch files do; none
    for the root."""
    from bam_msgs_py.names import namespace_of

    ns = namespace_of(namespace)
    if ns == "/":
        return []
    return ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]


def keyed_params(params: dict[str, V], namespace: str) -> dict[str, V]:
    """A params file's mapping with its node keys in ``namespace`` (ROS matches the key against
    the node's fully qualified name)."""
    from bam_msgs_py.names import namespace_of, resolve

    if namespace_of(namespace) == "/":
        return params
    return {resolve(k, namespace): v for k, v in params.items()}
