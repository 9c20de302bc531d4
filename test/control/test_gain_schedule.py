"""Gain scheduling over r by the parallel-axis theorem."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams

P = ControllerParams.paper(gain_schedule="inertia")  # Table III, scheduled


def _inertia_ratio(i0: float, m: float, r_ref: float, lever: float) -> float:
    return (i0 + m * r_ref**2) / (i0 + m * lever**2)


def test_formula() -> None:
    c = InteractionController(P)
    assert c.inertia_ratio((0.0, 0.0, 0.76)) == pytest.approx((1.0, 1.0, 1.0))
    rho = c.inertia_ratio((0.3, 0.4, 1.25))
    assert rho[1] == pytest.approx(_inertia_ratio(0.5, 3.56, 0.76, 1.25))  # ≈ 0.42
    assert rho[0] == pytest.approx(_inertia_ratio(0.6, 3.56, 0.76, 1.25 * math.cos(0.4)))
    assert rho[2] == 1.0
    # below r_ref the ratio exceeds 1: clamped to schedule_ratio_max = 1 (never above Table III)
    assert c.inertia_ratio((0.0, 0.0, 0.3)) == (1.0, 1.0, 1.0)
    low = InteractionController(P.with_changes(schedule_ratio_min=0.5))
    assert low.inertia_ratio((0.0, 0.0, 1.25))[1] == 0.5


def test_none_is_table_three() -> None:
    c = InteractionController(ControllerParams.paper())
    g = c.scheduled_gains((0.0, 0.0, 1.25))
    assert [x[0] for x in g] == [1.0, 1.0, 1.0]
    assert [x[1] for x in g] == [5.0, 5.0, 10.0]


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.7, 0.7), st.floats(0.25, 1.25), st.floats(0.1, 1.0), st.floats(1.0, 3.0))
def test_scheduled_gains_keep_kis_above_kp_ki(ph: float, r: float, lo: float, hi: float) -> None:
    c = InteractionController(P.with_changes(schedule_ratio_min=lo, schedule_ratio_max=hi))
    rho = c.inertia_ratio((0.0, ph, r))
    for i, (kp, kpki, kis, _eta) in enumerate(c.scheduled_gains((0.0, ph, r))):
        assert kp == pytest.approx(P.kp[i] * rho[i])
        assert kpki == pytest.approx(P.kp[i] * P.ki[i] * rho[i])  # Ki (integral time) kept
        assert kis >= kpki - 1e-12


def test_scheduled_equals_fixed_gains_at_that_radius() -> None:
    """At a fixed q the scheduled controller is the Table III one with Kp → ρ Kp."""
    q = (0.1, 0.2, 1.1)
    sched = InteractionController(P)
    rho = sched.inertia_ratio(q)
    fixed = InteractionController(ControllerParams.paper(kp=rho))
    rng = np.random.default_rng(2)
    for _ in range(300):
        fu, fve, qd = rng.normal(0, 8, 3), rng.normal(0, 20, 3), rng.normal(0, 0.2, 3)
        a, b = sched.step(0.001, q, qd, fu, fve), fixed.step(0.001, q, qd, fu, fve)
        np.testing.assert_allclose(a.actuator, b.actuator, rtol=1e-12, atol=1e-12)


def test_switching_schedule_on_does_not_jump_u() -> None:
    c = InteractionController(ControllerParams())
    q, qd, fu, fve = (0.0, 0.1, 1.25), (0.0, 0.05, 0.0), (0.0, 0.0, -15.0), (0.0, 0.0, 25.0)
    for _ in range(100):
        before = c.step(0.001, q, qd, fu, fve)
    c.set_params(P)
    after = c.step(0.001, q, qd, fu, fve)
    assert abs(after.u_raw[1] - before.u_raw[1]) < 0.05 * abs(before.u_raw[1]) + 1e-6
