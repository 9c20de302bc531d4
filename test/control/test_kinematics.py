"""Kinematics (docs/ARCHITECTURE.md "Coordinates"): J against finite differences, A orthonormal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.kinematics import (
    attitude,
    forward,
    jacobian,
    jt_a_times_fast,
    jt_times_fast,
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
    np.testing.assert_allclose(jacobian([0.0, 0.0, 0.5]),
                               [[0, 0, 1], [0.5, 0, 0], [0, 0.5, 0]], atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(angles, pitches, radii)
def test_jacobian_matches_finite_differences(th: float, ph: float, r: float) -> None:
    q = np.array([th, ph, r])
    h = 1e-6
    fd = np.column_stack([(forward(q + h * np.eye(3)[k]) - forward(q - h * np.eye(3)[k])) / (2 * h)
                          for k in range(3)])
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
def test_fast_paths_equal_matrix_products(th: float, ph: float, r: float,
                                          fx: float, fy: float, fz: float) -> None:
    q = [th, ph, r]
    f = np.array([fx, fy, fz])
    j = jacobian(q)
    np.testing.assert_allclose(jt_times_fast(th, ph, r, fx, fy, fz), j.T @ f, atol=1e-9)
    np.testing.assert_allclose(jt_a_times_fast(ph, r, f.tolist()), j.T @ attitude(q) @ f,
                               atol=1e-9)


def test_bad_q_rejected() -> None:
    with pytest.raises(ValueError, match="3 elements"):
        jacobian([0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        forward([0.0, float("nan"), 1.0])
