"""``ros2 run bam_experiments bam study`` from the colcon workspace (issue #20), as on the lab PC:
the workspace's executables (the graph, the recorder and each trial's VE node), the installed
config, the trial marks in the bag and the per-condition report."""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)

STUDY = """
study: {name: labpc, session: S1, pause_s: 0.5}
graph: {backend: sim, lockstep: true, layout: composed}
conditions:
  - {protocol: viscous, axis: linear, control: "off", duration_s: 2.5, settle_s: 1.0}
  - {protocol: viscous, axis: linear, control: "on", duration_s: 2.5, settle_s: 1.0}
"""


@pytest.mark.ros
@pytest.mark.slow
def test_bam_study_with_ros2_run(colcon_ws):
    cwd = colcon_ws.new_cwd("study")
    (cwd / "labpc.yaml").write_text(STUDY, encoding="utf-8")
    proc = colcon_ws.run(
        "ros2 run bam_experiments bam study labpc.yaml --out out/s1 --max-speed 0",
        cwd=cwd,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-6000:]
    out = cwd / "out" / "s1"
    assert "2 of 2 trials done" in proc.stdout, proc.stdout[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert {"viscous/linear/off", "viscous/linear/on"} <= set(metrics)
    assert metrics["viscous/linear/on"]["n"] == 1
    assert "## viscous/linear" in (out / "report.md").read_text()
    # The workspace's executables ran (each log starts with its command line), not the venv's.
    for name, pkg in (
        ("container", "bam_bringup"),
        ("recorder", "bam_session"),
        ("ve-01-viscous", "bam_virtual_env"),
    ):
        first = (out / f"{name}.log").read_text().splitlines()[0]
        assert first.startswith(f"$ {colcon_ws.install / pkg / 'lib' / pkg}/"), first
