"""Issue #20: a session is analysed per condition. A VE swapped by hand, a ``ros2 bag record``
copy without bam metadata, a second publisher on /bam/command, what counts as lost, a study's
trials and conditions. Bags written from batch traces (sim_bag), as the graph publishes them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bag_rewrite import rewrite_bag

from bam_experiments.bag_analysis import analyze_bag
from bam_experiments.cli import main
from bam_experiments.protocols import _field_metrics
from bam_msgs_py.names import Topics

# The bags are written like the recorder writes them: rclpy serializes the messages.
pytestmark = pytest.mark.ros

AXIS = "pitch"
SETTLE = 1.0
VISCOUS = {"damping_ns_per_m": [0.0, 44.0, 0.0], "frame": "joint"}


def _trace(cfg, kind: str | None, seconds: float, seed: int, mode: str = "on"):
    from bam_control.interaction_controller import InteractionController
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve

    sim = _trial_sim(cfg, kind or "viscous", AXIS)
    ve = _trial_ve(cfg, kind, AXIS) if kind else None
    ctl = InteractionController(cfg.controller.with_changes(mode=mode))
    return run_closed_loop(sim, seconds, seed, ve=ve, controller=ctl)


@pytest.fixture(scope="module")
def swap(cfg, tmp_path_factory):
    """The issue's session, from the batch simulator: the viscous VE for 8 s, no VE for 2 s
    (its node stopped, the next one starting), the Coulomb VE for 8 s; control on throughout;
    no marks. Also the viscous part alone, a session of its own."""
    from bam_experiments.sim_bag import TracePart, write_trace_bag

    traces = {
        "viscous": _trace(cfg, "viscous", 8.0, 3),
        "none": _trace(cfg, None, 2.0, 4),
        "coulomb": _trace(cfg, "coulomb", 8.0, 5),
    }
    root = tmp_path_factory.mktemp("swap")
    parts = [
        TracePart(traces["viscous"], "on", ve_kind="viscous", ve_params=VISCOUS),
        TracePart(traces["none"], "on"),
        TracePart(traces["coulomb"], "on", ve_kind="coulomb", ve_params={"offset": [3.5] * 3}),
    ]
    write_trace_bag(parts, root / "swap")
    write_trace_bag([parts[0]], root / "viscous_only")
    return root, traces


def _field_segments(result):
    return [s for s in result["segments"] if s["ve"]["kind"] != "free"]


def test_a_ve_swap_is_two_segments_in_order(swap):
    """Goal of #20: viscous, then Coulomb, each with its own kind and metrics, the gap between
    its own free-motion segment; the viscous segment's B̂ is the viscous session's."""
    root, traces = swap
    result, _ = analyze_bag(root / "swap", settle_s=SETTLE)
    assert [s["ve"]["kind"] for s in result["segments"]] == ["viscous", "free", "coulomb"]
    assert [s["n_samples"] for s in result["segments"]] == [8000, 2000, 8000]
    viscous, coulomb = _field_segments(result)
    assert viscous["ve"]["kind_source"] == "/diagnostics (bam_ve_viscous status)"
    assert viscous["ve"]["parameters"] == VISCOUS
    assert coulomb["ve"]["parameters"] == {"offset": [3.5, 3.5, 3.5]}
    assert coulomb["starts"] == ["VE coulomb publishing (bam_ve_coulomb)"]
    assert result["ve"]["kind"] == "mixed"
    alone, _ = analyze_bag(root / "viscous_only", settle_s=SETTLE)
    (own,) = alone["segments"]
    b_swap, b_own = (s["metrics"]["damping_estimate"] for s in (viscous, own))
    assert abs(b_swap - b_own) <= 0.03 * b_own  # the goal; the samples are the same:
    assert b_swap == pytest.approx(b_own, rel=1e-12)
    batch, _ = _field_metrics(traces["viscous"], AXIS, SETTLE)
    assert b_own == pytest.approx(batch["damping_estimate"], rel=1e-9)
    # the Coulomb segment's metrics are the Coulomb trial's, not a mixture
    batch, _ = _field_metrics(traces["coulomb"], AXIS, SETTLE)
    assert coulomb["metrics"]["rms_error_joint"] == pytest.approx(batch["rms_error_joint"])
    # each segment its own audit; the gap planned, nothing lost
    for s in result["segments"]:
        assert s["passivity"]["verdict"] == "PASSIVE"
        assert any("whole session only" in n for n in s["passivity"]["notes"])
    ve = result["streams"][Topics.VE_WRENCH]
    assert ve["missing"] == 2000 and ve["planned"] == 2000 and result["complete"]


def test_the_same_bag_without_bam_metadata_as_sqlite3(swap, tmp_path):
    """As ``ros2 bag record`` could leave it: sqlite3, no bam metadata. The segments come from
    what the nodes published (VE statuses, the VE stream, parameter events, the controller's
    status): the same segments, kinds and metrics; and again without /parameter_events."""
    root, _ = swap
    ref, _ = analyze_bag(root / "swap", settle_s=SETTLE)
    copy = rewrite_bag(root / "swap", tmp_path / "sqlite")
    assert not (copy / "metadata.yaml").read_text().count("bam.")
    bare = rewrite_bag(
        root / "swap", tmp_path / "bare", drop=lambda topic, _s: topic == Topics.PARAMETER_EVENTS
    )
    for path in (copy, bare):
        result, _ = analyze_bag(path, settle_s=SETTLE)
        assert result["recording"] == {}
        assert [s["ve"]["kind"] for s in result["segments"]] == ["viscous", "free", "coulomb"]
        for a, b in zip(result["segments"], ref["segments"], strict=True):
            assert a["n_samples"] == b["n_samples"] and a["t_start_s"] == b["t_start_s"]
            assert a["metrics"] == b["metrics"]
        assert result["streams"][Topics.VE_WRENCH]["planned"] == 2000
    assert analyze_bag(copy, settle_s=SETTLE)[0]["segments"][0]["ve"]["parameters"] == VISCOUS


def test_json_gives_every_segment_its_ve_and_metrics(swap, tmp_path, capsys):
    root, _ = swap
    out = tmp_path / "r"
    assert main(["analyze", str(root / "swap"), "--json", "--out", str(out), "--settle", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for s in doc["segments"]:
        assert {"kind", "kind_source", "parameters", "axis", "axis_source"} <= set(s["ve"])
        assert "metrics" in s and "passivity" in s
    report = (out / "report.md").read_text()
    assert "| 0 | on | viscous |" in report and "| 2 | on | coulomb |" in report
    assert "Viscous field (44 N·s/m commanded), pitch axis" in report
    assert "Coulomb field, pitch axis" in report
    assert "planned (no publisher)" in report


def test_a_ve_parameter_change_and_a_controller_change_start_segments(cfg, tmp_path):
    """Without a swap: the VE's damping set from 44 to 30 N·s/m, then the controller's kp
    changed: three segments, each with the VE parameters in force."""
    from bam_experiments.sim_bag import TracePart, write_trace_bag

    tr = _trace(cfg, "viscous", 3.0, 1)
    weaker = {**VISCOUS, "damping_ns_per_m": [0.0, 30.0, 0.0]}
    parts = [
        TracePart(tr, "on", ve_kind="viscous", ve_params=VISCOUS),
        TracePart(tr, "on", ve_kind="viscous", ve_params=weaker),
        TracePart(tr, "on", ve_kind="viscous", ve_params=weaker, controller_changes={"kp": 4.0}),
    ]
    write_trace_bag(parts, tmp_path / "bag")
    result, _ = analyze_bag(tmp_path / "bag", settle_s=SETTLE)
    segs = result["segments"]
    assert [s["n_samples"] for s in segs] == [3000, 3000, 3000]
    assert segs[1]["starts"] == ["bam_ve_viscous parameters changed (damping_ns_per_m)"]
    assert segs[2]["starts"] == ["controller parameters changed (kp)"]
    assert [s["ve"]["parameters"]["damping_ns_per_m"][1] for s in segs] == [44.0, 30.0, 30.0]
    assert segs[2]["controller_changes"] == {"kp": 4.0}


# ------------------------------------------------------------------ foreign publishers


def test_a_second_commander_never_takes_the_stream_away(swap, tmp_path):
    """Issue #20 (3): another publisher on /bam/command, as ``ros2 topic pub`` would (empty
    JointStates stamped 0), one answering with stamps of no sample, and one copying the
    controller's stamps with other values: the controller's commands are kept, the rest is
    left out and said; the motor energy and audit are those of the bag without them."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_command
    from bam_session.bag_arrays import load_bag

    root, _ = swap
    src = root / "viscous_only"
    stamps = load_bag(src).streams[Topics.JOINT_STATES].stamp_ns
    add = []
    for k in range(200):  # ros2 topic pub /bam/command sensor_msgs/msg/JointState: 10 Hz
        add.append(
            (
                Topics.COMMAND,
                "sensor_msgs/msg/JointState",
                int(stamps[40 * k]) + 1,
                serialize_message(JointState()),
            )
        )
    cmd = JointState()
    for k in range(300):  # the right shape, stamped between the samples
        s = int(stamps[20 * k]) + 400_000
        add.append(
            (
                Topics.COMMAND,
                "sensor_msgs/msg/JointState",
                s + 300_000,
                serialize_message(fill_command(cmd, s, [0.0, 0.0, 0.0, 0.2])),
            )
        )
    for k in range(100):  # an impostor copying the controller's stamps, after it
        s = int(stamps[50 * k + 7])
        add.append(
            (
                Topics.COMMAND,
                "sensor_msgs/msg/JointState",
                s + 400_000,
                serialize_message(fill_command(cmd, s, [0.0, 0.0, 0.0, -0.2])),
            )
        )
    bag = rewrite_bag(src, tmp_path / "foreign", add=add)
    ref, _ = analyze_bag(src, settle_s=SETTLE)
    result, _ = analyze_bag(bag, settle_s=SETTLE)
    assert not any("no /bam/command" in n for n in result["notes"])
    assert result["segments"][0]["motor_energy"] == ref["segments"][0]["motor_energy"]
    assert result["passivity"]["motor"] == ref["passivity"]["motor"]
    (note,) = [n for n in result["notes"] if n.startswith("left out 600 /bam/command messages")]
    assert "200 of another shape" in note and "300 stamped like no sample of the driver" in note
    assert "100 second answers to a sample" in note and "controller's answers were kept" in note
    assert result["streams"][Topics.COMMAND]["missing"] == 0


def test_messages_of_the_wrong_shape_are_skipped_and_counted(swap, tmp_path):
    """A wrench with a foreign layout and a joint state with other names among the driver's:
    skipped and counted, never fatal; the analysis is the same."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    root, _ = swap
    src = root / "viscous_only"
    js = JointState()
    js.name = ["a", "b"]
    js.position = [1.0, 2.0]
    add = [
        (Topics.JOINT_STATES, "sensor_msgs/msg/JointState", 1_700_000_000_500_000_000 + k, b)
        for k, b in enumerate([serialize_message(js)] * 50)
    ]
    add.append(
        (
            Topics.WRENCH,
            "geometry_msgs/msg/WrenchStamped",
            1_700_000_001_000_000_000,
            b"\x00\x01\x00\x00garbage",
        )
    )
    bag = rewrite_bag(src, tmp_path / "shapes", add=add)
    ref, _ = analyze_bag(src, settle_s=SETTLE)
    result, _ = analyze_bag(bag, settle_s=SETTLE)
    assert result["segments"][0]["metrics"] == ref["segments"][0]["metrics"]
    notes = " ".join(result["notes"])
    assert "left out 50 /bam/joint_states messages: 50 of another shape" in notes
    assert "left out 1 /bam/wrench messages: 1 that could not be deserialized" in notes


# ------------------------------------------------------------------ what counts as lost


def test_each_missing_sample_has_its_cause(swap, tmp_path):
    """From a bag alone: cycles the driver skipped (no stream has them) are not a loss; joint
    states lost while their wrench samples are there are (INCOMPLETE, and where); commands the
    controller did not send are not answered; the swap's VE gap is planned."""
    from bam_session.bag_arrays import load_bag

    root, _ = swap
    src = root / "swap"
    stamps = load_bag(src).streams[Topics.JOINT_STATES].stamp_ns
    skipped = set(stamps[1000:1010].tolist()) | set(stamps[5000:5003].tolist())
    js_lost = set(stamps[3000:3004].tolist())
    unanswered = set(stamps[6000:6002].tolist())

    def drop(topic, stamp):
        return (
            (
                stamp in skipped
                and topic in (Topics.JOINT_STATES, Topics.WRENCH, Topics.VE_WRENCH, Topics.COMMAND)
            )
            or (topic == Topics.JOINT_STATES and stamp in js_lost)
            or (topic == Topics.COMMAND and stamp in unanswered)
        )

    skipped_bag = rewrite_bag(
        src, tmp_path / "skipped", drop=lambda t, s: drop(t, s) and s not in js_lost
    )
    result, _ = analyze_bag(skipped_bag, settle_s=SETTLE)
    st = result["streams"]
    assert result["complete"]
    assert st[Topics.JOINT_STATES]["driver_skipped"] == 13 and st[Topics.JOINT_STATES]["lost"] == 0
    assert st[Topics.COMMAND]["driver_skipped"] == 13 and st[Topics.COMMAND]["not_answered"] == 2
    assert st[Topics.VE_WRENCH]["driver_skipped"] == 13 and st[Topics.VE_WRENCH]["planned"] == 2000

    lossy = rewrite_bag(src, tmp_path / "lossy", drop=drop)
    result, _ = analyze_bag(
        lossy,
        settle_s=SETTLE,
    )
    st = result["streams"]
    assert not result["complete"]
    assert st[Topics.JOINT_STATES]["lost"] == 4 and st[Topics.JOINT_STATES]["driver_skipped"] == 13
    assert st[Topics.WRENCH]["lost"] == 0
    (gap,) = [g for g in st[Topics.JOINT_STATES]["largest_gaps"] if g["causes"].get("lost")]
    assert gap["at_s"] == pytest.approx((stamps[2999] - stamps[0]) * 1e-9)
    out = tmp_path / "report"
    assert main(["analyze", str(lossy), "--out", str(out), "--settle", "1"]) == 0
    text = (out / "report.md").read_text()
    assert "Streams: INCOMPLETE: 4 published samples are not in the bag." in text
    assert "4 lost in transport or recording" in text and "lost at 2.999 s (4)" in text


# ------------------------------------------------------------------ a study's bag


@pytest.fixture(scope="module")
def study(cfg, tmp_path_factory):
    """A study's bag: the viscous pitch condition, control off and on, two repetitions each,
    4 s per trial with a 1 s settle, 1 s between trials without marks; a fifth trial aborted
    after 2.5 s. With the traces of the trials."""
    from bam_experiments.sim_bag import TracePart, part_stamps, write_trace_bag
    from bam_msgs_py.study_marks import TrialMark

    plan = [("off", 0), ("on", 0), ("off", 1), ("on", 1), ("on", 2)]
    parts, trials = [], []
    for i, (control, rep) in enumerate(plan):
        if i:
            parts.append(
                TracePart(
                    _trace(cfg, "viscous", 1.0, 90 + i), "on", ve_kind="viscous", ve_params=VISCOUS
                )
            )
        tr = _trace(cfg, "viscous", 2.5 if i == 4 else 4.0, 10 * rep + (control == "on"), control)
        trials.append((len(parts), tr, control, rep))
        parts.append(TracePart(tr, control, ve_kind="viscous", ve_params=VISCOUS))
    spans = part_stamps(parts)
    marks = []
    for i, (k, _tr, control, rep) in enumerate(trials):
        base = dict(
            study="paper",
            session="S1",
            index=i,
            of=len(trials),
            condition=f"viscous/pitch/{control}",
            repetition=rep,
            axis=AXIS,
            control=control,
            ve_kind="viscous",
            settle_s=SETTLE,
            duration_s=4.0,
            start_ns=spans[k][0],
            ve_params=VISCOUS,
        )
        marks.append(TrialMark(event="start", **base))
        marks.append(TrialMark(event="abort" if i == 4 else "end", end_ns=spans[k][1], **base))
    path = tmp_path_factory.mktemp("study") / "bag"
    write_trace_bag(parts, path, marks=marks)
    return path, trials


def test_a_study_is_segmented_by_its_trials(study):
    path, trials = study
    result, _ = analyze_bag(path)  # each trial's own settle interval (the mark's)
    segs = result["segments"]
    assert len(segs) == 5
    assert result["segmentation"] == "study trials from the trial marks (5 trials)"
    assert any(
        "samples between or outside the trials are in no segment" in n for n in result["notes"]
    )
    for seg, (_k, tr, control, rep) in zip(segs, trials, strict=True):
        assert seg["trial"]["repetition"] == rep and seg["control"] == control
        assert seg["settle_s"] == SETTLE and seg["n_samples"] == tr.t.size
        batch, _ = _field_metrics(tr, AXIS, SETTLE)
        assert seg["metrics"]["damping_estimate"] == pytest.approx(
            batch["damping_estimate"], rel=1e-9
        )
    assert segs[4]["trial"]["aborted"] and "aborted: analysed as far as it ran" in segs[4]["notes"]


def test_a_study_gives_each_condition_its_mean_and_sd(study, tmp_path, capsys):
    path, trials = study
    result, _ = analyze_bag(path)
    (cond,) = result["conditions"]
    assert (cond["condition"], cond["ve_kind"], cond["axis"]) == ("viscous/pitch", "viscous", AXIS)
    for control in ("off", "on"):
        b = [
            _field_metrics(tr, AXIS, SETTLE)[0]["damping_estimate"]
            for i, (_k, tr, c, _r) in enumerate(trials)
            if c == control and i != 4
        ]
        cell = cond[control]["damping_estimate"]
        assert cell["n"] == 2
        assert cell["mean"] == pytest.approx(np.mean(b), rel=1e-9)
        assert cell["sd"] == pytest.approx(np.std(b, ddof=1), rel=1e-9)
    assert cond["on"]["excluded"] == [4] and cond["on"]["trials"] == [1, 3]
    out = tmp_path / "r"
    assert main(["analyze", str(path), "--json", "--out", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["conditions"] == result["conditions"]
    report = (out / "report.md").read_text()
    assert "## Conditions (mean ± SD over the repetitions)" in report
    off, on = (cond[c]["damping_estimate"] for c in ("off", "on"))
    row = (
        f"| viscous/pitch | viscous, pitch | damping (N·s/m) | {off['mean']:.2f} ± "
        f"{off['sd']:.2f} (n 2) | {on['mean']:.2f} ± {on['sd']:.2f} (n 2) |"
    )
    assert row in report
