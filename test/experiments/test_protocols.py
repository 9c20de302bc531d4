"""Closed loop, protocols, determinism and the CLI (short runs: a few simulated seconds)."""

from __future__ import annotations

import json

import pytest

from bam_experiments.cli import main
from bam_experiments.protocols import load_config, run_trial


@pytest.mark.slow
def test_determinism(cfg):
    a = run_trial(cfg, "viscous", "pitch", "on", 1, duration_s=4.5).metrics
    b = run_trial(cfg, "viscous", "pitch", "on", 1, duration_s=4.5).metrics
    c = run_trial(cfg, "viscous", "pitch", "on", 2, duration_s=4.5).metrics
    assert a == b
    assert a["damping_estimate"] != c["damping_estimate"]


@pytest.mark.slow
def test_viscous_control_on_closer_to_44(cfg):
    off = run_trial(cfg, "viscous", "linear", "off", 0, duration_s=8.0).metrics
    on = run_trial(cfg, "viscous", "linear", "on", 0, duration_s=8.0).metrics
    assert abs(on["damping_estimate"] - 44.0) < abs(off["damping_estimate"] - 44.0)
    assert on["itae"] < off["itae"]


@pytest.mark.slow
def test_friction_identification_recovers_plant(cfg):
    m = run_trial(cfg, "friction", "linear", "off", 0, duration_s=15.0).metrics
    assert abs(m["fc"] - m["truth_fc"]) < 1.0  # N (truth includes the brake's residual drag)
    assert abs(m["b"] - m["truth_b"]) < 1.0
    on = run_trial(cfg, "friction", "linear", "on", 0, duration_s=15.0).metrics
    assert on["fc"] < 0.7 * m["fc"]


@pytest.mark.slow
def test_friction_identification_recovers_table_I_within_2_sd(cfg):
    """Protocol (a) (60 s, actuators off) through identify_friction recovers the plant's model
    (1) within 2 SD (autocorrelation-corrected SDs; truth = the (1) that best fits the plant's
    noise-free mean friction, drag included, at the trial's speeds), and α near Table I."""
    m = run_trial(cfg, "friction", "linear", "off", 0).metrics
    for k in ("fc", "b", "alpha"):
        assert abs(m[k] - m[f"truth_{k}_fit"]) < 2.0 * m[f"{k}_sd"], (k, m[k], m[f"{k}_sd"])
        assert m[f"{k}_sd"] > m[f"{k}_sd_iid"]
    assert m["truth_fc_fit"] == pytest.approx(m["truth_fc"], abs=0.2)
    assert m["alpha"] == pytest.approx(19.72, rel=0.15)  # not the hard sign's ≈ 450 s/m
    assert m["kc_bound"] > 0.6
    # σ²: sliding samples see the (fading-near-0) noise; the static dwell at reversals adds
    assert m["sigma2_moving"] == pytest.approx(m["truth_sigma2_fit"], rel=0.35)
    assert m["sigma2_moving"] < m["sigma2"] < 1.6 * m["truth_sigma2"]
    assert 0.0 < m["rest_fraction"] < 0.15


@pytest.mark.slow
def test_cli_json_keys(capsys):
    assert (
        main(
            [
                "experiment",
                "viscous",
                "--axis",
                "pitch",
                "--control",
                "off",
                "--duration",
                "4.5",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    for k in ("damping_estimate", "damping_se", "damping_r2", "rms_error", "itae"):
        assert isinstance(d[k], float)
    assert main(["experiment", "friction", "--duration", "8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in (
        "fc",
        "fc_sd",
        "b",
        "b_sd",
        "alpha",
        "alpha_sd",
        "sigma2",
        "kc_bound",
        "cancelled_ratio",
    ):
        assert k in d


@pytest.mark.parametrize(
    "text",
    [
        "plant: {bogus: 1}\n",
        "wrong_section: {}\n",
        "protocol: {viscous: {nope: 1}}\n",
        "controller: {kp: 3}\n",
        "ve: {viscous: {frame: moon}}\n",
    ],
)
def test_bad_sim_config_exit_2(tmp_path, capsys, text):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    assert main(["experiment", "viscous", "--duration", "4.5", "--sim-config", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_sim_config_override_applies(tmp_path, cfg):
    p = tmp_path / "ok.yaml"
    p.write_text("protocol: {settle_s: 1.0}\noperator: {tremor_std_N: 0.0}\n")
    c = load_config(p)
    assert c.protocol["settle_s"] == 1.0 and c.sim.operator.tremor_std_N == 0.0


def test_friction_pitch_is_an_error(capsys):
    assert main(["experiment", "friction", "--axis", "pitch"]) == 2
