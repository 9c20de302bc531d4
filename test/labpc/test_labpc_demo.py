"""``ros2 run bam_experiments bam demo`` from the colcon workspace completes and writes its report.

As on the lab PC (see test_ros2_run.py). The demo starts the recorder and the container as
child processes; from a workspace it must start the workspace's executables and find the
installed config (it failed with "no bam config folder found" before). 5 s per phase is the
shortest run ``bam demo`` accepts (3 s settle + data).
"""

from __future__ import annotations

import json
import re

import pytest

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)


@pytest.mark.ros
@pytest.mark.slow
def test_bam_demo_with_ros2_run(colcon_ws):
    cwd = colcon_ws.new_cwd("demo")
    proc = colcon_ws.run(
        "ros2 run bam_experiments bam demo --duration 5 --max-speed 0", cwd=cwd, timeout=300
    )
    assert proc.returncode == 0, proc.stdout[-6000:]
    assert re.search(r"graph stopped: .*container exit 0", proc.stdout), proc.stdout[-3000:]
    (out,) = sorted((cwd / "out").glob("demo-*"))
    assert (out / "report.md").is_file() and (out / "fig4_force_velocity.png").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert [s["mode"] for s in metrics["segments"]] == ["off", "on"]
    assert metrics["counts"]["/bam/joint_states"] > 1000
    # The workspace's executables ran (each log starts with its command line), not the venv's.
    for name, pkg in (("container", "bam_bringup"), ("recorder", "bam_session")):
        first = (out / f"{name}.log").read_text().splitlines()[0]
        assert first.startswith(f"$ {colcon_ws.install / pkg / 'lib' / pkg / name} "), first
