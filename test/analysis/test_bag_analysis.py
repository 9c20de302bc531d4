"""Bag analysis equals the batch simulator's metrics; bags read back by an independent reader."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid

from bam_experiments.bag_analysis import analyze_bag, identify_bag, write_report
from bam_experiments.cli import main
from bam_experiments.protocols import _field_metrics, _friction_metrics, _trial_sim
from bam_msgs_py.names import Topics

AXIS, SETTLE = "pitch", 1.0  # as in conftest.py (the trial the bags hold)

FIELD_KEYS = ("damping_estimate", "damping_se", "damping_r2", "damping_intercept", "n_samples",
              "rms_error", "itae", "rms_error_joint", "itae_joint", "rms_velocity")


def test_metrics_equal_the_batch_simulator(viscous_bag, viscous_traces):
    result, _ = analyze_bag(viscous_bag, settle_s=SETTLE)
    assert result["ve"]["kind"] == "viscous" and result["ve"]["axis"] == AXIS
    segs = result["segments"]
    assert [s["mode"] for s in segs] == ["off", "on"]
    for seg, mode in zip(segs, ("off", "on"), strict=True):
        trace = viscous_traces[mode]
        assert seg["n_samples"] == trace.t.size
        batch, _ = _field_metrics(trace, AXIS, SETTLE)
        for key in FIELD_KEYS:
            assert seg["metrics"][key] == pytest.approx(batch[key], rel=1e-9, abs=1e-12), key
        assert seg["metrics"]["joint_unit"] == batch["joint_unit"]
        assert seg["metrics"]["free_fraction"] is None  # the bag has no free-mode flags


def test_detection_without_parameters(viscous_traces, tmp_path):
    """No bam.parameters: the kind from f_ve's linearity, the axis from its direction; no
    controller state: one segment."""
    from bam_experiments.sim_bag import write_trace_bag

    path = tmp_path / "bag"
    write_trace_bag(viscous_traces["on"], path, mode=None)
    result, _ = analyze_bag(path, settle_s=SETTLE)
    assert result["ve"]["kind"] == "viscous"
    assert "linear in velocity" in result["ve"]["kind_source"]
    assert result["ve"]["axis"] == AXIS
    assert len(result["segments"]) == 1 and result["segments"][0]["mode"] is None
    batch, _ = _field_metrics(viscous_traces["on"], AXIS, SETTLE)
    assert result["segments"][0]["metrics"]["damping_estimate"] == pytest.approx(
        batch["damping_estimate"], rel=1e-9)


def test_motor_energy_and_loop_timing(viscous_bag, viscous_traces):
    result, _ = analyze_bag(viscous_bag, settle_s=SETTLE)
    on = result["segments"][1]
    tr = viscous_traces["on"]
    km = 0.002125
    p = tr.actuator[:, 3] / km * tr.qd_meas[:, 2]
    assert on["motor_energy"]["net_J"] == pytest.approx(trapezoid(p, tr.t), rel=1e-6,
                                                        abs=1e-9)
    loop = result["loop_timing"]["bam_driver: loop"]
    assert loop["reports"] >= 8
    assert loop["last"]["period_p50_us"] == 1000.0 and loop["last"]["missed"] == 0.0
    assert "jitter_p99_us" in loop["worst"]


def test_report_files_and_cli_json(viscous_bag, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", str(viscous_bag), "--out", str(out), "--json",
                 "--settle", str(SETTLE)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"bag", "ve", "settle_s", "period_s", "samples", "duration_s",
                        "segmentation", "segments", "loop_timing", "recording", "counts",
                        "notes", "figures"}
    assert set(doc["ve"]) == {"kind", "kind_source", "parameters", "axis", "axis_source"}
    assert set(doc["segments"][0]) >= {"mode", "enabled", "t_start_s", "duration_s",
                                       "n_samples", "metrics", "motor_energy"}
    assert doc["figures"] == ["fig4_force_velocity.png", "fig5_force_tracking.png"]
    for name in ("report.md", "metrics.json", *doc["figures"]):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "metrics.json").read_text()) == doc
    assert "| 1 | on |" in (out / "report.md").read_text()


def test_independent_reader_counts(viscous_bag, viscous_traces):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    n = sum(tr.t.size for tr in viscous_traces.values())
    counts: dict[str, int] = {}
    first = None
    with open(viscous_bag / "viscous.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if first is None and channel.topic == Topics.JOINT_STATES:
                first = msg
    for topic in (Topics.JOINT_STATES, Topics.WRENCH, Topics.VE_WRENCH, Topics.COMMAND):
        assert counts[topic] == n, topic
    assert counts[Topics.DIAGNOSTICS] >= 8
    assert list(first.name) == ["yaw", "pitch", "linear"]
    np.testing.assert_array_equal(first.position, viscous_traces["off"].q_meas[0])


def test_identify_from_a_bag_recovers_the_plant_friction(friction_bag, friction_trace, cfg,
                                                          capsys, tmp_path):
    metrics, _ = identify_bag(friction_bag)
    sim = _trial_sim(cfg, "friction", "linear")
    batch, _ = _friction_metrics(cfg, sim, friction_trace, 0.0)
    for key in ("fc", "b", "alpha", "sigma2", "kc_bound", "fc_sd", "n_samples"):
        assert metrics[key] == pytest.approx(batch[key], rel=1e-6), key
    # roughly the plant's friction (Coulomb + brake drag, viscous B)
    assert metrics["fc"] == pytest.approx(batch["truth_fc"], rel=0.25)
    assert abs(metrics["b"] - batch["truth_b"]) < 4.0
    assert main(["identify", str(friction_bag), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"fc", "fc_sd", "b", "b_sd", "alpha", "alpha_sd", "sigma2", "kc_bound",
            "cancelled_ratio", "n_samples", "mass_kg", "phi_rad"} <= set(doc)
    assert main(["identify", str(friction_bag), "--out", str(tmp_path / "fig")]) == 0
    text = capsys.readouterr().out
    assert "MODEL PARAMETER ESTIMATES" in text and "Kc bound" in text
    assert (tmp_path / "fig" / "fig2_friction.png").stat().st_size > 0


def test_analyze_a_friction_session(friction_bag):
    result, _ = analyze_bag(friction_bag, settle_s=1.0)
    assert result["ve"]["kind"] == "free" and result["ve"]["axis"] == "linear"
    m = result["segments"][0]["metrics"]
    assert m["fc"] > 0 and len(m["residual_pos"]) == len(m["residual_edges"]) - 1
    assert all(x is None or math.isfinite(x) for x in m["residual_pos"])


def test_identify_csv_still_works(tmp_path, capsys, friction_trace):
    p = tmp_path / "rec.csv"
    rows = ["t,r,force"] + [f"{t},{r},{f}" for t, r, f in zip(
        friction_trace.t, friction_trace.q_meas[:, 2], friction_trace.f_u[:, 0], strict=True)]
    p.write_text("\n".join(rows) + "\n")
    assert main(["identify", str(p), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fc"] > 0


def test_write_report_without_figures(viscous_bag, tmp_path):
    result, _ = analyze_bag(viscous_bag, settle_s=SETTLE)
    paths = write_report(result, [], tmp_path / "r")
    assert [p.name for p in paths] == ["report.md", "metrics.json"]


def test_sqlite3_copy_and_mcap_file_path_give_the_same_metrics(viscous_bag, tmp_path):
    """A ros2-bag-record-style sqlite3 bag without bam metadata, and the .mcap file itself."""
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    copy = tmp_path / "sqlite"
    with Reader(viscous_bag) as reader, Writer(copy, version=8,
                                                storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections}
        for conn, ts, raw in reader.messages():
            writer.write(conns[conn.id], ts, raw)
    ref, _ = analyze_bag(viscous_bag, settle_s=SETTLE)
    for path in (copy, viscous_bag / "viscous.mcap"):
        result, _ = analyze_bag(path, settle_s=SETTLE)
        assert [s["mode"] for s in result["segments"]] == ["off", "on"]
        for a, b in zip(result["segments"], ref["segments"], strict=True):
            assert a["metrics"]["damping_estimate"] == b["metrics"]["damping_estimate"]
            assert a["metrics"]["itae"] == b["metrics"]["itae"]
    assert analyze_bag(copy, settle_s=SETTLE)[0]["ve"]["axis"] == AXIS


def test_kind_from_the_ve_node_status(viscous_traces, tmp_path):
    from bam_experiments.bag_analysis import analyze_session, load_session_data
    from bam_experiments.sim_bag import write_trace_bag

    path = tmp_path / "bag"
    write_trace_bag(viscous_traces["on"], path, mode="on")
    data = load_session_data(path)
    data.diagnostics.append((int(data.stamp_ns[0]), {"bam_ve_coulomb: state": {"kind": "coulomb"}}))
    result, _ = analyze_session(data, SETTLE)
    assert result["ve"]["kind"] == "coulomb"
    assert result["ve"]["kind_source"] == "/diagnostics (VE node status)"
