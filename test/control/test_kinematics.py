"""Kinematics (docs/ARCHITECTURE.md "Coordinates"): J against finite differences, A orthonormal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.kinematics import (
    attitude,
    attitude_t_times,
    attitude_times,
    forward,
    grip_position,
    jacobian,
    jacobian_times,
    joint_inertias,
    jt_a_times,
    jt_times,
    lever_arms,
    trig,
    unit_vectors,
)

angles = st.floats(-math.pi, math.pi, allow_nan=False)
pitches = st.floats(-1.4, 1.4, allow_nan=False)
radii = st.floats(0.05, 1.5, allow_nan=False)
forces = st.floats(-200.0, 200.0, allow_nan=False)


def test_forward_hand_values() -> None:
    # θ = 90°, φ = 30°, r = 2: p = 2 (cos30 cos90, cos30 sin90, sin30) = (0, √3, 1)
    p = forward([math.pi / 2, math.pi / 6, 2.0])
    np.testing.assert_allclose(p, [0.0, math.sqrt(3.0), 1.0], atol=1e-12)


def test_jacobian_hand_values_at_zero() -> None:
    # q = (0, 0, r): e_r = x, e_θ = y, e_φ = z -> J = [r·y | r·z | x]
    np.testing.assert_allclose(
        jacobian([0.0, 0.0, 0.5]), [[0, 0, 1], [0.5, 0, 0], [0, 0.5, 0]], atol=1e-15
    )


@settings(max_examples=60, deadline=None)
@given(angles, pitches, radii)
def test_jacobian_matches_finite_differences(th: float, ph: float, r: float) -> None:
    q = np.array([th, ph, r])
    h = 1e-6
    fd = np.column_stack(
        [
            (forward(q + h * np.eye(3)[k]) - forward(q - h * np.eye(3)[k])) / (2 * h)
            for k in range(3)
        ]
    )
    np.testing.assert_allclose(jacobian(q), fd, atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(angles, pitches, radii)
def test_attitude_orthonormal_det_plus_one(th: float, ph: float, r: float) -> None:
    a = attitude([th, ph, r])
    np.testing.assert_allclose(a.T @ a, np.eye(3), atol=1e-12)
    assert np.linalg.det(a) == pytest.approx(1.0, abs=1e-12)
    e_r, e_th, e_ph = unit_vectors([th, ph, r])
    np.testing.assert_allclose(a, np.column_stack([e_r, e_th, e_ph]), atol=1e-15)
    # sensor x is along the arm: A·x = e_r = p/r
    np.testing.assert_allclose(a[:, 0], forward([th, ph, r]) / r, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(angles, pitches, radii, forces, forces, forces)
def test_products_equal_matrix_products(
    th: float, ph: float, r: float, fx: float, fy: float, fz: float
) -> None:
    q = [th, ph, r]
    f = np.array([fx, fy, fz])
    j, a = jacobian(q), attitude(q)
    np.testing.assert_allclose(jt_times(th, ph, r, fx, fy, fz), j.T @ f, atol=1e-9)
    np.testing.assert_allclose(jt_a_times(ph, r, fx, fy, fz), j.T @ a @ f, atol=1e-9)
    np.testing.assert_allclose(jacobian_times(th, ph, r, fx, fy, fz), j @ f, atol=1e-9)
    np.testing.assert_allclose(attitude_times(th, ph, fx, fy, fz), a @ f, atol=1e-9)
    np.testing.assert_allclose(attitude_t_times(th, ph, fx, fy, fz), a.T @ f, atol=1e-9)
    # the lever arms are J's column norms
    np.testing.assert_allclose(np.abs(lever_arms(ph, r)), np.linalg.norm(j, axis=0), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(angles, pitches, radii, forces, forces, forces)
def test_the_shared_trig_gives_the_same_bits(
    th: float, ph: float, r: float, fx: float, fy: float, fz: float
) -> None:
    """cs = trig(θ, φ) passed to a product changes nothing, bit for bit (the 1 kHz paths share
    one evaluation per configuration)."""
    cs = trig(th, ph)
    for fn, args in (
        (jt_times, (th, ph, r, fx, fy, fz)),
        (jacobian_times, (th, ph, r, fx, fy, fz)),
        (attitude_times, (th, ph, fx, fy, fz)),
        (attitude_t_times, (th, ph, fx, fy, fz)),
        (jt_a_times, (ph, r, fx, fy, fz)),
        (grip_position, (th, ph, r)),
        (lever_arms, (ph, r)),
        (joint_inertias, (ph, r, 0.6, 0.5, 3.0, 3.56)),
    ):
        assert [x.hex() for x in fn(*args, cs)] == [x.hex() for x in fn(*args)], fn.__name__


def test_products_on_arrays_equal_the_float_path() -> None:
    rng = np.random.default_rng(3)
    n = 50
    th, ph, r = rng.uniform(-3, 3, n), rng.uniform(-1.4, 1.4, n), rng.uniform(0.1, 1.5, n)
    f = rng.normal(0.0, 20.0, (3, n))
    for fn, args in (
        (jt_times, (th, ph, r, *f)),
        (jacobian_times, (th, ph, r, *f)),
        (attitude_times, (th, ph, *f)),
        (attitude_t_times, (th, ph, *f)),
        (jt_a_times, (ph, r, *f)),
        (grip_position, (th, ph, r)),
    ):
        vec = np.column_stack(fn(*args))
        one = np.array([fn(*(float(x[i]) for x in args)) for i in range(n)])
        assert all(type(v) is float for v in fn(*(float(x[0]) for x in args)))
        np.testing.assert_allclose(vec, one, rtol=1e-12, atol=1e-12)


def test_joint_inertias_parallel_axis() -> None:
    # I_θ = I_θ0 + m (r cos φ)², I_φ = I_φ0 + m r², linear mass unchanged
    i = joint_inertias(math.pi / 3, 2.0, 0.6, 0.5, 3.0, 3.56)
    assert i == pytest.approx((0.6 + 3.0 * 1.0, 0.5 + 3.0 * 4.0, 3.56))


def test_bad_q_rejected() -> None:
    with pytest.raises(ValueError, match="3 elements"):
        jacobian([0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        forward([0.0, float("nan"), 1.0])
