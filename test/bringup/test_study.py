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
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_helpers import end_processes, marked_processes, wait_for

BAM = str(Path(sys.executable).with_name("bam"))

TWO = """
study: {name: two, session: S1, pause_s: 0.5}
graph: {backend: sim, lockstep: true, layout: composed}
conditions:
  - {protocol: viscous, axis: linear, control: "off", duration_s: 4.5, settle_s: 1.0}
  - {protocol: coulomb, axis: pitch, control: "on", duration_s: 4.5, settle_s: 1.0}
"""


@pytest.fixture
def study_env(ros_domain_id: int) -> Iterator[dict[str, str]]:
    """The environment of a ``bam study`` run, marked so that whatever it started and left
    running when the test failed (the graph's processes are in sessions of their own) is ended
    with the test, not left publishing into the next tests of this worker's ROS domain."""
    mark = f"BAM_TEST_STUDY_{os.getpid()}_{uuid.uuid4().hex[:8]}"
    yield {
        **os.environ,
        "ROS_DOMAIN_ID": str(ros_domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        mark: "1",
    }
    end_processes(marked_processes(mark))


def _marks(bag: Path) -> list[dict[str, str]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from bam_msgs_py.names import Topics, resolve

    ts = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with Reader(bag) as reader:
        cons = [c for c in reader.connections if c.topic == resolve(Topics.STUDY_TRIAL)]
        for c, _t, raw in reader.messages(connections=cons):
            msg = ts.deserialize_cdr(raw, c.msgtype)
            out.append({kv.key: kv.value for kv in msg.status[0].values})
    return out


@pytest.mark.ros
@pytest.mark.slow
def test_a_study_swaps_its_ves_as_nodes_and_marks_its_trials(tmp_path, study_env):
    study = tmp_path / "two.yaml"
    study.write_text(TWO, encoding="utf-8")
    out = tmp_path / "run"
    proc = subprocess.run(
        [BAM, "study", str(study), "--out", str(out), "--max-speed", "0"],
        capture_output=True,
        text=True,
        timeout=300,
        env=study_env,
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


TWELVE = """
study: {name: twelve, session: P05, repetitions: 3, order: randomized, order_seed: 5, pause_s: 0.2}
graph: {backend: sim, lockstep: true, layout: composed}
conditions:
  - {protocol: viscous, axis: linear, control: "off", duration_s: 2.5, settle_s: 1.0}
  - {protocol: viscous, axis: linear, control: "on", duration_s: 2.5, settle_s: 1.0}
  - {protocol: coulomb, axis: linear, control: "off", duration_s: 2.5, settle_s: 1.0}
  - {protocol: coulomb, axis: linear, control: "on", duration_s: 2.5, settle_s: 1.0}
"""


@pytest.mark.ros
@pytest.mark.slow
def test_a_randomized_12_trial_study_resumes_after_ctrl_c_and_reports_mean_and_sd(
    tmp_path, study_env
):
    """Issue #20: 4 conditions × 3 repetitions in a seeded random order; Ctrl-C in trial 5 stops
    the device safely (that trial aborted, 4 done), --resume runs trials 5-12 into a second bag
    in the planned order, and the report has every condition's mean ± SD over its 3."""
    from bam_experiments.study import load_study, plan

    study = tmp_path / "twelve.yaml"
    study.write_text(TWELVE, encoding="utf-8")
    order = [(t.condition.name, t.repetition) for t in plan(load_study(study))]
    out = tmp_path / "run"
    env = study_env
    proc = subprocess.Popen(
        [BAM, "study", str(study), "--out", str(out), "--max-speed", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    progress = out / "progress.json"
    # interrupt once trial 5 is under way
    wait_for(
        lambda: progress.is_file() and len(json.loads(progress.read_text())["done"]) == 4,
        240,
        0.1,
        "four trials done",
    )
    log = out / "container.log"
    marks_before = log.read_text().count("simulated operator follows")
    wait_for(
        lambda: log.read_text().count("simulated operator follows") > marks_before,
        60,
        0.1,
        "trial 5's start",
    )
    time.sleep(1.0)  # let time pass: the interrupt comes in the middle of trial 5
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout[-2000:] + stderr[-2000:]
    assert "resume with: bam study" in stdout
    state = json.loads(progress.read_text())
    assert state["done"] == [0, 1, 2, 3] and state["aborted"] == [4]
    assert [tuple(o) for o in state["order"]] == order
    assert [m["event"] for m in _marks(out / "bag-1")][-2:] == ["start", "abort"]
    assert "safe command applied (motor 0)" in log.read_text()
    again = subprocess.run(
        [BAM, "study", str(study), "--out", str(out), "--resume", "--max-speed", "0"],
        capture_output=True,
        text=True,
        timeout=400,
        env=env,
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "from trial 5" in again.stdout
    state = json.loads(progress.read_text())
    assert state["done"] == list(range(12)) and state["bags"] == ["bag-1", "bag-2"]
    marks = _marks(out / "bag-2")
    starts = [(m["condition"], int(m["repetition"])) for m in marks if m["event"] == "start"]
    assert starts == order[4:]
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "viscous/linear/off",
        "viscous/linear/on",
        "coulomb/linear/off",
        "coulomb/linear/on",
    ):
        entry = metrics[key]
        assert entry["n"] == 3 and len(entry["repetitions"]) == 3, (key, entry["excluded"])
        assert entry["sd"]["rms_error_joint"] is not None and entry["rms_error_joint"] > 0.0
    report = (out / "report.md").read_text()
    assert "## viscous/linear" in report and " ± " in report
    assert "done 12, aborted 1" in report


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
