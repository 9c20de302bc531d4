"""The main job end to end: ``bam demo`` on the simulated BAM, short, in real processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy cannot be imported")

BAM = str(Path(sys.executable).with_name("bam"))


@pytest.mark.ros
@pytest.mark.slow
def test_demo_runs_off_then_on_and_stops_cleanly(tmp_path, ros_domain_id):
    out = tmp_path / "demo"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain_id),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.run([BAM, "demo", "--out", str(out), "--duration", "8", "--seed", "1"],
                          capture_output=True, text=True, timeout=420, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "driver safe state confirmed (motor 0)" in proc.stdout
    assert "recording: complete" in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    by_mode = {s["mode"]: s["metrics"] for s in metrics["segments"] if "metrics" in s}
    assert set(by_mode) == {"off", "on"}
    # The paper's claim in the graph: interaction control brings the rendered damping to the
    # commanded 44 N·s/m; the open loop is far off on the linear axis (its friction).
    assert abs(by_mode["on"]["damping_estimate"] - 44.0) < abs(by_mode["off"]["damping_estimate"]
                                                                - 44.0)
    assert abs(by_mode["on"]["damping_estimate"] - 44.0) < 0.1 * 44.0
    assert by_mode["on"]["itae"] < by_mode["off"]["itae"]
    for name in ("report.md", "fig4_force_velocity.png", "fig5_force_tracking.png"):
        assert (out / name).is_file()
    assert (out / "bag" / "metadata.yaml").is_file()


def test_demo_refuses_a_too_short_trial(tmp_path):
    proc = subprocess.run([BAM, "demo", "--out", str(tmp_path), "--duration", "1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "at least 5 s" in proc.stdout
