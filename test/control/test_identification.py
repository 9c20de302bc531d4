"""Identification of (1) (Sec. 2.2, Table I) from synthetic, quantized recordings."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from bam_control.identification import identify_breakaway, identify_friction
from bam_control.passivity import cancelled_ratio, kc_bound


@pytest.mark.parametrize("seed", [1, 2])
def test_recovers_known_parameters_within_3_sd(
    seed: int, synthetic_recording: Callable, friction_truth: dict[str, float]
) -> None:
    TRUE = friction_truth
    t, r, force = synthetic_recording(seed)
    fit = identify_friction(t, r, force, mass_kg=TRUE["mass_kg"])
    for key in ("fc", "b", "alpha"):
        est, sd = getattr(fit, key), getattr(fit, f"{key}_sd")
        assert 0.0 < sd < 0.5, f"{key}: implausible SD {sd}"
        assert abs(est - TRUE[key]) <= 3.0 * sd, f"{key}: {est} ± {sd} vs {TRUE[key]}"
    assert fit.sigma2 == pytest.approx(TRUE["sigma2"], rel=0.05)
    assert fit.kc_bound == pytest.approx(kc_bound(fit.fc, fit.sigma2))
    assert fit.cancelled_ratio == pytest.approx(cancelled_ratio(fit.fc, fit.sigma2))
    assert round(fit.kc_bound, 2) == 0.70
    assert fit.n_samples == t.size - 50  # 51-sample window: 25 dropped at each end


def test_inertia_must_be_subtracted(synthetic_recording: Callable) -> None:
    t, r, force = synthetic_recording(3)
    good = identify_friction(t, r, force, mass_kg=3.56)
    bad = identify_friction(t, r, force, mass_kg=0.0)
    assert bad.sigma2 > good.sigma2 * 1.5


def test_jittered_time_is_resampled(
    synthetic_recording: Callable, friction_truth: dict[str, float]
) -> None:
    TRUE = friction_truth
    t, r, force = synthetic_recording(4, duration_s=10.0)
    rng = np.random.default_rng(0)
    t = t + rng.uniform(-2e-4, 2e-4, t.size)  # 20 % jitter, still increasing
    fit = identify_friction(t, r, force, mass_kg=TRUE["mass_kg"])
    assert abs(fit.fc - TRUE["fc"]) < 0.5 and abs(fit.b - TRUE["b"]) < 0.5


def test_errors_are_clear(synthetic_recording: Callable) -> None:
    t, r, force = synthetic_recording(5, duration_s=1.0)
    with pytest.raises(ValueError, match="too few samples"):
        identify_friction(t[:60], r[:60], force[:60])
    t_bad = t.copy()
    t_bad[100] = t_bad[99]
    with pytest.raises(ValueError, match="strictly increasing"):
        identify_friction(t_bad, r, force)
    r_bad = r.copy()
    r_bad[10] = math.nan
    with pytest.raises(ValueError, match="r: non-finite value at sample 10"):
        identify_friction(t, r_bad, force)
    with pytest.raises(ValueError, match="differ in length"):
        identify_friction(t, r, force[:-1])
    with pytest.raises(ValueError, match="did not move"):
        identify_friction(t, np.zeros_like(r), force)


def _stick_slip(breakaways: np.ndarray, phi: float = 0.0) -> tuple[np.ndarray, ...]:
    """(t, r, force) at 1 kHz: per stroke, 150 ms at rest while the push ramps up to that
    stroke's breakaway force (+ the gravity hold m g sin φ), then 0.8 s of sliding at half that
    push; strokes alternate in direction."""
    hold = 3.56 * 9.81 * math.sin(phi)
    t_all, r_all, f_all = [], [], []
    t0, r0 = 0.0, 0.6
    for k, fs in enumerate(breakaways):
        d = 1.0 if k % 2 == 0 else -1.0
        rest = np.arange(150) * 1e-3
        move = np.arange(800) * 1e-3
        v = d * 0.2 * np.sin(np.pi * move / 0.8)
        r_move = r0 + np.concatenate([[0.0], np.cumsum(v[:-1]) * 1e-3])
        t_all += [t0 + rest, t0 + 0.15 + move]
        r_all += [np.full(rest.size, r0), r_move]
        f_all += [d * fs * rest / rest[-1] + hold, np.full(move.size, d * 0.5 * fs) + hold]
        t0 += 0.95
        r0 = float(r_move[-1] + v[-1] * 1e-3)
    return np.concatenate(t_all), np.concatenate(r_all), np.concatenate(f_all)


@pytest.mark.parametrize("phi", [0.0, 0.3])
def test_breakaway_is_the_median_push_at_which_the_carriage_leaves_rest(phi: float) -> None:
    rng = np.random.default_rng(4)
    true = 12.0 + 1.5 * rng.standard_normal(15)
    t, r, force = _stick_slip(true, phi)
    fit = identify_breakaway(t, r, force, phi_rad=phi)
    assert fit.n_reversals == 14  # the first stroke starts the recording: no rest before it
    peaks = true[1:]
    assert fit.fs == pytest.approx(float(np.median(peaks)), abs=0.15)
    assert fit.fs_sd == pytest.approx(float(np.std(peaks, ddof=1)), rel=0.1)
    assert fit.gain_bound == pytest.approx(1.0 - 2.0 * fit.fs_sd / fit.fs)


def test_breakaway_needs_reversals_and_valid_input(synthetic_recording: Callable) -> None:
    t, r, force = _stick_slip(np.array([12.0, 12.0]))
    with pytest.raises(ValueError, match="reversals at rest"):
        identify_breakaway(t, r, force)
    t, r, force = synthetic_recording(1)  # smooth motion: it never rests for 20 ms
    with pytest.raises(ValueError, match="reversals at rest"):
        identify_breakaway(t, r, force)
    with pytest.raises(ValueError, match="differ in length"):
        identify_breakaway(t, r[:-1], force)
    with pytest.raises(ValueError, match="rest_speed_mps"):
        identify_breakaway(t, r, force, rest_speed_mps=0.0)
