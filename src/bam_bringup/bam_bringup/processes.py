"""Child processes of ``bam demo`` and ``bam study``: each with its log in the output folder, in a
session of its own, stopped with SIGINT, then harder (no ROS import)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
from pathlib import Path
from typing import TypeVar

V = TypeVar("V")

__all__ = ["ChildProcesses", "keyed_params", "namespace_args"]


class ChildProcesses:
    """Child processes with their logs in the output folder; stopped with SIGINT, then harder."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, argv: list[str]) -> None:
        log = open(self.log_dir / f"{name}.log", "wb")  # noqa: SIM115 - lives with the process
        log.write(f"$ {shlex.join(argv)}\n".encode())  # which executable ran, first line
        log.flush()
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0"}
        self.procs[name] = subprocess.Popen(
            argv, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )

    def alive(self, name: str) -> bool:
        return self.procs[name].poll() is None

    def stop(self, name: str, grace_s: float = 10.0) -> int:
        proc = self.procs[name]
        for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if proc.poll() is not None:
                break
            proc.send_signal(sig)
            try:
                proc.wait(wait_s)
            except subprocess.TimeoutExpired:
                continue
        return proc.wait()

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
