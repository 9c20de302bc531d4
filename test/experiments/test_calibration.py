"""bam calibrate: residuals, the parameter mapping, writing sim.yaml, a short fit (control off
only, deterministic)."""

from __future__ import annotations

import shutil
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

from bam_experiments import calibration as cal
from bam_experiments.paper import ANALYSED_S, COULOMB_RMS, ITAE, OFF_TARGETS, analysed_seconds
from bam_experiments.protocols import load_config

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)

SIM_YAML = Path(__file__).resolve().parents[2] / "config" / "sim.yaml"


def test_the_paper_implies_34_8_s_of_analysed_data() -> None:
    assert analysed_seconds() == pytest.approx(34.8, abs=0.05)
    assert ANALYSED_S == 34.8
    # both Coulomb trials give the same length (that is what makes the estimate credible)
    lengths = [
        (2 * ITAE[("coulomb", a, "off")] / (0.7979 * COULOMB_RMS[(a, "off")])) ** 0.5
        for a in ("pitch", "linear")
    ]
    assert lengths[0] == pytest.approx(lengths[1], rel=0.01)


def test_residual_is_in_units_of_the_tolerance() -> None:
    assert cal.residual("slope", 37.3, 33.94) == pytest.approx((37.3 - 33.94) / 3.394)
    assert cal.residual("r2", 0.87, 0.92) == pytest.approx(-1.0)
    assert abs(cal.residual("itae", 2160 * 1.2, 2160)) < 1.0  # ITAE ±25 %
    assert abs(cal.residual("rms", 3.93 * 1.11, 3.93)) > 1.0  # RMS ±10 %


def test_itae_is_fitted_on_the_papers_trial_length() -> None:
    """The targets are the paper's numbers as printed; ours is the trial's ITAE on the paper's
    trial length, so a calibration on shorter trials compares like with like."""
    from bam_experiments.analysis import field_metrics

    assert cal.METRIC_KEYS["itae"] == "itae_paper_length"
    t = np.arange(1, 17401) * 0.001  # a 17.4 s trial: settle 0, T = 17.399 s
    q = np.tile([0.0, 0.0, 0.75], (t.size, 1))
    qd = np.tile([0.0, 0.0, 0.3], (t.size, 1)) * np.sign(np.sin(t))[:, None]
    f_u = np.zeros((t.size, 3))
    f_ve = np.zeros((t.size, 3))
    f_ve[:, 0] = -2.0  # a constant error of 2 N along r (e_r = base x at θ = φ = 0)
    m, _ = field_metrics(t, q, qd, f_u, f_ve, "linear", 0.0)
    assert m["itae_joint"] == pytest.approx(2.0 * m["analysed_s"] ** 2 / 2)
    assert m["itae_paper_length"] == pytest.approx(2.0 * ANALYSED_S**2 / 2)


def test_values_map_onto_the_plant_and_back() -> None:
    cfg = load_config()
    values = {
        "torque_scale_revolute": 0.7,
        "torque_scale_linear": 0.3,
        "pitch_balance_moment_kgm": 0.05,
        "pitch_balance_stiffness_Nmprad": 1.5,
        "revolute_coulomb_nm": 1.2,
        "linear_static_friction_ratio": 0.4,
    }
    plant = cal.with_values(cfg, values).sim.plant
    assert plant.brake.torque_scale == (0.7, 0.7, 0.3)
    assert plant.coulomb_friction == (1.2, 1.2, cfg.sim.plant.coulomb_friction[2])
    assert plant.linear_static_friction_ratio == 0.4
    assert cal.current_values(plant) == values
    assert {p.name for p in cal.PARAMETERS} == set(values)
    # only the fitted fields change
    assert plant.friction_alpha_spm == cfg.sim.plant.friction_alpha_spm
    assert plant.brake.hysteresis_A == cfg.sim.plant.brake.hysteresis_A


def test_write_sim_yaml_changes_the_values_and_their_source_only(tmp_path: Path) -> None:
    path = tmp_path / "sim.yaml"
    shutil.copy(SIM_YAML, path)
    cfg = load_config()
    values = {
        **cal.current_values(cfg.sim.plant),
        "torque_scale_linear": 0.123456,
        "revolute_coulomb_nm": 1.5,
    }
    res = cal.CalibrationResult(values, values, {}, {}, {}, seed=4, duration_s=37.8)
    cal.write_sim_yaml(res, path, cfg.sim.plant)
    before, after = SIM_YAML.read_text().splitlines(), path.read_text().splitlines()
    assert len(before) == len(after)
    changed = [b for a, b in zip(before, after, strict=True) if a != b]
    assert all(
        "fitted to the control-off trials (bam calibrate, seed 4)" in line for line in changed
    )
    doc = yaml.safe_load(path.read_text())
    assert doc["plant"]["brake"]["torque_scale"][2] == 0.123  # 3 significant digits
    assert doc["plant"]["coulomb_friction"][:2] == [1.5, 1.5]


@pytest.mark.slow
def test_evaluation_does_not_depend_on_the_number_of_workers() -> None:
    cfg = load_config()
    values = cal.current_values(cfg.sim.plant)
    trials = [("viscous", "pitch"), ("coulomb", "linear")]
    with ProcessPoolExecutor(1) as one, ProcessPoolExecutor(2) as two:
        a = cal.evaluate([values, {**values, "torque_scale_linear": 0.2}], trials, 3, 5.0, one, cfg)
        b = cal.evaluate([values, {**values, "torque_scale_linear": 0.2}], trials, 3, 5.0, two, cfg)
    assert a == b
    assert a[0][("coulomb", "linear")] != a[1][("coulomb", "linear")]  # the parameter acts
    assert a[0][("viscous", "pitch")] == a[1][("viscous", "pitch")]  # ... on its axis only


@pytest.mark.slow
def test_a_short_fit_runs_control_off_only_and_never_gets_worse(monkeypatch) -> None:
    from concurrent.futures import ThreadPoolExecutor

    import bam_experiments.executors as executors
    import bam_experiments.protocols as protocols

    controls = []
    real = protocols.run_trial

    def spy(cfg, experiment, axis, control, *args, **kw):
        controls.append(control)
        return real(cfg, experiment, axis, control, *args, **kw)

    monkeypatch.setattr(protocols, "run_trial", spy)
    # in-process, so the spy sees every trial: a thread pool stands in for the processes
    monkeypatch.setattr(executors, "ProcessPoolExecutor", ThreadPoolExecutor)
    res = cal.calibrate(seed=0, duration_s=6.0, workers=2, max_nfev=1)
    assert controls and set(controls) == {"off"}  # nothing is fitted on control-on data
    for p in cal.PARAMETERS:
        assert p.lo <= res.values[p.name] <= p.hi
    assert len(res.rows()) == 11 and res.evaluations > 2
    assert set(res.before) == set(OFF_TARGETS)
    cost = [
        sum(cal.residual(r["metric"], r[k], r["paper"]) ** 2 for r in res.rows())
        for k in ("before", "after")
    ]
    assert cost[1] <= cost[0] + 1e-9
