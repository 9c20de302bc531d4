"""Validation metrics (§4) on synthetic data with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_experiments.metrics import (
    DampingFit,
    damping_regression,
    free_motion_residual,
    itae,
    project_on_axis,
    relative_drop,
    rms_error,
)


def _pitch_trial(seed: int = 1, n: int = 2000, b: float = 44.0, noise: float = 2.0):
    """Pitch-axis trial at r = 0.76 m: sinusoidal φ, user force = b·v along e_φ + noise."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n)
    th = 0.3
    ph = 0.5 * np.sin(2 * np.pi * 0.3 * t)
    phd = 0.5 * 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * t)
    r = 0.76
    e_ph = np.column_stack([-np.sin(ph) * np.cos(th), -np.sin(ph) * np.sin(th), np.cos(ph)])
    v = (r * phd)[:, None] * e_ph  # ṗ (m/s), base frame
    f_user = b * v + noise * rng.standard_normal((n, 3))  # A f_u (N), base frame
    return v, f_user, e_ph


def test_damping_regression_recovers_44_with_per_sample_axis() -> None:
    v, f, e = _pitch_trial()
    fit = damping_regression(v, f, e)
    assert isinstance(fit, DampingFit)
    assert fit.n == 2000
    assert abs(fit.estimate - 44.0) < 3.0 * fit.se
    assert fit.se > 0.0
    assert fit.r2 > 0.95
    assert abs(fit.intercept) < 0.5


def test_damping_regression_sign_conventions() -> None:
    v, f_user, e = _pitch_trial(noise=0.0)
    user = damping_regression(v, f_user, e)
    ve = damping_regression(v, -f_user, e, force_convention="ve")  # f_ve = −B ṗ
    assert user.estimate == pytest.approx(44.0)
    assert ve.estimate == pytest.approx(44.0)
    assert user.r2 == pytest.approx(1.0)
    with pytest.raises(ValueError, match="force_convention"):
        damping_regression(v, f_user, e, force_convention="hand")  # type: ignore[arg-type]


def test_damping_regression_1d_with_offset_matches_numpy() -> None:
    rng = np.random.default_rng(7)
    v = rng.uniform(-0.5, 0.5, 500)
    f = 44.0 * v + 1.5 + rng.normal(0.0, 1.0, 500)
    fit = damping_regression(v, f)
    slope, intercept = np.polyfit(v, f, 1)
    assert fit.estimate == pytest.approx(slope)
    assert fit.intercept == pytest.approx(intercept)
    # textbook OLS SE of the slope
    resid = f - (slope * v + intercept)
    se = math.sqrt(resid @ resid / (len(v) - 2) / np.sum((v - v.mean()) ** 2))
    assert fit.se == pytest.approx(se)
    assert abs(fit.estimate - 44.0) < 3.0 * fit.se


def test_damping_regression_constant_axis() -> None:
    v, f, _ = _pitch_trial(noise=0.0)
    # Project on a fixed direction: slope is still b since f ∥ v.
    fit = damping_regression(v, f, np.array([0.0, 0.0, 2.0]))
    assert fit.estimate == pytest.approx(44.0)


def test_damping_regression_validation() -> None:
    v, f, e = _pitch_trial(n=10)
    with pytest.raises(ValueError, match="axis_direction"):
        damping_regression(v, f)
    with pytest.raises(ValueError, match="already projected"):
        damping_regression(v[:, 0], f[:, 0], e)
    with pytest.raises(ValueError, match="axis_direction"):
        damping_regression(v, f, e[:5])
    bad = f.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="force: contains non-finite"):
        damping_regression(v, bad, e)
    with pytest.raises(ValueError, match="sample counts differ"):
        damping_regression(np.ones(5), np.ones(6))
    with pytest.raises(ValueError, match="at least 3"):
        damping_regression([0.1, 0.2], [1.0, 2.0])
    with pytest.raises(ValueError, match="all samples equal"):
        damping_regression([0.1, 0.1, 0.1], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="zero-length"):
        damping_regression(v, f, np.zeros(3))
    with pytest.raises(ValueError, match=r"\(N,\) or \(N, 3\)"):
        project_on_axis("velocity", np.ones((4, 2)), np.ones(3))


def test_rms_error() -> None:
    assert rms_error([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 0.0
    assert rms_error([3.0, -3.0, 3.0, -3.0], [0.0, 0.0, 0.0, 0.0]) == pytest.approx(3.0)
    assert rms_error([1.0, 1.0], [4.0, -3.0]) == pytest.approx(math.sqrt((9 + 16) / 2))
    cols = rms_error(np.zeros((4, 2)), np.array([[1, 2], [1, 2], [-1, -2], [-1, -2]]))
    np.testing.assert_allclose(cols, [1.0, 2.0])
    with pytest.raises(ValueError, match="shapes differ"):
        rms_error([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="measured: contains non-finite"):
        rms_error([1.0, 2.0], [1.0, np.inf])
    with pytest.raises(ValueError, match="N >= 1"):
        rms_error([], [])


def test_itae_constant_error_is_e_T2_over_2() -> None:
    t = np.linspace(5.0, 15.0, 101)  # trial starts at 5 s; T = 10 s
    e = 2.5
    value = itae(t, np.full_like(t, e), np.zeros_like(t))
    assert value == pytest.approx(e * 10.0**2 / 2.0)
    # sign of the error does not matter
    assert itae(t, np.zeros_like(t), np.full_like(t, e)) == pytest.approx(125.0)
    # explicit t0 earlier than the first sample: ∫_5^15 (t − 0)·e dt = e (15² − 5²)/2
    assert itae(t, np.full_like(t, e), np.zeros_like(t), t0=0.0) == pytest.approx(
        e * (225 - 25) / 2
    )


def test_itae_linear_error_and_columns() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    err = 3.0 * t  # ∫ t·3t dt = t³ over [0, 2] = 8
    assert itae(t, err, np.zeros_like(t)) == pytest.approx(8.0, rel=1e-5)
    two = itae(t, np.column_stack([err, np.ones_like(t)]), np.zeros((t.size, 2)))
    np.testing.assert_allclose(two, [8.0, 2.0], rtol=1e-5)


def test_itae_validation() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        itae([0.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="t: expected shape"):
        itae([0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="t0"):
        itae([0.0, 1.0], [1.0, 1.0], [0.0, 0.0], t0=0.5)
    with pytest.raises(ValueError, match="t: contains non-finite"):
        itae([0.0, np.nan], [1.0, 1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="at least 2"):
        itae([0.0], [1.0], [0.0])


def test_free_motion_residual_both_directions() -> None:
    # Residual = 2 N + 10 N·s/m · |v| moving out, 3 N + 10|v| moving in; speeds 0.1 and 0.3 m/s.
    v = np.array([0.1, 0.1, 0.3, 0.3, -0.1, -0.1, -0.3, -0.3, 0.0, 0.9])
    f = np.where(v > 0, -(2.0 + 10 * np.abs(v)), 3.0 + 10 * np.abs(v))
    res = free_motion_residual(v, f, [0.05, 0.2, 0.4])
    np.testing.assert_allclose(res.positive, [3.0, 5.0])
    np.testing.assert_allclose(res.negative, [4.0, 6.0])
    np.testing.assert_array_equal(res.count_positive, [2, 2])
    np.testing.assert_array_equal(res.count_negative, [2, 2])
    np.testing.assert_allclose(res.edges, [0.05, 0.2, 0.4])


def test_free_motion_residual_3d_and_empty_bins() -> None:
    v3 = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.12]])
    f3 = np.array([[5.0, 0.0, 1.0], [5.0, 0.0, 3.0]])
    res = free_motion_residual(v3, f3, [0.0, 0.2, 0.5], axis_direction=[0.0, 0.0, 1.0])
    np.testing.assert_allclose(res.positive[0], 2.0)
    assert math.isnan(res.positive[1]) and res.count_positive[1] == 0
    assert np.all(np.isnan(res.negative))
    with pytest.raises(ValueError, match="speed_bins"):
        free_motion_residual([0.1], [1.0], [0.2, 0.1])
    with pytest.raises(ValueError, match="speed_bins"):
        free_motion_residual([0.1], [1.0], [0.2])


def test_relative_drop_table_iv() -> None:
    # Table IV: viscous pitch 2.16e3 -> 456, linear 2.63e3 -> 436 ("an order of magnitude");
    # Coulomb pitch 1.90e3 -> 0.62e3, linear 3.94e3 -> 1.18e3.
    off = np.array([2.16e3, 2.63e3, 1.90e3, 3.94e3])
    on = np.array([456.0, 436.0, 0.62e3, 1.18e3])
    np.testing.assert_allclose(relative_drop(off, on), [0.7889, 0.8342, 0.6737, 0.7005], atol=1e-4)
    assert relative_drop(3.93, 2.07) == pytest.approx(0.4733, abs=1e-4)  # §4.2 RMS, pitch
    with pytest.raises(ValueError, match="non-zero"):
        relative_drop(0.0, 1.0)
    with pytest.raises(ValueError, match="shapes differ"):
        relative_drop([1.0, 2.0], [1.0])
