"""The main job end to end: ``bam demo`` on the simulated BAM, short, in real processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.long  # three bam demo runs (test/conftest.py)

BAM = str(Path(sys.executable).with_name("bam"))
SEED, DURATION_S = 1, "5"
"""5 s per phase: the shortest ``bam demo`` accepts (3 s settle, 2 s analysed at 1 kHz)."""


def _demo(out: Path, domain_id: int, *extra: str) -> tuple[dict[str, dict], str]:
    """Run ``bam demo`` (viscous trial, linear axis); its metrics per controller mode, stdout."""
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    proc = subprocess.run(
        [
            BAM,
            "demo",
            "--out",
            str(out),
            "--duration",
            DURATION_S,
            "--seed",
            str(SEED),
            "--max-speed",
            "0",
            *extra,
        ],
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


def _deterministic(doc: dict) -> dict:
    """metrics.json without what the wall clock decides (issue #19: two lockstep runs of a seed
    give the same metrics, wall times aside): the output paths; the loop timing; the number of
    /diagnostics messages and of guard reports (the driver's statuses go out on the wall clock);
    how often the driver re-sent its first sample while the graph came up; and the state topics
    the recorder catches from whenever its reader matched (/parameter_events, the first
    /bam/actuator_state: neither is re-sent), and so the segmentation's note of the evidence it
    found ("/parameter_events: none in the bag" or not); and the task node's display streams
    (/bam/target, /bam/markers at 100 Hz: a timer on the device clock fires once per clock
    jump, so a run faster than the node, or a stalled VM catching up, draws fewer dots: 1600
    against 1595 seen; the simulated operator follows the dot inside the driver, not these
    messages); and the note that the first sample preceded the driver's activation, which is
    there only when the recorder's /diagnostics reader matched before the driver's configure-time
    status (the sample itself, its safe command and every metric are the same)."""
    doc = json.loads(json.dumps(doc))
    doc["notes"] = [n for n in doc["notes"] if "precede the driver's activation" not in n]
    doc.pop("bag")
    doc.pop("loop_timing")
    doc.pop("segmentation")
    doc["guard"].pop("reports")
    rec = doc["recording"]
    rec.pop("path")
    for counts in (doc["counts"], rec["counts"]):
        for topic in (
            "/diagnostics",
            "/parameter_events",
            "/bam/actuator_state",
            "/bam/target",
            "/bam/markers",
        ):
            counts.pop(topic, None)
            counts.pop(topic.lstrip("/"), None)  # the recorder's keys: the contract's names
    for stream in rec["streams"].values():
        stream.pop("resent")
    return doc


@pytest.mark.ros
@pytest.mark.slow
def test_two_lockstep_demos_of_a_seed_give_the_same_metrics(sim_demo, tmp_path, ros_domain_id):
    """The switch is scheduled for a device-time instant and the lockstep run ends at one:
    the same seed gives the same segments, metrics, passivity audit and guard figures, in the
    root namespace and under ``--namespace left``."""
    out, by_mode, _ = sim_demo
    # The second one in a namespace: the graph under /left is the same graph (its bag holds the
    # /left/bam/... names, the analysis finds the one graph).
    again, _ = _demo(tmp_path / "again", ros_domain_id, "--namespace", "left")
    assert again == by_mode
    first = json.loads((out / "metrics.json").read_text())
    second = json.loads((tmp_path / "again" / "metrics.json").read_text())
    assert "/left/bam/joint_states" in second["counts"], second["counts"]
    assert second["recording"].pop("namespace") == "/left"
    first["recording"].pop("namespace")
    second["counts"] = {k.removeprefix("/left"): v for k, v in second["counts"].items()}
    assert _deterministic(first) == _deterministic(second)
    segs = first["segments"]
    assert [s["control"] for s in segs] == ["off", "on"]
    assert [s["t_start_s"] for s in segs] == pytest.approx([0.0, float(DURATION_S)])
    assert [s["n_samples"] for s in segs] == [1000 * int(DURATION_S)] * 2  # 1 kHz


@pytest.mark.ros
@pytest.mark.slow
def test_demo_prints_the_table_of_bam_analyze_on_its_bag(sim_demo, tmp_path):
    """One analysed window: ``bam analyze`` on the demo's bag prints the demo's table, digit
    for digit."""
    out, _, stdout = sim_demo
    proc = subprocess.run(
        [BAM, "analyze", str(out / "bag"), "--out", str(tmp_path / "a")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = [ln for ln in stdout.splitlines() if ln.startswith("|")]
    assert len(table) == 4 and "| ITAE (N·s², on 34.8 s) | paper |" in table[0]
    analyzed = proc.stdout.splitlines()
    start = analyzed.index(table[0])
    assert analyzed[start : start + 4] == table


@pytest.mark.ros
@pytest.mark.slow
def test_demo_over_can_gives_the_sim_metrics(sim_demo, tmp_path, ros_domain_id):
    """The same trial with ``--backend can``: sim_firmware in its own process, SYNC-clocked,
    every sample over CAN frames (the socketcand protocol on 127.0.0.1: the lighter transport,
    python-can-remote's is the CAN-backend graph tests'), the driver in lockstep with the lab
    frame map. The metrics equal the sim backend's within noise (the frames quantize
    brake currents and motor torque)."""
    _, sim, _ = sim_demo
    from bam_sim.firmware.loopback import free_loopback_ports

    port = str(free_loopback_ports(2))  # not the default: a parallel session may hold it
    can, _ = _demo(
        tmp_path / "demo_can",
        ros_domain_id,
        "--backend",
        "can",
        "--can-port",
        port,
        "--transport",
        "socketcand",
    )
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
    assert proc.returncode == 2 and proc.stdout == "", proc.stdout
    assert proc.stderr.count("\n") == 1 and "at least 5 s" in proc.stderr, proc.stderr
    assert not tmp_path.exists() or not any(tmp_path.iterdir())  # nothing started


@pytest.mark.ros
@pytest.mark.slow
def test_demo_whose_firmware_cannot_start_says_so_and_commands_nothing(tmp_path, ros_domain_id):
    """``--backend can`` on a port another program holds: sim_firmware cannot serve, and the demo
    says so in one line per problem, exit 1, before any node commanded the device."""
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run(
            [
                BAM,
                "demo",
                "--out",
                str(tmp_path / "d"),
                "--backend",
                "can",
                "--can-port",
                str(port),
            ],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "ROS_DOMAIN_ID": str(ros_domain_id)},
        )
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert "bam demo: sim_firmware did not start; see " in proc.stderr, proc.stderr
    assert "driver not started (the device was never commanded)" in proc.stdout, proc.stdout
    assert not (tmp_path / "d" / "metrics.json").exists()  # no trial: nothing to report
