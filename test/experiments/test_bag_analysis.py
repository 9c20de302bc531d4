"""Bag analysis equals the batch simulator's metrics; bags read back by an independent reader."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bam_experiments.bag_analysis import analyze_bag, write_report
from bam_experiments.cli import main
from bam_experiments.friction_trial import identify_bag
from bam_experiments.protocols import _field_metrics, _friction_metrics, _trial_sim
from bam_msgs_py.names import Topics, resolve

# The bags are written like the recorder writes them: rclpy serializes the messages.
pytestmark = pytest.mark.ros

AXIS, SETTLE = "pitch", 1.0  # as in conftest.py (the trial the bags hold)

FIELD_KEYS = (
    "damping_estimate",
    "damping_se",
    "damping_r2",
    "damping_intercept",
    "n_samples",
    "rms_error",
    "itae",
    "rms_error_joint",
    "itae_joint",
    "rms_velocity",
)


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
        batch["damping_estimate"], rel=1e-9
    )


def test_motor_energy_and_loop_timing(viscous_bag, viscous_traces):
    result, _ = analyze_bag(viscous_bag, settle_s=SETTLE)
    on = result["segments"][1]
    tr = viscous_traces["on"]
    km = 0.002125
    # the command of sample k is applied over the next period: work = Σ F_k (r_{k+1} − r_k)
    w = tr.actuator[:-1, 3] / km * np.diff(tr.q_meas[:, 2])
    assert on["motor_energy"]["net_J"] == pytest.approx(float(np.sum(w)), rel=1e-6, abs=1e-9)
    assert on["motor_energy"]["injected_J"] == pytest.approx(
        float(np.sum(np.clip(w, 0.0, None))), rel=1e-6, abs=1e-9
    )
    loop = result["loop_timing"]["bam_driver: loop"]
    assert loop["reports"] >= 8
    assert loop["last"]["period_p50_us"] == 1000.0 and loop["last"]["missed"] == 0.0
    assert "jitter_p99_us" in loop["worst"]


def test_report_files_and_cli_json(viscous_bag, tmp_path, capsys):
    out = tmp_path / "report"
    assert (
        main(["analyze", str(viscous_bag), "--out", str(out), "--json", "--settle", str(SETTLE)])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {
        "bag",
        "ve",
        "settle_s",
        "period_s",
        "samples",
        "duration_s",
        "segmentation",
        "segments",
        "loop_timing",
        "recording",
        "counts",
        "notes",
        "figures",
    }
    assert set(doc["ve"]) == {"kind", "kind_source", "parameters", "axis", "axis_source"}
    assert set(doc["segments"][0]) >= {
        "mode",
        "enabled",
        "t_start_s",
        "duration_s",
        "n_samples",
        "metrics",
        "motor_energy",
    }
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
            if first is None and channel.topic == resolve(Topics.JOINT_STATES):
                first = msg
    for topic in (Topics.JOINT_STATES, Topics.WRENCH, Topics.VE_WRENCH, Topics.COMMAND):
        assert counts[resolve(topic)] == n, topic
    assert counts[Topics.DIAGNOSTICS] >= 8
    assert list(first.name) == ["yaw", "pitch", "linear"]
    np.testing.assert_array_equal(first.position, viscous_traces["off"].q_meas[0])


def test_identify_from_a_bag_recovers_the_plant_friction(
    friction_bag, friction_trace, cfg, capsys, tmp_path
):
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
    assert {
        "fc",
        "fc_sd",
        "b",
        "b_sd",
        "alpha",
        "alpha_sd",
        "sigma2",
        "kc_bound",
        "cancelled_ratio",
        "n_samples",
        "mass_kg",
        "phi_rad",
    } <= set(doc)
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
    rows = ["t,r,force"] + [
        f"{t},{r},{f}"
        for t, r, f in zip(
            friction_trace.t, friction_trace.q_meas[:, 2], friction_trace.f_u[:, 0], strict=True
        )
    ]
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
    with (
        Reader(viscous_bag) as reader,
        Writer(copy, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer,
    ):
        conns = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
        }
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
    from bam_experiments.bag_analysis import analyze_session
    from bam_experiments.sim_bag import write_trace_bag
    from bam_session.session_data import load_session_data

    path = tmp_path / "bag"
    write_trace_bag(viscous_traces["on"], path, mode="on")
    data = load_session_data(path)
    data.diagnostics.append((int(data.stamp_ns[0]), {"bam_ve_coulomb: state": {"kind": "coulomb"}}))
    result, _ = analyze_session(data, SETTLE)
    assert result["ve"]["kind"] == "coulomb"
    assert result["ve"]["kind_source"] == "/diagnostics (bam_ve_coulomb status)"


# ------------------------------------------------------------------ passivity audit vs the plant

LAG = 7  # samples: the driver's velocity estimate, (velocity_window 15 − 1) / 2


class _PushAlongMotion:
    """A commander made to inject energy: the motor pushes Kc × the friction model (1) along the
    measured motion, plus the gravity hold (8); brakes off. Kc above the bound (6) (0.704)
    cancels more friction than is certainly there; Kc > 1 more than there is on average."""

    def __init__(self, cp, kc: float) -> None:
        self.cp, self.kc = cp, kc

    def step(self, dt, q, qd, f_u, f_ve):
        from types import SimpleNamespace

        from bam_control.friction import compensator, gravity_compensation

        p = self.cp
        force = gravity_compensation(float(q[1]), p.mass_kg, p.gravity_mps2) + compensator(
            float(qd[2]), p.fc_hat_n, p.b_hat_nspm, p.alpha_spm, self.kc
        )
        lim = 0.95 * p.motor_torque_limit_nm
        tau = min(lim, max(-lim, force * p.km_m))
        return SimpleNamespace(
            actuator=np.array([0.0, 0.0, 0.0, tau]),
            u=np.zeros(3),
            free=(False, False, False),
            motor_mode=True,
        )


@pytest.fixture(scope="module")
def audited_sessions(cfg, tmp_path_factory):
    """name → (trace, analysis result) of 8 s sessions recorded as bags: the paper's viscous
    trial (linear axis, control on, driver guard on) and a motor made to inject (guard off)."""
    from bam_control.interaction_controller import InteractionController
    from bam_driver.driver_params import DriverParams
    from bam_driver.passivity_guard import GuardParams
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve
    from bam_experiments.sim_bag import write_trace_bag

    no_guard = DriverParams(guard=GuardParams(enabled=False))
    free = _trial_sim(cfg, "friction", "linear")
    runs = {
        "viscous": lambda: run_closed_loop(
            _trial_sim(cfg, "viscous", "linear"),
            8.0,
            5,
            ve=_trial_ve(cfg, "viscous", "linear"),
            controller=InteractionController(cfg.controller.with_changes(mode="on")),
            energy_every=1,
        ),
        "push_kc1.5": lambda: run_closed_loop(
            free,
            8.0,
            5,
            controller=_PushAlongMotion(cfg.controller, 1.5),
            driver=no_guard,
            energy_every=1,
        ),
        "push_kc1.0": lambda: run_closed_loop(
            free,
            8.0,
            5,
            controller=_PushAlongMotion(cfg.controller, 1.0),
            driver=no_guard,
            energy_every=1,
        ),
    }
    out = {}
    for name, run in runs.items():
        trace = run()
        path = tmp_path_factory.mktemp("audit") / name
        write_trace_bag(trace, path, mode="on")
        out[name] = (trace, analyze_bag(path, settle_s=1.0)[0])
    return out


def _ledger(trace, row: int) -> dict[str, float]:
    from bam_experiments.closed_loop import Trace

    return dict(zip(Trace.ENERGY_COLUMNS, trace.energy[row].tolist(), strict=True))


@pytest.mark.parametrize("name", ["viscous", "push_kc1.5", "push_kc1.0"])
def test_audit_sums_match_the_plant_ledger(audited_sessions, name):
    """The bag's energy figures against the simulated plant's exact bookkeeping: the port's
    balance within the audit's own tolerance, the motor's work to a few mJ, the friction lower
    bound below the friction the plant dissipated."""
    trace, result = audited_sessions[name]
    a = result["passivity"]
    port, motor = a["port"], a["motor"]
    assert port["lag_samples"] == LAG and port["gravity"] == "held"  # φ = 0: no potential
    start, end = _ledger(trace, 0), _ledger(trace, trace.t.size - 1 - LAG)
    true_excess = -(end["hand"] - start["hand"]) + (end["kinetic"] - start["kinetic"])
    assert abs(port["excess_J"] - true_excess) <= port["tolerance_J"], (port, true_excess)
    assert port["hand_work_J"] == pytest.approx(
        end["hand"] - start["hand"], abs=port["tolerance_J"]
    )
    last = _ledger(trace, trace.t.size - 1)
    true_motor = (last["motor"] + last["gravity"]) - (start["motor"] + start["gravity"])
    assert motor["judged_net_J"] == pytest.approx(true_motor, rel=1e-3, abs=0.02)
    seg = result["segments"][0]["motor_energy"]  # the one segment: the whole session
    assert seg["net_J"] == pytest.approx(last["motor"] - start["motor"], rel=1e-3, abs=0.02)
    assert 0.0 < motor["friction_dissipated_low_J"] < -(last["friction"] - start["friction"])


def test_nominal_viscous_session_is_passive(audited_sessions):
    """The paper's trial: the motor compensates friction (positive net work) and still comes out
    PASSIVE, because its work stays below the friction dissipated."""
    _, result = audited_sessions["viscous"]
    a = result["passivity"]
    assert a["verdict"] == "PASSIVE" and a["passive"] is True and a["flags"] == []
    assert a["motor"]["judged_net_J"] > 1.0  # the old audit flagged this
    assert a["port"]["energy_to_user_J"] < -10.0
    assert any("no driver guard status" in n for n in a["notes"])


def test_motor_made_to_inject_is_flagged(audited_sessions):
    """Kc = 1.5 with the guard off: the user receives energy (the plant's hand work is negative)
    and the motor outworks the friction: FLAGGED at the port, EXCEEDED on the motor line. Kc =
    1.0: the port balance holds (the user still pushes through the brakes' residual drag) but
    the motor's work exceeds the friction certainly there: the motor line says so, the port's
    verdict stays the port's, and the session is not passive."""
    trace, result = audited_sessions["push_kc1.5"]
    a = result["passivity"]
    last = _ledger(trace, trace.t.size - 1)
    assert last["hand"] < 0.0 < last["motor"] + last["gravity"] + last["friction"]  # truly active
    assert a["verdict"] == "FLAGGED"
    assert a["port"]["passive"] is False and a["motor"]["passive"] is False
    assert any(f.startswith("the user got") for f in a["flags"])
    _, result = audited_sessions["push_kc1.0"]
    b = result["passivity"]
    assert b["verdict"] == "PASSIVE" and b["session_passive"] is False
    assert b["port"]["passive"] is True and b["motor"]["passive"] is False
    assert b["motor"]["judged_net_J"] > b["motor"]["friction_dissipated_low_J"] + 5.0


def test_report_has_the_verdict_and_motor_lines(audited_sessions, tmp_path):
    from bam_experiments.session_report import passivity_lines

    _, result = audited_sessions["viscous"]
    write_report(result, [], tmp_path)
    text = (tmp_path / "report.md").read_text()
    verdict, motor = passivity_lines(result)  # no guard status in a batch trace's bag
    assert verdict.startswith(
        "Passivity at the user's port: PASSIVE (energy delivered to the user "
    )
    assert motor.startswith("Motor: within the friction it cancels: net work ")
    assert " J of friction dissipated" in motor
    assert f"**{verdict}**" in text and motor in text
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["passivity"]["verdict"] == "PASSIVE"
    assert {"port", "motor", "tank", "flags", "notes", "passive", "session_passive"} <= set(
        doc["passivity"]
    )


# ------------------------------------------------------------------ one analysed window


@pytest.fixture(scope="module")
def demo_like_bag(cfg, tmp_path_factory):
    """The demo's session from the batch simulator: the linear viscous trial, control off for
    6 s, then on for 6 s, then 5 s disabled (all-zero commands), as the recorder would write it;
    with the traces."""
    from bam_control.interaction_controller import InteractionController
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve
    from bam_experiments.sim_bag import write_trace_bag

    sim, ve = _trial_sim(cfg, "viscous", "linear"), _trial_ve(cfg, "viscous", "linear")
    traces = {
        mode: run_closed_loop(
            sim,
            6.0,
            3,
            ve=ve,
            controller=InteractionController(cfg.controller.with_changes(mode=mode)),
        )
        for mode in ("off", "on")
    }
    path = tmp_path_factory.mktemp("demo_like") / "bag"
    parts = [(traces["off"], "off"), (traces["on"], "on"), (traces["on"], "on", False)]
    write_trace_bag(
        parts, path, parameters={"bam_ve_viscous": {"damping_ns_per_m": [0.0, 0.0, 44.0]}}
    )
    return path, traces


def test_demo_and_analyze_print_the_same_table(demo_like_bag, tmp_path, capsys):
    """Issue #19: one analysed window. ``bam demo``'s analysis of its bag and ``bam analyze`` on
    the same bag print the same table, line for line (to the printed digit)."""
    from bam_bringup.demo import analyse_bag
    from bam_experiments.session_report import metrics_table

    bag, traces = demo_like_bag
    result, lines, _ = analyse_bag(bag, tmp_path / "demo")
    table = metrics_table(result)
    assert len(table) == 9 and lines[: len(table)] == table
    assert main(["analyze", str(bag), "--out", str(tmp_path / "analyze")]) == 0
    printed = capsys.readouterr().out.splitlines()
    start = printed.index(table[0])
    assert printed[start : start + len(table)] == table
    # the window is every segment from the settle interval to its end: the batch trial's metrics
    rows = {ln.split(" | ")[1]: ln for ln in table if ln.startswith("| ")}
    for mode in ("off", "on"):
        batch, _ = _field_metrics(traces[mode], "linear", result["settle_s"])
        assert f" {batch['analysed_s']:.1f} | {batch['damping_estimate']:.2f} ± " in rows[mode]
        assert f" | {batch['itae_paper_length']:.0f} | " in rows[mode]
    assert "RMS error (N) | ITAE (N·s², on 34.8 s)" in table[2]
    assert rows["disabled"].endswith("| — |")  # all-zero commands: no paper number beside it


def test_segments_start_where_the_mode_took_effect(demo_like_bag):
    """The controller says from which sample its mode holds (``mode_since_ns``): a session is
    split there and each segment's window is measured from it, so neither a first sample the
    recorder missed nor a status published late moves the window."""
    from bam_experiments.bag_analysis import analyze_session
    from bam_session.session_data import load_session_data

    bag, _ = demo_like_bag
    data = load_session_data(bag)
    ref, _ = analyze_session(data)
    assert [s["control"] for s in ref["segments"]] == ["off", "on", "disabled"]
    assert [s["n_samples"] for s in ref["segments"]] == [6000, 6000, 6000]
    assert [s["t_start_s"] for s in ref["segments"]] == pytest.approx([0.0, 6.0, 12.0])

    late = load_session_data(bag)  # every status published 0.4 s after its sample
    late.diagnostics = [(st + 400_000_000, v) for st, v in late.diagnostics]
    missed = load_session_data(bag)  # the recorder missed the first 2 samples
    for name in ("stamp_ns", "q", "qd", "f_u", "f_ve", "command", "ve_present", "ve_held"):
        setattr(missed, name, getattr(missed, name)[2:])
    for data in (late, missed):
        result, _ = analyze_session(data)
        for seg, want in zip(result["segments"], ref["segments"], strict=True):
            assert seg["metrics"] == want["metrics"]
    assert "(mode_since_ns)" in ref["segmentation"]

    # without since stamps the statuses' header stamps split it: the late statuses move it
    for _, statuses in late.diagnostics:
        for v in statuses.values():
            v.pop("mode_since_ns", None)
    result, _ = analyze_session(late)
    assert result["segments"][1]["n_samples"] == 6000 and result["segments"][0]["n_samples"] == 6400
    assert result["segments"][0]["metrics"] != ref["segments"][0]["metrics"]


# ------------------------------------------------------------------ bam identify: friction trials


def test_identify_refuses_a_bag_that_is_not_a_friction_trial(demo_like_bag, capsys):
    """Issue #19: a viscous field with control toggling is not Table I's trial. bam identify
    refuses it in one line naming every reason (exit 2); --force fits it under a warning."""
    bag, _ = demo_like_bag
    assert main(["identify", str(bag)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("bam identify: error: ") and "is not a friction trial" in line
    for why in ("a VE force on /bam/ve/wrench", "the controller in mode on", "brakes commanded"):
        assert why in line, why
    assert main(["identify", str(bag), "--force", "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["fc"] > 0 and len(doc["friction_trial"]["problems"]) >= 3
    assert "WARNING: not a friction trial, fitted anyway (--force)" in captured.err


def test_identify_accepts_the_friction_trial_and_says_what_it_cannot_see(
    friction_trace, tmp_path, capsys
):
    """The Table I trial passes the check; a copy without its /bam/command stream still does,
    with a warning that the brakes and the motor were not seen."""
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    from bam_experiments.sim_bag import write_trace_bag

    path = tmp_path / "friction"
    write_trace_bag(friction_trace, path, mode="off")
    metrics, _ = identify_bag(path)
    assert metrics["friction_trial"] == {"problems": [], "unverified": []}
    store = get_typestore(Stores.ROS2_JAZZY)
    copy = tmp_path / "no_command"
    with (
        Reader(path) as reader,
        Writer(copy, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer,
    ):
        conns = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
            if c.topic != resolve(Topics.COMMAND)
        }
        for conn, ts, raw in reader.messages():
            if conn.id in conns:
                writer.write(conns[conn.id], ts, raw)
    assert main(["identify", str(copy), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["friction_trial"]["problems"] == []
    assert "warning: no /bam/command: brakes and motor not seen" in captured.err


def test_a_friction_trial_needs_a_range_of_speeds(friction_bag):
    """The carriage held nearly still (a tenth of the trial's speeds): too narrow a range."""
    from bam_experiments.friction_trial import friction_trial_check
    from bam_session.session_data import load_session_data

    data = load_session_data(friction_bag)
    assert friction_trial_check(data, 0.0, [0.05, 0.1, 0.2, 0.4, 0.8]).ok
    data.qd = data.qd * 0.1
    (why,) = friction_trial_check(data, 0.0, [0.05, 0.1, 0.2, 0.4, 0.8]).problems
    assert why.startswith("too narrow a range of speeds")
