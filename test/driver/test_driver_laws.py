"""The driver's laws (bam_control.kernel): the classes' numbers, interpreted and compiled."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control import friction
from bam_control.kernel import ENGINE_ENV, compiled
from bam_driver.guard_laws import beyond_hold, guard_filter, guard_kernel_state, tank_dissipation
from bam_driver.passivity_guard import GuardParams, PassivityGuard
from bam_driver.velocity import VelocityEstimator, ls_velocity_update


def _positions(seed: int, n: int) -> np.ndarray:
    """Quantized encoder-like samples of a random walk (rad, rad, m)."""
    rng = np.random.default_rng(seed)
    steps = rng.standard_normal((n, 3)) * (5e-4, 5e-4, 2e-4)
    q = np.cumsum(steps, axis=0) + np.array([0.1, 0.2, 0.6])
    return np.round(q / (9.59e-5, 9.59e-5, 5e-6)) * (9.59e-5, 9.59e-5, 5e-6)


@pytest.mark.parametrize("window", [2, 3, 5, 8, 15, 16])
def test_least_squares_law_gives_the_gemv_floats(window: int) -> None:
    """The explicit sum of ls_slope3 is the very float of the matrix-vector product the
    estimator computed with numpy (the reproduce baseline was made with it)."""
    est = VelocityEstimator(window, 1e-3)
    weights = [est._slope_weights(k) for k in range(window + 1)]
    ring = np.zeros((2 * window, 3))
    i = count = 0
    for p in _positions(window, 300):
        ring[i] = ring[i + window] = p
        i = (i + 1) % window
        count = min(count + 1, window)
        if count < 2:
            want = np.zeros(3)
        else:
            want = np.dot(weights[count], ring[i + window - count : i + window])
        got = est.update3(*p.tolist())
        assert [float(x).hex() for x in want] == [x.hex() for x in got]


def _vel_loop(weights, buf, window, positions):  # type: ignore[no-untyped-def]
    """A kernel: the estimator over all samples, the estimates into an array."""
    out = np.zeros_like(positions)
    i = 0
    count = 0
    for k in range(positions.shape[0]):
        i, count, v0, v1, v2 = ls_velocity_update(
            weights, buf, window, i, count, positions[k, 0], positions[k, 1], positions[k, 2]
        )
        out[k, 0] = v0
        out[k, 1] = v1
        out[k, 2] = v2
    return out, i, count


@pytest.mark.parametrize("engine", ["numba", "python"])
def test_compiled_estimator_equals_the_class(engine: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel (compiled, or interpreted under BAM_ENGINE=python) and the class."""
    monkeypatch.setenv(ENGINE_ENV, engine)
    est = VelocityEstimator(15, 1e-3)
    positions = _positions(3, 500)
    want = np.array([est.update3(*p.tolist()) for p in positions])
    fresh = VelocityEstimator(15, 1e-3)
    got, i, count = compiled(_vel_loop)(fresh.weights, fresh.buf, 15, positions)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert (i, count) == (est.i, est.count)
    assert np.array_equal(fresh.buf, est.buf)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-3.0, 3.0),
    st.floats(-80.0, 80.0),
    st.floats(-80.0, 80.0),
)
def test_guard_friction_terms_are_bam_control_friction(rdot: float, fm: float, hold: float) -> None:
    """The guard's float forms are bam_control.friction's functions bit for bit."""
    p = GuardParams()
    b_low = p.dissipation_b_fraction * p.b_hat_nspm
    assert tank_dissipation(rdot, p.f_low_n, b_low, p.alpha_spm) == friction.friction_power(
        rdot, p.f_low_n, b_low, p.alpha_spm
    )
    assert beyond_hold(fm, hold) == friction.motor_force_beyond_hold(fm, hold)
    guard = PassivityGuard(p)
    lo, hi = guard.envelope_n(rdot, 0.3, 2.0)
    fg = friction.gravity_compensation(0.3, p.mass_kg, p.gravity_mps2)
    s = friction.compensator(rdot, p.fc_hat_n, p.b_hat_nspm, p.alpha_spm, p.kc_max)
    if p.fs_hat_n > 0.0:
        s += friction.static_friction_assist(
            rdot, 2.0, p.fs_hat_n, p.static_gain_max, p.static_speed_mps, p.static_band_n
        )
    assert (lo, hi) == (min(0.0, fg + min(0.0, s)), max(0.0, fg + max(0.0, s)))


def _guard_loop(p, s, inputs):  # type: ignore[no-untyped-def]
    """A kernel: the guard over rows of (dt, torque, ṙ, φ, push)."""
    out = np.zeros(inputs.shape[0])
    for k in range(inputs.shape[0]):
        s, m = guard_filter(
            p, s, inputs[k, 0], inputs[k, 1], inputs[k, 2], inputs[k, 3], inputs[k, 4]
        )
        out[k] = m
    return s, out


@pytest.mark.parametrize("engine", ["numba", "python"])
@pytest.mark.parametrize("enabled", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_guard_equals_the_class(
    engine: str, enabled: bool, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Clamps, tank limits and the energy account: the law, compiled or interpreted, gives the
    class's floats."""
    monkeypatch.setenv(ENGINE_ENV, engine)
    rng = np.random.default_rng(seed)
    n = 3000
    inputs = np.column_stack(
        [
            np.full(n, 1e-3),
            rng.normal(0.0, 0.15, n),
            rng.normal(0.0, 0.3, n),
            rng.uniform(-0.8, 0.8, n),
            rng.normal(0.0, 4.0, n),
        ]
    )
    inputs[::97, 1] = math.nan  # non-finite commands: 0 N·m, counted
    params = GuardParams(enabled=enabled, tank_initial_j=0.05, tank_low_j=0.2)
    guard = PassivityGuard(params)
    start = guard_kernel_state(guard.state)
    want = [guard.filter(*row) for row in inputs.tolist()]
    s, got = compiled(_guard_loop)(guard.law_params, start, inputs)
    assert [float(x).hex() for x in got] == [float(x).hex() for x in want]
    assert s == guard_kernel_state(guard.state)
    assert (guard.state.clamped > 0 and guard.state.tank_limited > 0) or not enabled


@settings(max_examples=200, deadline=None)
@given(
    st.integers(2, 40),
    st.lists(
        st.tuples(*(st.floats(-10.0, 10.0, allow_subnormal=False) for _ in range(3))),
        min_size=1,
        max_size=90,
    ),
)
def test_the_estimator_is_numpys_product_for_any_window_and_samples(
    window: int, samples: list[tuple[float, float, float]]
) -> None:
    """Whatever the window and the samples, the law's sum is np.dot's float (warm-up too)."""
    est = VelocityEstimator(window, 1e-3)
    ring = np.zeros((2 * window, 3))
    for count, p in enumerate(samples, start=1):
        i = est.i
        ring[i] = ring[i + window] = p
        got = est.update3(*p)
        k = min(count, window)
        nxt = (i + 1) % window
        want = (
            np.zeros(3)
            if k < 2
            else np.dot(
                est.weights[k * window : k * window + k], ring[nxt + window - k : nxt + window]
            )
        )
        assert [float(x).hex() for x in want] == [x.hex() for x in got]
