"""The study file and its plan (bam_experiments.study): checks before anything moves, orders,
resume bookkeeping. The runner on the live graph is tested in test/bringup/test_study.py."""

from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import pytest

from bam_experiments.study import (
    Progress,
    StudyError,
    load_study,
    plan,
    williams_square,
)

REPO = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


FOUR = """
study: {name: four, repetitions: 3, order: ORDER, order_seed: 7}
conditions:
  - {protocol: viscous, axis: pitch, control: "off"}
  - {protocol: viscous, axis: pitch, control: "on"}
  - {protocol: coulomb, axis: linear, control: "off", duration_s: 10.0}
  - {protocol: coulomb, axis: linear, control: "on", duration_s: 10.0}
"""


def test_the_paper_study_is_reproduce_s_protocol() -> None:
    study = load_study(REPO / "config" / "studies" / "paper.yaml")
    keys = [t.condition.key for t in plan(study)]
    assert keys[:2] == ["friction/linear/off", "friction/linear/on"]
    assert set(keys) == {
        f"{e}/{a}/{c}"
        for e, a, c in itertools.product(("viscous", "coulomb"), ("pitch", "linear"), ("off", "on"))
    } | {"friction/linear/off", "friction/linear/on"}
    viscous = next(c for c in study.conditions if c.key == "viscous/pitch/on")
    assert viscous.ve_kind == "viscous" and viscous.ve_params["damping_ns_per_m"] == [
        0.0,
        44.0,
        0.0,
    ]
    assert viscous.duration_s == 37.8 and viscous.settle_s == 3.0
    assert viscous.trajectory["axis"] == "pitch" and viscous.trajectory["centre"] == [
        0.0,
        0.0,
        0.76,
    ]
    friction = next(c for c in study.conditions if c.key == "friction/linear/off")
    assert friction.ve_kind is None and friction.duration_s == 60.0
    assert study.lockstep and study.backend == "sim" and not study.waits_for_operator()


@pytest.mark.parametrize("order", ["as_written", "randomized", "alternate_control", "latin_square"])
def test_every_order_runs_each_condition_once_per_repetition_and_repeats_itself(
    tmp_path, order
) -> None:
    study = load_study(_write(tmp_path, FOUR.replace("ORDER", order)))
    trials = plan(study)
    assert len(trials) == 12 and [t.index for t in trials] == list(range(12))
    assert all(t.of == 12 for t in trials)
    assert Counter((t.condition.name, t.repetition) for t in trials) == Counter(
        (c.name, r) for c in study.conditions for r in range(3)
    )
    again = plan(load_study(_write(tmp_path, FOUR.replace("ORDER", order), "again.yaml")))
    assert [(t.condition.name, t.repetition) for t in again] == [
        (t.condition.name, t.repetition) for t in trials
    ]
    if order == "alternate_control":
        for r in range(3):
            controls = [t.condition.control for t in trials if t.repetition == r]
            assert controls == (["off", "on"] * 2 if r % 2 == 0 else ["on", "off"] * 2)
    if order == "randomized":
        other = load_study(
            _write(tmp_path, FOUR.replace("ORDER", order).replace("7", "8"), "o.yaml")
        )
        assert [t.condition.name for t in plan(other)] != [t.condition.name for t in trials]
    assert trials[0].label.startswith("trial 1/12 ")


def test_a_williams_square_is_latin_and_balanced() -> None:
    for n in (2, 3, 4, 6):
        sq = williams_square(n)
        assert all(sorted(row) == list(range(n)) for row in sq)
        assert all(sorted(col) == list(range(n)) for col in zip(*sq, strict=True))
        if n % 2 == 0:  # every ordered pair of neighbours exactly once
            pairs = Counter((a, b) for row in sq for a, b in itertools.pairwise(row))
            assert set(pairs.values()) == {1} and len(pairs) == n * (n - 1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("conditions: []", "conditions: expected a non-empty list"),
        ("study: {reps: 2}\nconditions: [{protocol: viscous}]", "unknown key 'reps'"),
        ("conditions: [{ve: {kind: lava}, duration_s: 10}]", "ve.kind: must be one of"),
        (
            "conditions: [{protocol: viscous, ve: {params: {damping_ns_per_m: [0, -1, 0]}}}]",
            "conditions[0].ve.params: damping_ns_per_m",
        ),
        ("conditions: [{ve: {kind: viscous}}]", "no duration_s"),
        ("conditions: [{protocol: viscous, controller: {kc: 0.99}}]", "passivity bound"),
        ("conditions: [{protocol: viscous, controller: {mode: 'on'}}]", "'mode' is the"),
        ("conditions: [{protocol: viscous, trajectory: {axis: roll}}]", "trajectory: axis"),
        ("conditions: [{protocol: viscous, duration_s: 2.0}]", "must exceed settle_s + 1 s"),
        ("conditions: [{protocol: viscous, duration_s: .nan}]", "duration_s: must be in"),
        ("conditions: [{protocol: friction, axis: pitch}]", "linear axis"),
        ("study: {order: backwards}\nconditions: [{protocol: viscous}]", "order: must be one of"),
        (
            "conditions: [{protocol: viscous}, {protocol: viscous}]",
            "the name 'viscous/linear/off' is used twice",
        ),
        ("graph: {backend: can, lockstep: true}\nconditions: [{protocol: viscous}]", "real time"),
        ("conditions: [{protocol: viscous}", "not YAML"),
    ],
)
def test_bad_study_files_are_one_line_errors(tmp_path, text, message) -> None:
    with pytest.raises(StudyError) as err:
        load_study(_write(tmp_path, text))
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)
    with pytest.raises(StudyError, match="cannot read"):
        load_study(tmp_path / "missing.yaml")


def test_progress_resumes_only_the_same_study_session_and_order(tmp_path) -> None:
    path = _write(tmp_path, FOUR.replace("ORDER", "randomized"))
    study = load_study(path, session="P01")
    trials = plan(study)
    prog = Progress.start(study, trials)
    prog.done += [0, 1, 2, 3]
    prog.bags.append("bag")
    prog.save(tmp_path)
    back = Progress.load(tmp_path, study, trials)
    assert back == prog and back.next_index() == 4
    with pytest.raises(StudyError, match="session 'P01', not 'P02'"):
        Progress.load(tmp_path, load_study(path, session="P02"), trials)
    path.write_text(FOUR.replace("ORDER", "as_written"), encoding="utf-8")
    with pytest.raises(StudyError, match="another study file"):
        Progress.load(tmp_path, load_study(path, session="P01"), trials)
    with pytest.raises(StudyError, match="nothing to resume"):
        Progress.load(tmp_path / "nowhere", study, trials)
    prog.done = list(range(12))
    assert prog.next_index() is None


def test_the_study_report_gives_each_axis_its_own_unit() -> None:
    """report.md: pitch RMS and ITAE in N·m, linear in N (the paper's units, issue #19), the
    mean ± SD of each condition with control off and on side by side."""
    from bam_experiments.study import Progress, load_study, plan
    from bam_experiments.study_results import study_report

    study = load_study(REPO / "config/studies/paper.yaml")
    trials = plan(study)
    progress = Progress.start(study, trials)
    metrics = {
        c.key: {
            "n": 2,
            "rms_error_joint": 2.0,
            "itae_paper_length": 600.0,
            "sd": {"rms_error_joint": 0.5},
        }
        for c in study.conditions
    }
    report = study_report(study, metrics, progress)
    pitch = report.split("## viscous/pitch")[1].split("##")[0]
    linear = report.split("## viscous/linear")[1].split("##")[0]
    assert "| RMS error (N·m) | 2.00 ± 0.50 | 2.00 ± 0.50 |" in pitch
    assert "ITAE (N·m·s², on the paper's 34.8 s)" in pitch
    assert "| RMS error (N) |" in linear and "N·m" not in linear


def test_progress_is_saved_atomically(tmp_path: Path) -> None:
    """progress.json is renamed into place: a reader never sees a half-written file."""
    from bam_experiments.study import Progress, load_study, plan

    study = load_study(REPO / "config/studies/paper.yaml")
    trials = plan(study)
    progress = Progress.start(study, trials)
    progress.done.append(0)
    progress.save(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == [Progress.FILE]
    assert Progress.load(tmp_path, study, trials).done == [0]
