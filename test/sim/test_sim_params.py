"""config/sim.yaml equals the dataclass defaults; unknown keys and bad values are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from bam_msgs_py.settings import SettingsError, build, to_dict
from bam_sim.brake import BrakeBank
from bam_sim.params import (
    BrakeParams,
    MotorParams,
    OperatorParams,
    PlantParams,
    SensorParams,
    SimParams,
    TrajectoryParams,
    default_sim_yaml,
    load_sim_params,
)

SIM_YAML = Path(__file__).resolve().parents[2] / "config" / "sim.yaml"


def test_default_path_is_the_repo_file() -> None:
    assert default_sim_yaml() == SIM_YAML


def test_config_file_equals_defaults() -> None:
    doc = yaml.safe_load(SIM_YAML.read_text())
    assert load_sim_params(SIM_YAML) == SimParams()
    # every key of the dataclasses is spelled out in the file (no default lives only in code)
    assert {k: doc[k] for k in ("plant", "operator", "trajectory")} == to_dict(SimParams())


def test_every_value_has_a_comment() -> None:
    for line in SIM_YAML.read_text().splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped.endswith(":"):
            continue
        assert "#" in stripped, f"uncommented value: {line!r}"


def test_unknown_key_is_an_error() -> None:
    with pytest.raises(SettingsError, match=r"plant\.brake\.tau"):
        load_sim_params({"plant": {"brake": {"tau": 0.02}}})
    with pytest.raises(SettingsError, match=r"operator\.stiffnes"):
        load_sim_params({"operator": {"stiffnes": 1.0}})
    with pytest.raises(SettingsError):
        build(PlantParams, {"mass": 1.0})


def test_other_top_level_sections_are_left_to_their_owners() -> None:
    params = load_sim_params({"experiments": {"anything": 1}, "plant": {"linear_mass_kg": 4.0}})
    assert params.plant.linear_mass_kg == 4.0


@pytest.mark.parametrize(
    "mapping",
    [
        {"plant": {"brake": {"time_constant_s": 0.05}}},  # outside the paper's 15-25 ms
        {"plant": {"brake": {"kb": [0.1, 0.1]}}},
        {"plant": {"linear_mass_kg": -1.0}},
        {"plant": {"coulomb_friction": [2.5, 0.8, 15.81]}},  # revolute friction < 2 N·m
        {"plant": {"q0": [0.0, 0.0, 2.0]}},
        {"plant": {"max_substep_s": 0.002}},
        {"plant": {"motor": {"torque_limit_nm": 0.0}}},
        {"plant": {"sensors": {"ft_force_range_N": [1.0, 1.0, -1.0]}}},
        {"operator": {"max_force_N": 0.0}},
        {"trajectory": {"axis": "roll"}},
        {"trajectory": {"frequency_hz": "fast"}},
    ],
)
def test_bad_values_are_refused(mapping: dict) -> None:
    with pytest.raises(SettingsError):
        load_sim_params(mapping)


def test_dataclasses_are_frozen_and_validate_directly() -> None:
    for cls in (
        BrakeParams,
        MotorParams,
        SensorParams,
        PlantParams,
        OperatorParams,
        TrajectoryParams,
    ):
        inst = cls()
        with pytest.raises(dataclasses.FrozenInstanceError):
            inst.__setattr__(dataclasses.fields(inst)[0].name, 1.0)
    with pytest.raises(ValueError):
        BrakeParams(saturation_torque_nm=float("nan"))


def test_brake_saturation_matches_200_N_at_1_m() -> None:
    b = BrakeParams(torque_scale=(1.0, 1.0, 1.0))
    # paper 2.1: 200 N maximum resistance at one metre, through the 1/120 cable drive: the nominal
    # brake (torque_scale 1) reaches 1.7 N·m (B15, 15 lb·in) at its rated current
    bank = BrakeBank(b)
    bank.set_current(b.rated_current_A, 0.0, 0.0)
    for _ in range(500):
        rated = bank.advance(0.001)[0]
    assert rated / b.kb[1] == pytest.approx(200.0, rel=0.05)
    assert rated / b.kb[2] == pytest.approx(200.0, rel=0.05)
