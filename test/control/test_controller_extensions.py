"""The interaction controller's options beyond the paper: the free-mode speed gate, the
brake-gain observer and the inertia feed-forward (each off in ControllerParams.paper())."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import joint_inertias
from bam_control.params import ControllerParams

R = 0.76
Q = (0.0, 0.0, R)  # e_r = x, e_θ = y, e_φ = z
DT = 0.001


def _pitch_pull(c: InteractionController, speed_rad_s: float, steps: int = 5):
    """Pitch moving +, the VE resists (f_ve −z), the user pulls back (f_u −z): u·τ_u > 0."""
    out = None
    for _ in range(steps):
        out = c.step(DT, Q, (0.0, speed_rad_s, 0.0), (0.0, 0.0, -3.0), (0.0, 0.0, -10.0))
    return out


def test_free_mode_only_near_rest_with_the_gate() -> None:
    paper = InteractionController(ControllerParams.paper())
    gated = InteractionController(ControllerParams.paper(free_speed_mps=0.05))
    assert _pitch_pull(paper, 0.4).free[1]  # the paper's sign test frees a moving joint
    moving = _pitch_pull(gated, 0.4)  # 0.3 m/s at the grip: above the gate
    assert not moving.free[1] and moving.actuator[1] > 0.0  # the brake keeps decelerating it
    assert _pitch_pull(gated, 0.02).free[1]  # 0.015 m/s: near rest, the paper's rule applies


def _linear_too_little_brake(c: InteractionController, steps: int):
    """r moving + at 0.3 m/s, the VE wants 13.2 N against it, the user pushes only 5 N: the
    linear axis is in brake mode (9.b) and the brake renders too little."""
    out = None
    for _ in range(steps):
        out = c.step(DT, Q, (0.0, 0.0, 0.3), (5.0, 0.0, 0.0), (-13.2, 0.0, 0.0))
    return out


def test_brake_gain_observer_learns_a_weak_brake_and_asks_more_current() -> None:
    p = ControllerParams.paper(brake_gain_tau_s=(0.0, 0.0, 0.25))
    c = InteractionController(p)
    ref = InteractionController(ControllerParams.paper())
    first = _linear_too_little_brake(c, 1)
    assert not first.motor_mode and first.actuator[2] > 0.0
    _linear_too_little_brake(c, 499)
    g = c.brake_gains  # the estimate the next step divides by (it updates after)
    a = _linear_too_little_brake(c, 1)
    b = _linear_too_little_brake(ref, 501)
    assert g[0] == g[1] == 1.0  # off on the revolute joints
    assert p.brake_gain_range[0] <= g[2] < 0.9  # learned: this brake renders less than its table
    assert a.actuator[2] == pytest.approx(min(b.actuator[2] / g[2], p.brake_torque_limit_nm[2]))
    g = c.brake_gains
    assert np.array_equal(a.u, b.u)  # the effort meant to be rendered is the paper's (band (11.a))
    c.reset()  # the estimate belongs to the brake: it survives a reset ...
    assert c.brake_gains == g
    c.reset_brake_gains()  # ... and is forgotten on request
    assert c.brake_gains == (1.0, 1.0, 1.0)


@settings(max_examples=40, deadline=None)
@given(
    push=st.floats(-60.0, 60.0),
    ve=st.floats(-60.0, 60.0),
    v=st.floats(-1.0, 1.0),
)
def test_observer_stays_in_range_and_brakes_stay_within_limits(push, ve, v) -> None:
    p = ControllerParams.paper(brake_gain_tau_s=(0.1, 0.1, 0.1), brake_gain_range=(0.2, 1.5))
    c = InteractionController(p)
    for _ in range(300):
        out = c.step(DT, Q, (v, v, v), (push, push, push), (ve, ve, ve))
        assert all(0.2 <= g <= 1.5 for g in c.brake_gains)
        assert all(
            0.0 <= b <= lim
            for b, lim in zip(out.actuator[:3], p.brake_torque_limit_nm, strict=True)
        )


def _pitch_stroke(c: InteractionController, accel: float, steps: int = 300):
    """Pitch at 0.5 rad/s changing at ``accel`` rad/s², the user giving exactly the VE force."""
    out = None
    for k in range(steps):
        v = 0.5 + accel * k * DT
        f = -44.0 * v * R  # N along e_φ
        out = c.step(DT, Q, (0.0, v, 0.0), (0.0, 0.0, -f), (0.0, 0.0, f))
    return out


def test_inertia_feed_forward_brakes_more_decelerating_and_never_pushes() -> None:
    paper = ControllerParams.paper()
    ff = ControllerParams.paper(inertia_ff_gain=1.0)
    inertia = joint_inertias(
        0.0,
        R,
        ff.schedule_yaw_inertia0_kgm2,
        ff.schedule_pitch_inertia0_kgm2,
        ff.schedule_mass_kg,
        ff.mass_kg,
    )[1]
    slow_down = _pitch_stroke(InteractionController(ff), -1.0)
    base = _pitch_stroke(InteractionController(paper), -1.0)
    # decelerating at 1 rad/s²: the feed-forward adds ≈ M q̈ of resistance (the differentiator
    # has settled after 0.3 s)
    extra = abs(slow_down.u[1]) - abs(base.u[1])
    assert extra == pytest.approx(inertia * 1.0, rel=0.1)
    # accelerating hard: the inertia exceeds the VE force, the brake lets go (0, never a push)
    hard = _pitch_stroke(InteractionController(ff), 100.0, steps=60)
    assert hard.actuator[1] == 0.0 and hard.u[1] == 0.0
