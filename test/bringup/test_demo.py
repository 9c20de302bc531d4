"""The main job end to end: ``bam demo`` on the simulated BAM, short, in real processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BAM = str(Path(sys.executable).with_name("bam"))
SEED, DURATION_S = 1, "8"


def _demo(out: Path, domain_id: int, *extra: str) -> tuple[dict[str, dict], str]:
    """Run ``bam demo`` (viscous trial, linear axis); its metrics per controller mode, stdout."""
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    proc = subprocess.run(
        [BAM, "demo", "--out", str(out), "--duration", DURATION_S, "--seed", str(SEED), *extra],
        capture_output=True,
        text=True,
        timeout=420,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    # The report lines, not the progress bars, so that a failure shows what went wrong.
    report = "\n".join(ln for ln in proc.stdout.splitlines() if not ln.startswith("\r"))
    report = "\n".join(ln.rsplit("\r", 1)[-1] for ln in report.splitlines())
    assert "driver safe state confirmed (motor 0)" in proc.stdout, report + proc.stderr[-3000:]
    assert "recording: complete" in proc.stdout, report + proc.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    return ({s["mode"]: s["metrics"] for s in metrics["segments"] if "metrics" in s}, proc.stdout)


@pytest.fixture(scope="module")
def sim_demo(tmp_path_factory, ros_domain_id) -> tuple[Path, dict[str, dict], str]:
    out = tmp_path_factory.mktemp("demo_sim") / "demo"
    return out, *_demo(out, ros_domain_id)


@pytest.mark.ros
@pytest.mark.slow
def test_demo_runs_off_then_on_and_stops_cleanly(sim_demo):
    out, by_mode, _ = sim_demo
    assert set(by_mode) == {"off", "on"}
    # The paper's claim in the graph: interaction control brings the rendered damping to the
    # commanded 44 N·s/m; the open loop is far off on the linear axis (its friction).
    assert abs(by_mode["on"]["damping_estimate"] - 44.0) < abs(
        by_mode["off"]["damping_estimate"] - 44.0
    )
    assert abs(by_mode["on"]["damping_estimate"] - 44.0) < 0.1 * 44.0
    assert by_mode["on"]["itae"] < by_mode["off"]["itae"]
    for name in ("report.md", "fig4_force_velocity.png", "fig5_force_tracking.png"):
        assert (out / name).is_file()
    assert (out / "bag" / "metadata.yaml").is_file()


@pytest.mark.ros
@pytest.mark.slow
def test_demo_over_can_gives_the_sim_metrics(sim_demo, tmp_path, ros_domain_id):
    """The same trial with ``--backend can``: sim_firmware in its own process, SYNC-clocked,
    every sample over CAN frames (python-can-remote on 127.0.0.1), the driver in lockstep with
    the lab frame map. The metrics equal the sim backend's within noise (the frames quantize
    brake currents and motor torque)."""
    _, sim, _ = sim_demo
    can, _ = _demo(tmp_path / "demo_can", ros_domain_id, "--backend", "can")
    assert set(can) == set(sim) == {"off", "on"}
    for mode in ("off", "on"):
        a, b = can[mode], sim[mode]
        se = (a["damping_se"] ** 2 + b["damping_se"] ** 2) ** 0.5
        assert abs(a["damping_estimate"] - b["damping_estimate"]) <= 3.0 * se + 0.05, (mode, a, b)
        assert abs(a["damping_r2"] - b["damping_r2"]) <= 0.01, (mode, a, b)
        assert abs(a["rms_error"] - b["rms_error"]) <= 0.05 * b["rms_error"], (mode, a, b)
        assert abs(a["itae"] - b["itae"]) <= 0.10 * b["itae"] + 1.0, (mode, a, b)
    assert abs(can["on"]["damping_estimate"] - 44.0) < 0.1 * 44.0


@pytest.mark.ros
@pytest.mark.slow
def test_demo_session_is_passive_at_the_users_port(sim_demo):
    """Issue #11 item 5: the paper's own trial comes out PASSIVE. The motor compensates friction
    (positive net work, which the old audit flagged) and stays below the friction dissipated;
    the demo prints the verdict and the motor line."""
    out, _, stdout = sim_demo
    audit = json.loads((out / "metrics.json").read_text())["passivity"]
    assert audit["verdict"] == "PASSIVE", audit["flags"]
    motor = audit["motor"]
    assert 0.0 < motor["judged_net_J"] < motor["friction_dissipated_low_J"]
    assert audit["port"]["energy_to_user_J"] < 0.0
    tank = audit["tank"]  # the driver's tank agrees, on its own line
    assert tank["ok"] is True and tank["lowest_J"] >= 0.0, tank
    assert "Passivity at the user's port: PASSIVE (" in stdout
    assert "Motor: within the friction it cancels: net work " in stdout
    assert " J of friction dissipated" in stdout
    assert "Driver tank (applied command, whole driver run): lowest " in stdout
    assert "Protections: all in force" in stdout


@pytest.mark.slow
def test_demo_refuses_a_too_short_trial(tmp_path):
    proc = subprocess.run(
        [BAM, "demo", "--out", str(tmp_path), "--duration", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "at least 5 s" in proc.stdout
