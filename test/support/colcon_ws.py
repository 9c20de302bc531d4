"""The lab PC's way of working, for tests: a colcon workspace outside the repository, its shell.

:func:`build_workspace` copies the repository into ``<tmp>/ws/src/bam`` (as a clone in a
workspace's ``src/``), runs ``colcon build`` from ``<tmp>/ws`` and returns a :class:`Workspace`
whose commands run the way a user types them on the lab PC: ``bash -c 'source
ws/install/setup.bash && exec COMMAND'`` from a folder outside both the repository and the
workspace, with the ROS 2 command line on PATH and nothing of the repository's venv besides it.

The ROS 2 command line: a ``ros2`` (and ``colcon``) already on PATH outside the venv (a lab PC
with apt ROS 2 sourced) is used as it is; otherwise the venv's, from the vendored wheels of
``tools/ros2-tools`` (``make setup``). The session-scoped fixture ``colcon_ws`` (test/conftest.py)
builds the workspace once for the packaging tests and the lab-PC tests.
"""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ros_helpers import DEFAULT_TIMEOUT, Launcher, Proc, ros_env, wait_for

REPO = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
COPY_IGNORE = shutil.ignore_patterns(
    ".git",
    ".venv*",
    "build",
    "install",
    "log",
    "out",
    "__pycache__",
    "*.egg-info",
    ".pytest_cache",
    ".ruff_cache",
    ".hypothesis",
    "*.mcap",
)


@dataclass(frozen=True)
class Toolchain:
    """Where ``ros2`` and ``colcon`` come from: ``system`` (PATH) or ``venv`` (tools/ros2-tools)."""

    ros2: Path
    colcon: Path
    origin: str


def outside_path() -> list[str]:
    """$PATH without the venv's bin folder (the lab PC has no bam console scripts on PATH)."""
    venv = VENV_BIN.resolve()
    return [
        p for p in os.environ.get("PATH", "").split(os.pathsep) if p and Path(p).resolve() != venv
    ]


def find_toolchain() -> Toolchain:
    """A ``ros2`` and ``colcon`` on PATH outside the venv, else the venv's (module doc)."""
    path = os.pathsep.join(outside_path())
    ros2, colcon = shutil.which("ros2", path=path), shutil.which("colcon", path=path)
    if ros2 and colcon:
        return Toolchain(Path(ros2), Path(colcon), "system")
    ros2_venv, colcon_venv = VENV_BIN / "ros2", VENV_BIN / "colcon"
    for exe in (ros2_venv, colcon_venv):
        if not exe.is_file():
            raise FileNotFoundError(f"{exe} missing: run `make setup` (tools/ros2-tools)")
    return Toolchain(ros2_venv, colcon_venv, "venv")


@dataclass
class Workspace:
    """A built colcon workspace and the lab PC's shell around it (module doc)."""

    root: Path
    toolchain: Toolchain
    home: Path
    """Scratch folder of this workspace: the tools' bin folder, ROS logs, temporary files."""
    env: dict[str, str] = field(default_factory=dict)

    @property
    def src(self) -> Path:
        """The repository's copy: ``ws/src/bam``."""
        return self.root / "src" / "bam"

    @property
    def install(self) -> Path:
        return self.root / "install"

    @property
    def setup_bash(self) -> Path:
        return self.install / "setup.bash"

    def new_cwd(self, name: str) -> Path:
        """A fresh folder outside the repository and the workspace to run commands from."""
        path = self.home / "cwd" / name
        path.mkdir(parents=True, exist_ok=False)
        return path

    def shell(self, command: str) -> list[str]:
        """argv running ``command`` after ``source install/setup.bash`` (the lab PC's shell)."""
        return ["bash", "-c", f"source {self.setup_bash} && exec {command}"]

    def run(
        self,
        command: str,
        cwd: Path,
        timeout: float = DEFAULT_TIMEOUT,
        env: Mapping[str, str] | None = None,
    ) -> subprocess.CompletedProcess[str]:
        """Run ``command`` to its end in the lab shell; stdout and stderr together."""
        return subprocess.run(
            self.shell(command),
            cwd=cwd,
            env={**self.env, **(env or {})},
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=timeout,
        )

    def run_until(
        self, command: str, cwd: Path, until: str | None = None
    ) -> subprocess.CompletedProcess[str]:
        """Run a ``ros2`` command to its end; with ``until`` (a regular expression), run it again
        while its output does not match yet (the graph is still being discovered)."""
        result: dict[str, subprocess.CompletedProcess[str]] = {}

        def attempt() -> bool:
            result["proc"] = self.run(command, cwd=cwd)
            return until is None or re.search(until, result["proc"].stdout) is not None

        wait_for(
            attempt,
            interval=0.5,
            what=lambda: f"`{command}` to answer; last output:\n{result['proc'].stdout}",
        )
        return result["proc"]

    def start(self, launch: Launcher, command: str, cwd: Path, name: str) -> Proc:
        """Start ``command`` in the lab shell as a test process (stopped at teardown)."""
        return launch(self.shell(command), name=name, env=self.env, cwd=cwd)


def console_scripts(setup_py: Path) -> list[str]:
    """Executable names of the ``console_scripts`` entry points in a setup.py (parsed, not run)."""
    for node in ast.walk(ast.parse(setup_py.read_text())):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            entry_points = ast.literal_eval(node.value)
            return [s.split("=")[0].strip() for s in entry_points.get("console_scripts", [])]
    return []


def lab_env(tools_bin: Path, home: Path, toolchain: Toolchain) -> dict[str, str]:
    """The lab shell's environment: the session's ROS settings, PATH = the ROS 2 tools + PATH
    outside the venv, nothing of a previously sourced workspace or a config override."""
    env = ros_env()
    env["PATH"] = os.pathsep.join([str(tools_bin), *outside_path()])
    for var in ("VIRTUAL_ENV", "BAM_CONFIG_DIR", "COLCON_PREFIX_PATH"):
        env.pop(var, None)
    if toolchain.origin == "venv":  # no apt ROS underneath: setup.bash sets all of these
        for var in ("AMENT_PREFIX_PATH", "PYTHONPATH", "CMAKE_PREFIX_PATH"):
            env.pop(var, None)
    (home / "ros_log").mkdir(exist_ok=True)
    (home / "tmp").mkdir(exist_ok=True)
    env["ROS_LOG_DIR"] = str(home / "ros_log")
    env["TMPDIR"] = str(home / "tmp")  # launch_ros writes its parameter files here
    return env


def build_workspace(tmp: Path, timeout: float = 900.0) -> Workspace:
    """Copy the repository into ``tmp/ws/src/bam``, ``colcon build`` it from ``tmp/ws``."""
    toolchain = find_toolchain()
    root, home = tmp / "ws", tmp / "lab"
    home.mkdir(parents=True)
    tools_bin = home / "bin"
    tools_bin.mkdir()
    for exe in (toolchain.ros2, toolchain.colcon):
        (tools_bin / exe.name).symlink_to(exe)
    shutil.copytree(REPO, root / "src" / "bam", ignore=COPY_IGNORE, symlinks=True)
    ws = Workspace(
        root=root, toolchain=toolchain, home=home, env=lab_env(tools_bin, home, toolchain)
    )
    t0 = time.monotonic()
    proc = subprocess.run(
        ["bash", "-c", "exec colcon build"],
        cwd=root,
        env=ws.env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if proc.returncode != 0:
        raise RuntimeError(
            f"colcon build failed ({toolchain.origin} toolchain):\n"
            f"{proc.stdout[-6000:]}\n{proc.stderr[-4000:]}"
        )
    print(f"colcon build ({toolchain.origin} ros2/colcon) took {time.monotonic() - t0:.1f} s")
    return ws
