"""ControllerParams: Table III / Table I defaults, config/controller.yaml, validation."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from bam_bringup.config_registry import CONTROLLER_FROM_DEVICE
from bam_control.params import ControllerParams, SettingsError
from bam_msgs_py.settings import load_yaml, ros_parameters

CONFIG = Path(__file__).resolve().parents[2] / "config" / "controller.yaml"


def test_paper_defaults() -> None:
    p = ControllerParams()
    paper = ControllerParams.paper()
    assert paper.kp == (1.0, 1.0, 1.0) and paper.ki == (5.0, 5.0, 10.0)
    assert paper.kis == (6.0, 6.0, 11.0) and paper.eta == (0.25, 0.75, 0.25)
    assert paper.release_rule == "paper" and paper.brake_gain_tau_s == (0.0, 0.0, 0.0)
    assert paper.inertia_ff_gain == 0.0 and paper.free_speed_mps == 100.0
    assert paper.inertia_band_gain == paper.brake_hysteresis_nm == (0.0, 0.0, 0.0)
    # ours differs from the paper's in the retuned PI gains, the linear brake observer and, on
    # the revolute brakes, the deceleration band, the free-mode gate and the hysteresis inverse,
    # and the static-friction assist on the linear axis; the pitch η and the open-loop fallback
    # on the revolute brakes (docs/CONTROLLER.md, "Open-loop fallback")
    differ = {f.name for f in dataclasses.fields(p) if getattr(p, f.name) != getattr(paper, f.name)}
    assert differ == {
        "kp",
        "ki",
        "kis",
        "eta",
        "brake_gain_tau_s",
        "free_speed_mps",
        "inertia_band_gain",
        "brake_hysteresis_nm",
        "fs_hat_n",
        "fallback_tau_s",
    }
    assert p.eta == (0.25, 0.76, 0.25) and p.fallback_tau_s == (9.06, 9.06, 0.0)
    assert (p.fc_hat_n, p.b_hat_nspm, p.alpha_spm, p.sigma2_n2, p.mass_kg) == (
        15.81,
        7.59,
        19.72,
        5.47,
        3.56,
    )
    assert p.delta == 3.0 and p.free_threshold == 0.0 and p.mode == "on"
    assert p.kc == 0.704 and round(p.kc_bound, 3) == p.kc
    assert p.kb_yaw == p.kb_pitch == 1.0 / 120.0
    assert (p.kb_linear_m, p.km_m, p.motor_torque_limit_nm) == (0.0085, 0.002125, 0.13)
    assert (p.ve_timeout_s, p.sensor_timeout_s, p.allow_kc_above_bound) == (0.05, 0.02, False)


def test_config_file_equals_dataclass_defaults() -> None:
    section = ros_parameters(load_yaml(CONFIG), "bam_controller")
    defaults = ControllerParams().to_ros_parameters()
    device = set(CONTROLLER_FROM_DEVICE)  # their one source is config/device.yaml
    assert set(section) == set(defaults) - device, "controller.yaml keys differ from the fields"
    for key, value in defaults.items():
        if key in device:
            continue
        assert section[key] == value, f"{key}: yaml {section[key]!r} != default {value!r}"
        assert type(section[key]) is type(value), f"{key}: yaml type differs (write 1.0, not 1)"
    assert ControllerParams.from_ros_params_file(CONFIG) == ControllerParams()
    assert ControllerParams.default_file() == ControllerParams()


def test_from_file_refuses_unknown_key(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("bam_controller:\n  ros__parameters:\n    kpp: [1.0, 1.0, 1.0]\n")
    with pytest.raises(SettingsError, match="unknown key 'kpp'"):
        ControllerParams.from_ros_params_file(f)
    f.write_text("bam_controller:\n  ros__parameters:\n    kp: [1.0, 1.0]\n")
    with pytest.raises(SettingsError, match="kp"):
        ControllerParams.from_ros_params_file(f)


@pytest.mark.parametrize(
    ("changes", "reason"),
    [  # the spec's generic check names the field (and element) and the bound it breaks
        ({"kc": 0.0}, r"kc: must be in \(0, 1\], got 0\.0"),
        ({"kc": 1.2, "allow_kc_above_bound": True}, r"kc: must be in \(0, 1\], got 1\.2"),
        ({"kc": 0.9}, "passivity bound"),
        ({"kp": (-1.0, 1.0, 1.0)}, r"kp\[0\]: must be in \[0, 100\], got -1\.0"),
        ({"ki": (5.0, -5.0, 10.0)}, r"ki\[1\]: must be in \[0, 1000\]"),
        ({"kis": (6.0, -6.0, 11.0)}, r"kis\[1\]: must be in \[0, 100000\]"),
        ({"eta": (0.25, 1.5, 0.25)}, r"eta\[1\]: must be in \[0, 1\], got 1\.5"),
        ({"eta": (-0.1, 0.75, 0.25)}, r"eta\[0\]: must be in \[0, 1\]"),
        ({"kis": (6.0, 6.0, 9.0)}, r"kis: linear Kis=9.0 < Kp·Ki=10.0"),
        ({"kp": (2.0, 1.0, 1.0)}, r"kis: yaw Kis=6.0 < Kp·Ki=10.0"),
        ({"delta": -1.0}, r"delta: must be in \[0, 10000\]"),
        ({"fc_hat_n": float("nan")}, "fc_hat_n: must be finite"),
        ({"kp": (1.0, float("inf"), 1.0)}, r"kp\[1\]: must be finite"),
        ({"fc_hat_n": 0.0}, r"fc_hat_n: must be in \(0, 500\]"),
        ({"alpha_spm": -1.0}, r"alpha_spm: must be in \(0, 1000\]"),
        ({"mass_kg": 0.0}, r"mass_kg: must be in \(0, 100\]"),
        ({"sigma2_n2": -1.0}, r"sigma2_n2: must be in \[0, 10000\]"),
        ({"b_hat_nspm": -1.0}, r"b_hat_nspm: must be in \[0, 500\]"),
        ({"km_m": 0.0}, r"km_m: must be in \(0, 1\]"),
        ({"kb_linear_m": -0.1}, r"kb_linear_m: must be in \(0, 1\]"),
        ({"motor_torque_limit_nm": 0.0}, r"motor_torque_limit_nm: must be in \(0, 10\]"),
        (
            {"brake_torque_limit_nm": (1.0, 0.0, 1.0)},
            r"brake_torque_limit_nm\[1\]: must be in \(0, 100\]",
        ),
        ({"free_threshold": -1.0}, r"free_threshold: must be in \[0, 1000000000\]"),
        ({"ve_timeout_s": 0.0}, r"ve_timeout_s: must be in \(0, 10\]"),
        ({"sensor_timeout_s": -1.0}, r"sensor_timeout_s: must be in \(0, 10\]"),
        ({"mode": "auto"}, r"mode: must be one of 'on', 'off', got 'auto'"),
        ({"kp": (1.0, 1.0)}, "kp: expected 3 values"),
        ({"release_release_n": 2.0}, "release_release_n: must be < release_engage_n"),
        ({"schedule_ratio_max": 0.1}, "schedule_ratio_max: must be >= schedule_ratio_min"),
    ],
)
def test_invalid_parameters_raise_with_reason(changes: dict, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        dataclasses.replace(ControllerParams.paper(), **changes)
    with pytest.raises(ValueError, match=reason):
        ControllerParams.paper().with_changes(
            **{k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()}
        )


def test_kc_above_bound_allowed_when_asked() -> None:
    p = ControllerParams(kc=0.9, allow_kc_above_bound=True)
    assert p.kc == 0.9
    # the bound follows the estimates: a better fit (smaller σ²) admits a larger Kc
    assert ControllerParams(kc=0.9, sigma2_n2=0.5).kc == 0.9
    assert ControllerParams(kc=1 - 2 * math.sqrt(5.47) / 15.81).kc > 0.704


def test_with_changes_returns_validated_copy_and_keeps_old() -> None:
    p = ControllerParams.paper()
    q = p.with_changes(kp=[0.5, 1.0, 1.0], delta=2)
    assert q.kp == (0.5, 1.0, 1.0) and q.delta == 2.0 and isinstance(q.delta, float)
    assert p.kp == (1.0, 1.0, 1.0)
    with pytest.raises(SettingsError, match="unknown key"):
        p.with_changes(nope=1.0)
    with pytest.raises(SettingsError, match="expected a number"):
        p.with_changes(delta="three")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.kc = 0.5  # type: ignore[misc]
