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
from dataclasses import dataclass
from pathlib import Path

import pytest
from ros_helpers import end_processes, marked_processes, wait_for

pytestmark = pytest.mark.long  # the study_run fixture: two bam study runs (test/conftest.py)

BAM = str(Path(sys.executable).with_name("bam"))

FOUR = """
study: {name: four, session: P05, repetitions: 2, order: randomized, order_seed: 5, pause_s: 0.5}
graph: {backend: sim, lockstep: true, layout: composed}
conditions:
  - {protocol: viscous, axis: linear, control: "off", duration_s: 2.5, settle_s: 1.0}
  - {protocol: coulomb, axis: pitch, control: "on", duration_s: 2.5, settle_s: 1.0}
"""
CONDITIONS = ("viscous/linear/off", "coulomb/pitch/on")
INTERRUPTED = 2
"""The trial (0-based) Ctrl-C comes in: trials 0 and 1 done, 2 aborted, 2-3 run on --resume.
Order seed 5 plans viscous, coulomb, coulomb, viscous: each condition has a repetition in each
bag, and the coulomb one of bag-2 is the aborted trial's re-run."""


@pytest.fixture(scope="module")
def study_env(ros_domain_id: int) -> Iterator[dict[str, str]]:
    """The environment of a ``bam study`` run, marked so that whatever it started and left
    running when a test failed (the graph's processes are in sessions of their own) is ended
    with the module's tests, not left publishing into the next tests of this worker's ROS domain."""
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


@dataclass
class StudyRun:
    """One study of :data:`FOUR`, interrupted with Ctrl-C in trial :data:`INTERRUPTED` and run to
    its end with ``--resume``: what the tests below read."""

    out: Path
    order: list[tuple[str, int]]
    interrupted: subprocess.CompletedProcess[str]
    after_interrupt: dict
    resumed: subprocess.CompletedProcess[str]


@pytest.fixture(scope="module")
def study_run(tmp_path_factory, study_env) -> StudyRun:
    """Up to the interrupt in real time (--max-speed 1: Ctrl-C lands inside a trial), then as
    fast as the graph goes (--resume --max-speed 0)."""
    from bam_experiments.study import load_study, plan

    tmp = tmp_path_factory.mktemp("study")
    study = tmp / "four.yaml"
    study.write_text(FOUR, encoding="utf-8")
    order = [(t.condition.name, t.repetition) for t in plan(load_study(study))]
    out = tmp / "run"
    proc = subprocess.Popen(
        [BAM, "study", str(study), "--out", str(out), "--max-speed", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=study_env,
    )
    progress = out / "progress.json"
    try:
        wait_for(
            lambda: (
                progress.is_file() and len(json.loads(progress.read_text())["done"]) == INTERRUPTED
            ),
            240,
            0.1,
            f"{INTERRUPTED} trials done",
        )
        log = out / "container.log"
        marks_before = log.read_text().count("simulated operator follows")
        wait_for(
            lambda: log.read_text().count("simulated operator follows") > marks_before,
            60,
            0.1,
            f"trial {INTERRUPTED + 1}'s start",
        )
        time.sleep(1.0)  # let time pass: the interrupt comes in the middle of the trial
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    interrupted = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    after_interrupt = json.loads(progress.read_text())
    resumed = subprocess.run(
        [BAM, "study", str(study), "--out", str(out), "--resume", "--max-speed", "0"],
        capture_output=True,
        text=True,
        timeout=400,
        env=study_env,
    )
    return StudyRun(out, order, interrupted, after_interrupt, resumed)


@pytest.mark.ros
@pytest.mark.slow
def test_ctrl_c_stops_the_device_safely_and_aborts_that_trial(study_run):
    run = study_run
    p = run.interrupted
    assert p.returncode == 130, p.stdout[-2000:] + p.stderr[-2000:]
    assert "resume with: bam study" in p.stdout
    state = run.after_interrupt
    assert state["done"] == list(range(INTERRUPTED)) and state["aborted"] == [INTERRUPTED]
    assert [tuple(o) for o in state["order"]] == run.order
    assert [m["event"] for m in _marks(run.out / "bag-1")][-2:] == ["start", "abort"]
    assert "safe command applied (motor 0)" in (run.out / "container.log").read_text()


@pytest.mark.ros
@pytest.mark.slow
def test_a_study_swaps_its_ves_as_nodes_and_marks_its_trials(study_run):
    """The resumed run (bag-2): each trial's start and end mark in the planned order, its VE
    node process, the dot's switch that the simulated operator follows."""
    run = study_run
    p = run.resumed
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert f"from trial {INTERRUPTED + 1}" in p.stdout
    marks = _marks(run.out / "bag-2")
    planned = run.order[INTERRUPTED:]
    assert [(m["event"], m["condition"], int(m["repetition"])) for m in marks] == [
        (event, c, r) for c, r in planned for event in ("start", "end")
    ]
    assert [int(m["index"]) for m in marks[::2]] == list(range(INTERRUPTED, len(run.order)))
    assert all(m["session"] == "P05" and m["study"] == "four" for m in marks)
    starts = [int(m["start_ns"]) for m in marks[::2]]
    ends = [int(m["end_ns"]) for m in marks[1::2]]
    assert all(e - s == 2_500_000_000 for s, e in zip(starts, ends, strict=True))
    assert all(s - e >= 500_000_000 for e, s in zip(ends, starts[1:], strict=False))  # pause
    # each trial's VE was its own node process, started and stopped
    for i, (condition, _) in enumerate(run.order):
        assert (run.out / f"ve-{i + 1:02d}-{condition.split('/')[0]}.log").is_file(), i
    log = (run.out / "container.log").read_text()
    # the dot changed at each trial's start, and the simulated operator followed from there
    for m in marks[::2]:
        at = int(m["start_ns"]) * 1e-9
        assert f"simulated operator follows the {m['axis']} dot from device time {at:.3f} s" in log
    assert "safe command applied (motor 0)" in log
    last = len(run.order)
    assert f"trial {last}/{last} {run.order[-1][0].replace('/', ' ')}" in p.stderr


@pytest.mark.ros
@pytest.mark.slow
def test_a_resumed_randomized_study_reports_mean_and_sd(study_run):
    """2 conditions × 2 repetitions in a seeded random order: after the resume every trial is
    done, over two bags, and the report has every condition's mean ± SD over its 2 (the aborted
    trial counted would make 3; its re-run missed, 1 and no SD)."""
    run = study_run
    state = json.loads((run.out / "progress.json").read_text())
    assert state["done"] == list(range(len(run.order))) and state["bags"] == ["bag-1", "bag-2"]
    metrics = json.loads((run.out / "metrics.json").read_text())
    for key in CONDITIONS:
        entry = metrics[key]
        assert entry["n"] == 2 and len(entry["repetitions"]) == 2, (key, entry["excluded"])
        assert entry["sd"]["rms_error_joint"] is not None and entry["rms_error_joint"] > 0.0
        trials = [r["trial"] for r in entry["repetitions"]]
        assert min(trials) < INTERRUPTED <= max(trials), (key, trials)  # one from each bag
    report = (run.out / "report.md").read_text()
    assert "## viscous/linear" in report and "## coulomb/pitch" in report and " ± " in report
    assert f"done {len(run.order)}, aborted 1" in report


@pytest.mark.slow  # a bam run each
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
