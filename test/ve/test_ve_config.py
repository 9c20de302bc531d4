"""config/ve.yaml equals the params defaults; registry errors."""

from __future__ import annotations

import pytest

from bam_msgs_py.config import config_file
from bam_msgs_py.names import NodeNames
from bam_msgs_py.settings import SettingsError, load_yaml, to_dict
from bam_virtual_env.coulomb import NonlinearCoulomb
from bam_virtual_env.free import Free
from bam_virtual_env.registry import KINDS, PARAMS, load_ve_params, make_params, make_ve
from bam_virtual_env.viscous import ViscousField
from bam_virtual_env.wall import Wall


@pytest.mark.parametrize("kind", KINDS)
def test_config_file_equals_defaults(kind: str) -> None:
    from_file = load_ve_params(kind)
    assert from_file == to_dict(PARAMS[kind]())
    assert make_params(kind, from_file) == PARAMS[kind]()


def test_config_file_has_exactly_the_ve_sections() -> None:
    doc = load_yaml(config_file("ve.yaml"))
    assert set(doc) == {NodeNames.virtual_env(k) for k in KINDS}


def test_registry_builds_each_kind() -> None:
    assert isinstance(make_ve("viscous"), ViscousField)
    assert isinstance(make_ve("coulomb"), NonlinearCoulomb)
    assert isinstance(make_ve("wall"), Wall)
    assert isinstance(make_ve("free"), Free)
    for kind in KINDS:
        assert make_ve(kind).kind == kind


def test_registry_applies_overrides() -> None:
    ve = make_ve("viscous", {"damping_ns_per_m": [0.0, 44.0, 0.0]})
    assert ve.params.damping_ns_per_m == (0.0, 44.0, 0.0)  # type: ignore[attr-defined]


def test_unknown_kind() -> None:
    with pytest.raises(ValueError, match=r"unknown virtual environment kind 'spring'.*viscous"):
        make_ve("spring", {})


def test_unknown_key() -> None:
    with pytest.raises(SettingsError, match="unknown key 'damping'"):
        make_ve("viscous", {"damping": [1.0, 2.0, 3.0]})
    with pytest.raises(SettingsError, match="unknown key"):
        make_ve("free", {"anything": 1.0})


def test_bad_values() -> None:
    with pytest.raises(SettingsError, match="damping_ns_per_m"):
        make_ve("viscous", {"damping_ns_per_m": [1.0, -2.0, 3.0]})
    with pytest.raises(SettingsError, match="expected 3 values"):
        make_ve("viscous", {"damping_ns_per_m": [1.0, 2.0]})
    with pytest.raises(SettingsError, match="frame"):
        make_ve("viscous", {"frame": "sensor"})
    with pytest.raises(SettingsError, match="normal"):
        make_ve("wall", {"normal": [0.0, 0.0, 0.0]})
