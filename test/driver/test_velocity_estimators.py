"""Velocity estimators for quantized encoders (bam_driver.velocity)."""

from __future__ import annotations

import numpy as np
import pytest

from bam_driver.velocity import DeadbandEstimator, FoawEstimator, make_velocity_estimator

Q = 9.59e-5


def _quantize(x: np.ndarray) -> np.ndarray:
    return np.round(x / Q) * Q


@pytest.mark.parametrize("kind", ["ls", "deadband", "foaw"])
def test_constant_velocity(kind: str) -> None:
    e = make_velocity_estimator(kind, 1e-3, (Q, Q, Q))
    v = np.array([0.5, 0.05, -0.2])
    out = None
    for k in range(60):
        out = e.update(_quantize(v * k * 1e-3))
    assert out is not None
    assert np.allclose(out, v, rtol=0.1, atol=Q / 0.03)


def test_deadband_zero_at_rest_with_dither() -> None:
    e = DeadbandEstimator(15, 1e-3, (Q, Q, Q))
    ls = make_velocity_estimator("ls", 1e-3, (Q, Q, Q))
    rng = np.random.default_rng(0)
    zeros_db = zeros_ls = 0
    for k in range(300):  # random one-count flicker at rest, after the window has filled
        x = np.full(3, float(rng.integers(0, 2)) * Q)
        a, b = e.update(x), ls.update(x)
        if k >= 15:
            zeros_db += int(a[0] == 0.0)
            zeros_ls += int(b[0] == 0.0)
    assert zeros_db >= 0.9 * 285 and zeros_ls < 0.2 * 285


def test_foaw_long_window_when_slow() -> None:
    e = FoawEstimator(30, 1e-3, (Q, Q, Q))
    for k in range(40):
        t = k * 1e-3
        e.update(_quantize(np.array([0.5 * 200.0 * t * t, 0.01 * t, 0.0])))
    assert e.last_window[1] == 30 and e.last_window[0] < 10  # slow: long; accelerating: short


def test_unknown_kind() -> None:
    with pytest.raises(ValueError, match="unknown velocity estimator"):
        make_velocity_estimator("kalman", 1e-3, (Q, Q, Q))
