"""Every executable of the colcon workspace starts with ``ros2 run``, reports ready, stops cleanly.

As on the lab PC: the session's workspace (``colcon_ws``: the repository in ``ws/src/bam``, built
with ``colcon build``), ``source install/setup.bash``, the real ``ros2`` command line, a current
folder outside the repository and the workspace. Each command waits for the executable's ready
line, then SIGINT (Ctrl-C) must end it with exit 0: nodes log ``ready`` after start-up
(``bam_msgs_py.node_process``), ``sim_firmware`` prints its ``"event": "ready"`` JSON line.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from colcon_ws import console_scripts

from bam_sim.firmware.loopback import free_loopback_ports

REPO = Path(__file__).resolve().parents[2]

# "package/executable": (arguments, the ready lines it must print)
RUNS: dict[str, tuple[str, tuple[str, ...]]] = {
    "bam_driver/driver": ("", (r"\[bam_driver\]: ready",)),
    "bam_sim/sim_firmware": ("--port {port}", (r'"event": "ready"',)),
    "bam_control/controller": ("", (r"\[bam_controller\]: ready",)),
    "bam_virtual_env/ve": ("--kind wall", (r"\[bam_ve_wall\]: ready",)),
    "bam_virtual_env/viscous": ("", (r"\[bam_ve_viscous\]: ready",)),
    "bam_virtual_env/coulomb": ("", (r"\[bam_ve_coulomb\]: ready",)),
    "bam_virtual_env/wall": ("", (r"\[bam_ve_wall\]: ready",)),
    "bam_virtual_env/free": ("", (r"\[bam_ve_free\]: ready",)),
    "bam_bringup/task": ("", (r"\[bam_task\]: ready",)),
    "bam_session/recorder": ("--out {tmp}/bag", (r"\[bam_recorder\]: ready",)),
    "bam_bringup/container": (
        "",
        (
            r"\[bam_driver\]: ready",
            r"\[bam_controller\]: ready",
            r"\[bam_ve_viscous\]: ready",
            r"\[bam_task\]: ready",
        ),
    ),
}
ONE_SHOT = {
    "bam_experiments/bam": ("--help", "usage: bam"),
    "bam_description/urdf": ("--help", "usage: urdf"),
}
"""Executables that do their job and exit: (arguments, what the output must contain)."""


def all_console_scripts() -> set[str]:
    return {
        f"{p.parent.name}/{exe}" for p in REPO.glob("src/*/setup.py") for exe in console_scripts(p)
    }


def test_every_console_script_is_checked():
    assert set(RUNS) | set(ONE_SHOT) == all_console_scripts()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("target", sorted(RUNS))
def test_ros2_run_reports_ready_and_stops_cleanly(colcon_ws, launch, target):
    pkg, exe = target.split("/")
    args, ready = RUNS[target]
    cwd = colcon_ws.new_cwd(f"run_{pkg}_{exe}")
    args = args.format(port=free_loopback_ports(2), tmp=cwd)
    proc = colcon_ws.start(launch, f"ros2 run {pkg} {exe} {args}".strip(), cwd, name=exe)
    for pattern in ready:
        proc.wait_for_output(pattern)
    assert proc.stop() == 0, proc.describe()
    assert "Traceback" not in proc.output(), proc.describe()


@pytest.mark.slow
@pytest.mark.parametrize("target", sorted(ONE_SHOT))
def test_ros2_run_one_shot(colcon_ws, target):
    pkg, exe = target.split("/")
    args, expected = ONE_SHOT[target]
    proc = colcon_ws.run(f"ros2 run {pkg} {exe} {args}", cwd=colcon_ws.new_cwd(f"run_{exe}"))
    assert proc.returncode == 0, proc.stdout
    assert expected in proc.stdout
