"""Child processes of ``bam demo`` and ``bam study``: each with its log in the output folder, in a
session of its own, stopped with SIGINT, then harder (no ROS import)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
from pathlib import Path

__all__ = ["ChildProcesses"]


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
