"""Z-width criterion on synthetic signals, bisection, and a short simulated run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bam_experiments.cli import main
from bam_experiments.zwidth import (
    ZTrial,
    ZWidthConfig,
    oscillation_metrics,
    run_trial,
    zwidth_search,
)

CFG = ZWidthConfig()
T = np.arange(1, 3501) * 1e-3
STEP = CFG.t_step_s


def _signal(osc_amp: float, decay: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    after = T >= STEP
    f_cmd = np.where(after, 30.0, 2.0) * np.sin(2 * np.pi * 0.5 * T)  # operator band
    osc = np.where(after, osc_amp * np.exp(-decay * (T - STEP)) * np.sin(2 * np.pi * 12 * T), 0)
    err = 3.0 * np.sin(2 * np.pi * 0.5 * T + 0.3) + osc + rng.normal(0.0, 0.3, T.size)
    return err, f_cmd


def test_sustained_oscillation_is_detected() -> None:
    err, f_cmd = _signal(6.0, 0.0)
    m = oscillation_metrics(T, err, f_cmd, STEP, CFG)
    assert m["oscillating"] is True
    assert m["peak_hz"] == pytest.approx(12.0, abs=1.0)
    assert m["decay_ratio"] > 0.7


def test_damped_oscillation_and_operator_motion_pass() -> None:
    err, f_cmd = _signal(15.0, 6.0)  # large step transient that dies out
    m = oscillation_metrics(T, err, f_cmd, STEP, CFG)
    assert m["oscillating"] is False
    assert m["decay_ratio"] < 0.2
    assert m["level_n"] < 1.0  # the 3 N at 0.5 Hz is removed by the high-pass


def test_threshold_is_relative_for_large_forces() -> None:
    err, f_cmd = _signal(4.0, 0.0)  # 2.8 N RMS: above 2 N, below 5 % of 4×f_cmd
    assert oscillation_metrics(T, err, f_cmd, STEP, CFG)["oscillating"] is True
    assert oscillation_metrics(T, err, 4.0 * f_cmd, STEP, CFG)["oscillating"] is False


def _fake(limit: float):  # type: ignore[no-untyped-def]
    calls: list[float] = []

    def trial(b: float) -> ZTrial:
        calls.append(b)
        return ZTrial(1.0, b, "none", "ls", {"oscillating": b > limit})

    return trial, calls


def test_bisection() -> None:
    trial, calls = _fake(233.0)
    z, cens, trials = zwidth_search(trial, 20.0, 600.0, 5.0)
    assert cens == "" and 228.0 <= z <= 233.0 and len(trials) == len(calls) <= 10
    assert zwidth_search(_fake(1e9)[0], 20.0, 600.0, 5.0)[:2] == (600.0, "above")
    assert zwidth_search(_fake(1.0)[0], 20.0, 600.0, 5.0)[:2] == (20.0, "below")


def test_short_simulated_trials() -> None:
    cfg = ZWidthConfig(duration_s=2.5)
    assert not run_trial(1.25, 60.0, cfg).oscillating
    hi = run_trial(1.25, 500.0, cfg, keep_signals=True)
    assert hi.oscillating and hi.t is not None and 5.0 < hi.metrics["peak_hz"] < 30.0


@pytest.mark.slow
def test_cli_json_shows_the_scheduling_gain(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "zwidth",
            "--r",
            "1.25",
            "--damping-min",
            "150",
            "--damping-max",
            "400",
            "--tol",
            "60",
            "--duration",
            "2.5",
            "--json",
        ]
    )
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    (row,) = doc["table"]
    assert row["inertia"] >= row["none"] and row["gain_ns_per_m"] >= 0.0
    assert doc["runtime_s"] > 0.0 and doc["trials"] >= 4
