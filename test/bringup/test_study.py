"""``bam study`` on the live graph (real processes, lockstep sim): trials with their VEs swapped
as node processes, the trial marks in the bag, Ctrl-C and --resume; bad input before anything
moves."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BAM = str(Path(sys.executable).with_name("bam"))

TWO = """
study: {name: two, session: S1, pause_s: 0.5}
graph: {backend: sim, lockstep: true, layout: composed}
conditions:
  - {protocol: viscous, axis: linear, control: "off", duration_s: 4.5, settle_s: 1.0}
  - {protocol: coulomb, axis: pitch, control: "on", duration_s: 4.5, settle_s: 1.0}
"""


def _env(domain_id: int) -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }


def _marks(bag: Path) -> list[dict[str, str]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from bam_msgs_py.names import Topics

    ts = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with Reader(bag) as reader:
        cons = [c for c in reader.connections if c.topic == Topics.STUDY_TRIAL]
        for c, _t, raw in reader.messages(connections=cons):
            msg = ts.deserialize_cdr(raw, c.msgtype)
            out.append({kv.key: kv.value for kv in msg.status[0].values})
    return out


@pytest.mark.ros
@pytest.mark.slow
def test_a_study_swaps_its_ves_as_nodes_and_marks_its_trials(tmp_path, ros_domain_id):
    study = tmp_path / "two.yaml"
    study.write_text(TWO, encoding="utf-8")
    out = tmp_path / "run"
    proc = subprocess.run(
        [BAM, "study", str(study), "--out", str(out), "--max-speed", "0"],
        capture_output=True,
        text=True,
        timeout=300,
        env=_env(ros_domain_id),
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    progress = json.loads((out / "progress.json").read_text())
    assert progress["done"] == [0, 1] and progress["bags"] == ["bag-1"]
    marks = _marks(out / "bag-1")
    assert [(m["event"], m["index"], m["condition"]) for m in marks] == [
        ("start", "0", "viscous/linear/off"),
        ("end", "0", "viscous/linear/off"),
        ("start", "1", "coulomb/pitch/on"),
        ("end", "1", "coulomb/pitch/on"),
    ]
    assert all(m["session"] == "S1" and m["study"] == "two" for m in marks)
    s0, e0, s1, e1 = (int(m["start_ns"] if m["event"] == "start" else m["end_ns"]) for m in marks)
    assert e0 - s0 == 4_500_000_000 and e1 - s1 == 4_500_000_000
    assert s1 - e0 >= 500_000_000  # the pause, in device time
    # each trial's VE was its own node process, started and stopped
    assert (out / "ve-01-viscous.log").is_file() and (out / "ve-02-coulomb.log").is_file()
    log = (out / "container.log").read_text()
    # the dot changed at each trial's start, and the simulated operator followed from there
    for m in marks[::2]:
        at = int(m["start_ns"]) * 1e-9
        assert f"simulated operator follows the {m['axis']} dot from device time {at:.3f} s" in log
    assert "safe command applied (motor 0)" in log
    assert "trial 2/2 coulomb pitch on" in proc.stderr


@pytest.mark.ros
@pytest.mark.slow
def test_ctrl_c_stops_safely_and_resume_continues_from_the_unfinished_trial(
    tmp_path, ros_domain_id
):
    study = tmp_path / "two.yaml"
    study.write_text(TWO, encoding="utf-8")
    out = tmp_path / "run"
    env = _env(ros_domain_id)
    proc = subprocess.Popen(
        [BAM, "study", str(study), "--out", str(out), "--max-speed", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    deadline = time.monotonic() + 180
    progress = out / "progress.json"
    log = out / "container.log"
    while time.monotonic() < deadline:  # interrupt in the second trial, once it has started
        if log.is_file() and "follows the pitch dot" in log.read_text():
            break
        time.sleep(0.2)
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout[-2000:] + stderr[-2000:]
    assert "resume with: bam study" in stdout
    state = json.loads(progress.read_text())
    assert state["done"] == [0] and state["aborted"] == [1]
    marks = _marks(out / "bag-1")
    assert [m["event"] for m in marks] == ["start", "end", "start", "abort"]
    assert "safe command applied (motor 0)" in (out / "container.log").read_text()
    again = subprocess.run(
        [BAM, "study", str(study), "--out", str(out), "--resume", "--max-speed", "0"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    state = json.loads(progress.read_text())
    assert state["done"] == [0, 1] and state["bags"] == ["bag-1", "bag-2"]
    assert [(m["event"], m["index"]) for m in _marks(out / "bag-2")] == [
        ("start", "1"),
        ("end", "1"),
    ]
    assert "from trial 2" in again.stdout


@pytest.mark.parametrize(
    ("study", "message"),
    [
        ("conditions: [{ve: {kind: lava}, duration_s: 10}]", "ve.kind: must be one of"),
        ("conditions: [{protocol: viscous, controller: {kp: [-1, 1, 1]}}]", "controller: kp"),
        ("conditions: [{ve: {kind: viscous}}]", "no duration_s"),
        (None, "cannot read"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_before_anything_moves(tmp_path, study, message):
    path = tmp_path / "study.yaml"
    if study is not None:
        path.write_text(study, encoding="utf-8")
    out = tmp_path / "run"
    proc = subprocess.run(
        [BAM, "study", str(path), "--out", str(out)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bam study: error: ") and message in lines[0]
    assert not (out / "progress.json").exists() and not (out / "bag-1").exists()
