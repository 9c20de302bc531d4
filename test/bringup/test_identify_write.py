"""``bam identify --write``: the identified Table I estimates go into the device description,
its comments and every other line kept; a refused file is left as it was."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bam_control.friction import friction_model
from bam_experiments.commands.identify import run, table1_values, write_device
from bam_msgs_py.config import config_file
from bam_msgs_py.device import load_device
from bam_msgs_py.settings import SettingsError

KEYS = ("fc_hat_n", "b_hat_nspm", "alpha_spm", "sigma2_n2")


@pytest.fixture
def device_copy(tmp_path: Path) -> Path:
    path = tmp_path / "device.yaml"
    shutil.copyfile(config_file("device.yaml"), path)
    return path


def _changed_lines(before: str, after: str) -> list[tuple[str, str]]:
    old, new = before.splitlines(), after.splitlines()
    assert len(old) == len(new)
    return [(a, b) for a, b in zip(old, new, strict=True) if a != b]


def test_write_changes_the_four_values_and_nothing_else(device_copy: Path) -> None:
    before = device_copy.read_text(encoding="utf-8")
    fit = SimpleNamespace(fc=12.3456, b=8.04321, alpha=21.98765, sigma2=4.44444)
    assert write_device(device_copy, fit) == {
        "fc_hat_n": 12.35,
        "b_hat_nspm": 8.043,
        "alpha_spm": 21.99,
        "sigma2_n2": 4.444,
    }
    d = load_device(device_copy)
    assert (d.fc_hat_n, d.b_hat_nspm, d.alpha_spm, d.sigma2_n2) == (12.35, 8.043, 21.99, 4.444)
    changed = _changed_lines(before, device_copy.read_text(encoding="utf-8"))
    assert [old.split(":")[0] for old, _new in changed] == list(KEYS)
    for old, new in changed:  # the comment (unit, source) stays, in its column
        assert old.split("#", 1)[1] == new.split("#", 1)[1]
        assert old.index("#") == new.index("#")


def test_a_refused_estimate_leaves_the_file_as_it_was(device_copy: Path) -> None:
    before = device_copy.read_text(encoding="utf-8")
    with pytest.raises(SettingsError, match="fc_hat_n: must be > 0"):
        write_device(device_copy, SimpleNamespace(fc=0.0, b=1.0, alpha=1.0, sigma2=1.0))
    assert device_copy.read_text(encoding="utf-8") == before


def test_table1_values_keep_four_significant_digits() -> None:
    fit = SimpleNamespace(fc=15.8149, b=0.00123456, alpha=19.7249, sigma2=5.4651)
    assert table1_values(fit) == {
        "fc_hat_n": 15.81,
        "b_hat_nspm": 0.001235,
        "alpha_spm": 19.72,
        "sigma2_n2": 5.465,
    }


def test_identify_write_from_a_csv(tmp_path: Path, device_copy: Path, capsys) -> None:
    """The command end to end on a synthetic friction trial (model (1) + noise, m r̈)."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 8.0, 1e-3)
    parts = [(0.15, 0.4), (0.08, 1.1), (0.04, 2.0)]
    r = 0.6 + sum(a * np.sin(2 * np.pi * f * t) for a, f in parts)
    rd = sum(a * 2 * np.pi * f * np.cos(2 * np.pi * f * t) for a, f in parts)
    rdd = sum(-a * (2 * np.pi * f) ** 2 * np.sin(2 * np.pi * f * t) for a, f in parts)
    force = 3.0 * rdd + friction_model(rd, 12.0, 6.0, 18.0) + rng.normal(0.0, 1.5, t.size)
    csv = tmp_path / "trial.csv"
    np.savetxt(csv, np.column_stack([t, r, force]), delimiter=",", header="t,r,force", comments="")
    args = argparse.Namespace(file=str(csv), mass=3.0, json=False, write=str(device_copy))
    assert run(args) == 0
    out = capsys.readouterr().out
    d = load_device(device_copy)
    assert d.fc_hat_n == pytest.approx(12.0, abs=0.3) and d.b_hat_nspm == pytest.approx(
        6.0, abs=0.5
    )
    assert d.sigma2_n2 == pytest.approx(1.5**2, rel=0.1)
    assert f"to {device_copy}" in out and "guard.yaml" in out
