"""bam pitchmap: the overrides it applies (and refuses), the goals of a point, determinism of a
tiny map whatever the number of workers, the calibrated plant untouched, the command line."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_experiments.cli import main
from bam_experiments.pitch_goals import (
    ASSUMPTIONS,
    GRID,
    QUICK_GRID,
    TRIALS,
    apply_assumptions,
    calibrated_point,
    check_overrides,
    point_goals,
    run_pitch_map,
)
from bam_experiments.pitch_map_outputs import write_outputs
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
from bam_sim.params import default_sim_yaml, load_sim_params


def test_overrides_reach_the_pitch_trials_only(cfg) -> None:
    before = copy.deepcopy(cfg)
    out = apply_assumptions(
        cfg,
        {
            "pitch_inertia0_kgm2": 0.2,
            "dot_frequency_hz": 0.2,
            "dot_amplitude_rad": 0.3,
            "coulomb_level_scale": 2.0,
            "operator_stiffness_Npm": 800.0,
            "operator_delay_s": 0.08,
        },
    )
    assert cfg == before  # the calibrated config is not changed in place
    assert out.sim.plant.pitch_inertia0_kgm2 == 0.2
    assert out.controller.schedule_pitch_inertia0_kgm2 == 0.2  # the device's estimate follows
    assert out.sim.plant.yaw_inertia0_kgm2 == cfg.sim.plant.yaw_inertia0_kgm2
    assert (out.sim.operator.stiffness_Npm, out.sim.operator.reaction_delay_s) == (800.0, 0.08)
    for field in ("viscous", "coulomb"):
        dot = _trial_sim(out, field, "pitch").trajectory
        assert (dot.frequency_hz, dot.sweep_to_hz, dot.amplitude) == (0.2, 0.2, 0.3)
        assert (
            _trial_sim(out, field, "linear").trajectory
            == _trial_sim(cfg, field, "linear").trajectory
        )
    base = _trial_ve(cfg, "coulomb", "pitch").params
    scaled = _trial_ve(out, "coulomb", "pitch").params
    assert scaled.offset[1] == pytest.approx(2.0 * base.offset[1])
    assert scaled.amplitude[1] == pytest.approx(2.0 * base.amplitude[1])
    assert _trial_ve(out, "coulomb", "linear").params == _trial_ve(cfg, "coulomb", "linear").params
    assert apply_assumptions(cfg, {}) == cfg
    assert (
        calibrated_point(apply_assumptions(cfg, {"dot_frequency_hz": 0.25}))["dot_frequency_hz"]
        == 0.25
    )


def test_calibrated_point_is_config_sim_yaml(cfg) -> None:
    sim = load_sim_params()
    point = calibrated_point(cfg)
    assert point["pitch_inertia0_kgm2"] == sim.plant.pitch_inertia0_kgm2
    assert point["operator_stiffness_Npm"] == sim.operator.stiffness_Npm
    assert point["operator_delay_s"] == sim.operator.reaction_delay_s
    assert point["coulomb_level_scale"] == 1.0
    assert set(point) == set(ASSUMPTIONS)
    for p in GRID:  # every point of the map is a valid override
        check_overrides(dict(p.overrides))


@pytest.mark.parametrize(
    ("overrides", "says"),
    [
        ({"pitch_inertia": 0.2}, "unknown assumption 'pitch_inertia'"),
        ({"pitch_inertia0_kgm2": 0.0}, "out of range"),
        ({"dot_amplitude_rad": 0.8}, "[0.05, 0.6] rad"),
        ({"operator_delay_s": float("nan")}, "out of range"),
        ({"dot_frequency_hz": "fast"}, "expected a number"),
    ],
)
def test_refuses_unknown_or_out_of_range(cfg, overrides, says) -> None:
    with pytest.raises(ValueError) as exc:
        apply_assumptions(cfg, overrides)
    assert says in str(exc.value)


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(sorted(ASSUMPTIONS)),
    frac=st.floats(min_value=0.0, max_value=1.0),
    beyond=st.floats(min_value=1e-6, max_value=10.0),
    above=st.booleans(),
)
def test_range_check_accepts_inside_refuses_outside(
    name: str, frac: float, beyond: float, above: bool
) -> None:
    a = ASSUMPTIONS[name]
    span = a.high - a.low
    inside = min(a.high, a.low + frac * span)
    assert check_overrides({name: inside}) == {name: inside}
    outside = a.high + beyond * span if above else a.low - beyond * span
    with pytest.raises(ValueError, match=f"{name} = .* out of range"):
        check_overrides({name: outside})


def _trials(v_on: float, v_off: float, c_on: float, c_off: float, r2: float) -> dict:
    def m(itae: float, rms: float, r2_: float = 0.9, slope: float = 44.0) -> dict:
        return {"slope": slope, "r2": r2_, "rms": rms, "itae": itae}

    return {
        ("viscous", "off"): m(v_off, 4.0, 0.92, 33.94),
        ("viscous", "on"): m(v_on, 2.0, r2),
        ("coulomb", "off"): m(c_off, 3.93),
        ("coulomb", "on"): m(c_on, 1.9),
    }


def test_point_goals_like_bam_reproduce() -> None:
    g = point_goals(_trials(456.0, 2160.0, 1000.0, 1900.0, 0.975))
    assert g["values"]["viscous_itae_drop"] == pytest.approx(1 - 456 / 2160)
    assert g["met"]["viscous_itae_drop"]  # 79 % in whole percent
    assert not g["met"]["r2"] and not g["all_met"]
    assert g["values"]["coulomb_rms_drop"] == pytest.approx(1 - 1.9 / 3.93)
    assert g["met"]["coulomb_rms_drop"]  # 52 %
    assert not g["met"]["coulomb_itae_drop"]  # 47 % < 67 %
    assert g["shortfall_pp"] == pytest.approx(100 * (0.67 - (1 - 1000 / 1900)))
    assert g["off_within_tolerance"]["viscous off slope"]
    good = point_goals(_trials(400.0, 2160.0, 600.0, 1900.0, 0.99))
    assert good["all_met"] and good["shortfall_pp"] == 0.0


@pytest.mark.slow
def test_tiny_map_is_deterministic_and_leaves_the_plant(cfg, tmp_path: Path) -> None:
    before = copy.deepcopy(cfg)
    sim_yaml = Path(default_sim_yaml())
    text_before = sim_yaml.read_text(encoding="utf-8")
    a = run_pitch_map(cfg, QUICK_GRID, seed=1, duration_s=5.0, workers=1)
    b = run_pitch_map(cfg, QUICK_GRID, seed=1, duration_s=5.0, workers=2)
    assert a.trials == b.trials
    assert cfg == before
    assert load_config() == cfg  # config/sim.yaml still gives the calibrated simulation
    assert sim_yaml.read_text(encoding="utf-8") == text_before
    assert [set(t) for t in a.trials] == [set(TRIALS)] * 2
    assert a.trials[0] != a.trials[1]  # the override changed the trials
    paths = write_outputs(b, tmp_path)
    doc = json.loads(paths["json"].read_text())
    assert [p["label"] for p in doc["points"]] == [p.label for p in QUICK_GRID]
    assert doc["calibrated"] == calibrated_point(cfg)
    assert paths["png"].stat().st_size > 1000 and paths["slices_png"].stat().st_size > 1000
    assert "| calibrated |" in paths["md"].read_text()


def test_cli_refuses_bad_set(capsys, tmp_path: Path) -> None:
    rc = main(["pitchmap", "--out", str(tmp_path), "--set", "inertia=0.2"])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown assumption 'inertia'" in err and len(err.strip().splitlines()) == 1
    rc = main(["pitchmap", "--out", str(tmp_path), "--set", "operator_delay_s=1.0"])
    err = capsys.readouterr().err
    assert rc == 2 and "out of range" in err
