"""The device description (config/device.yaml, bam_msgs_py.device): one file, every key of
DeviceDescription and no other, each value checked; the controller's defaults are its values."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from bam_control.params import ControllerParams
from bam_msgs_py.config import config_dir, config_file
from bam_msgs_py.device import DEVICE_FILE, DeviceDescription, device_description, load_device
from bam_msgs_py.settings import SettingsError, load_yaml

SHIPPED = config_file(DEVICE_FILE)


def _copy(tmp_path: Path, old: str, new: str) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / DEVICE_FILE
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_the_shipped_file_is_every_field_once() -> None:
    doc = load_yaml(SHIPPED)
    assert list(doc) == [f.name for f in dataclasses.fields(DeviceDescription)]
    d = device_description()
    assert d == load_device(config_dir() / DEVICE_FILE)
    assert d.brake_torque_limit_nm == tuple(doc["brake_torque_limit_nm"])
    assert d.kb_yaw == 1.0 / 120.0  # written with repr precision: the gearing 120:1 exactly


def test_controller_and_driver_defaults_are_the_device_description() -> None:
    d, c = device_description(), ControllerParams()
    assert (c.fc_hat_n, c.b_hat_nspm, c.alpha_spm, c.sigma2_n2) == (
        d.fc_hat_n,
        d.b_hat_nspm,
        d.alpha_spm,
        d.sigma2_n2,
    )
    assert (c.mass_kg, c.schedule_mass_kg) == (d.linear_mass_kg, d.moving_mass_kg)
    assert (c.kb_yaw, c.kb_pitch, c.kb_linear_m, c.km_m) == (
        d.kb_yaw,
        d.kb_pitch,
        d.kb_linear_m,
        d.km_m,
    )
    assert c.motor_torque_limit_nm == d.motor_torque_limit_nm
    assert c.brake_torque_limit_nm == d.brake_torque_limit_nm


def test_ints_become_floats_and_lists_tuples(tmp_path: Path) -> None:
    path = _copy(
        tmp_path, "brake_torque_limit_nm: [1.69, 1.69, 1.69]", "brake_torque_limit_nm: [2, 2, 2]"
    )
    d = load_device(path)
    assert d.brake_torque_limit_nm == (2.0, 2.0, 2.0)
    assert all(type(v) is float for v in d.brake_torque_limit_nm)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("fc_hat_n: 15.81", "fc_hat_n: 0.0", "fc_hat_n: must be > 0"),
        ("sigma2_n2: 5.47", "sigma2_n2: -1.0", "sigma2_n2: must be >= 0"),
        ("km_m: 0.002125", "km_m: .inf", "km_m: must be > 0 and finite"),
        ("alpha_spm: 19.72", "alpha_spm: fast", "alpha_spm: must be a number"),
        ("[1.69, 1.69, 1.69]", "[1.69, 1.69]", "brake_torque_limit_nm: must be 3 torques"),
        ("[1.69, 1.69, 1.69]", "[1.69, 0.0, 1.69]", "brake_torque_limit_nm[1]: must be > 0"),
        ("b_hat_nspm:", "b_hat:", "unknown key(s) b_hat; missing key(s) b_hat_nspm"),
    ],
)
def test_a_refused_value_names_the_file_and_the_key(
    tmp_path: Path, old: str, new: str, needle: str
) -> None:
    path = _copy(tmp_path, old, new)
    with pytest.raises(SettingsError) as err:
        load_device(path)
    assert str(err.value).startswith(f"{path}: ") and needle in str(err.value)


def test_zero_viscosity_and_variance_are_allowed(tmp_path: Path) -> None:
    path = _copy(tmp_path, "b_hat_nspm: 7.59", "b_hat_nspm: 0.0")
    assert load_device(path).b_hat_nspm == 0.0
