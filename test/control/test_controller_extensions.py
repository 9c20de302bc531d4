"""The interaction controller's options beyond the paper: the free-mode speed gate, the
brake-gain observer and the inertia feed-forward (each off in ControllerParams.paper())."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import joint_inertias, jt_times
from bam_control.params import ControllerParams

R = 0.76
Q = (0.0, 0.0, R)  # e_r = x, e_θ = y, e_φ = z
DT = 0.001


def _inertias(p: ControllerParams) -> tuple[float, float, float]:
    """The controller's parallel-axis inertias M̂ at Q (kg·m², kg·m², kg)."""
    return joint_inertias(
        0.0,
        R,
        p.schedule_yaw_inertia0_kgm2,
        p.schedule_pitch_inertia0_kgm2,
        p.schedule_mass_kg,
        p.mass_kg,
    )


def _pitch_pull(c: InteractionController, speed_rad_s: float, accel: float = 0.0, steps: int = 300):
    """Pitch moving + at ``speed_rad_s`` changing at ``accel`` rad/s², the VE resists (f_ve −z),
    the user pulls back (f_u −z): u·τ_u > 0, the paper's free-mode test fires."""
    out = None
    for k in range(steps):
        v = speed_rad_s + accel * (k - steps + 1) * DT  # reaches speed_rad_s at the last step
        out = c.step(DT, Q, (0.0, v, 0.0), (0.0, 0.0, -3.0), (0.0, 0.0, -10.0))
    return out


def test_free_mode_held_off_only_while_decelerating_with_the_gate() -> None:
    paper = InteractionController(ControllerParams.paper())
    gated = ControllerParams.paper(free_speed_mps=0.05)
    assert _pitch_pull(paper, 0.4, accel=-1.0).free[1]  # the paper's test frees a moving joint
    slowing = _pitch_pull(InteractionController(gated), 0.4, accel=-1.0)  # 0.3 m/s, decelerating
    assert not slowing.free[1] and slowing.actuator[1] > 0.0  # the brake keeps decelerating it
    # not decelerating (steady or speeding up): the paper's rule, brake released
    assert _pitch_pull(InteractionController(gated), 0.4).free[1]
    assert _pitch_pull(InteractionController(gated), 0.4, accel=1.0).free[1]
    # 0.015 m/s at the grip, decelerating: near rest, the paper's rule applies
    assert _pitch_pull(InteractionController(gated), 0.02, accel=-0.05).free[1]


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
    inertia = _inertias(ff)[1]
    slow_down = _pitch_stroke(InteractionController(ff), -1.0)
    base = _pitch_stroke(InteractionController(paper), -1.0)
    # decelerating at 1 rad/s²: the feed-forward adds ≈ M q̈ of resistance (the differentiator
    # has settled after 0.3 s)
    extra = abs(slow_down.u[1]) - abs(base.u[1])
    assert extra == pytest.approx(inertia * 1.0, rel=0.1)
    # accelerating hard: the inertia exceeds the VE force, the brake lets go (0, never a push)
    hard = _pitch_stroke(InteractionController(ff), 100.0, steps=60)
    assert hard.actuator[1] == 0.0 and hard.u[1] == 0.0


def _pitch_stroke_pushing(c: InteractionController, accel: float, push_nm: float, steps: int):
    """Pitch at 1 rad/s changing at ``accel`` rad/s², the VE asks 10 N·m of resistance and the
    user pushes ``push_nm`` along the motion: too little (< 10) drives u to the band's upper
    edge, too much (> 10, not enough for free mode) to its lower edge."""
    out = None
    for k in range(steps):
        v = 1.0 + accel * k * DT
        out = c.step(DT, Q, (0.0, v, 0.0), (0.0, 0.0, push_nm / R), (0.0, 0.0, -10.0 / R))
    return out


def test_inertia_band_widens_the_band_on_the_side_the_inertia_acts() -> None:
    p = ControllerParams.paper(inertia_band_gain=(0.0, 1.0, 0.0))
    eta = p.eta[1]
    inertia = _inertias(p)[1]
    paper = ControllerParams.paper()
    for accel in (-1.0, 0.0, 1.0):
        # too little push: the upper edge
        base = _pitch_stroke_pushing(InteractionController(paper), accel, 2.0, 300)
        out = _pitch_stroke_pushing(InteractionController(p), accel, 2.0, 300)
        assert abs(base.u[1]) == pytest.approx((1.0 + eta) * 10.0)  # the paper's edge (11.a)
        if accel < 0.0:  # decelerating at 1 rad/s²: (1+η)(|τ_ve| + M̂|q̈|), q̈ settled
            assert abs(out.u[1]) == pytest.approx((1.0 + eta) * (10.0 + inertia), rel=0.02)
        else:
            assert out.u[1] == pytest.approx(base.u[1])
        # too much push: the lower edge
        base = _pitch_stroke_pushing(InteractionController(paper), accel, 12.0, 600)
        out = _pitch_stroke_pushing(InteractionController(p), accel, 12.0, 600)
        assert abs(base.u[1]) == pytest.approx(eta * 10.0)  # the paper's edge (11.a)
        if accel > 0.0:  # accelerating at 1 rad/s²: η(|τ_ve| − M̂|q̈|)
            assert abs(out.u[1]) == pytest.approx(eta * (10.0 - inertia), rel=0.02)
        else:
            assert out.u[1] == pytest.approx(base.u[1])
        assert out.u[1] * base.u[1] > 0.0 and not out.free[1]  # resistance, the VE's sign


@settings(max_examples=40, deadline=None)
@given(
    push=st.floats(-60.0, 60.0),
    ve=st.floats(-60.0, 60.0),
    v0=st.floats(-1.0, 1.0),
    accel=st.floats(-20.0, 20.0),
    gain=st.floats(0.0, 5.0),
)
def test_inertia_band_keeps_u_inside_its_widest_band_and_brakes_within_limits(
    push, ve, v0, accel, gain
) -> None:
    p = ControllerParams.paper(inertia_band_gain=(gain, gain, gain))
    c = InteractionController(p)
    tau = jt_times(*Q, ve, ve, ve)  # τ_ve = Jᵀ f_ve at Q
    inertia = _inertias(p)
    for k in range(200):
        v = v0 + accel * k * DT
        out = c.step(DT, Q, (v, v, v), (push, push, push), (ve, ve, ve))
        for j in (0, 1):  # revolute rows: u is the brake effort (linear: u_r enters (12))
            # resistance only (the VE's sign) and below the widest edge the band can have
            assert out.u[j] * tau[j] >= 0.0
            edge = (1.0 + p.eta[j]) * (abs(tau[j]) + gain * inertia[j] * abs(accel))
            assert abs(out.u[j]) <= edge * (1.0 + 1e-9) + 1e-9
        assert all(
            0.0 <= b <= lim
            for b, lim in zip(out.actuator[:3], p.brake_torque_limit_nm, strict=True)
        )


def test_hysteresis_inverse_adds_w_rising_and_takes_it_falling() -> None:
    w = 0.025
    p = ControllerParams.paper(brake_hysteresis_nm=(0.0, w, 0.0))
    comp, ref = InteractionController(p), InteractionController(ControllerParams.paper())

    def brake(c: InteractionController, ve_nm: float) -> float:
        out = c.step(DT, Q, (0.0, 0.5, 0.0), (0.0, 0.0, ve_nm / R), (0.0, 0.0, -ve_nm / R))
        return float(out.actuator[1])  # the user gives exactly the VE force: u = τ_ve

    for level in np.linspace(5.0, 20.0, 50):  # rising
        a, b = brake(comp, level), brake(ref, level)
        assert a == pytest.approx(b + w)
    for level in np.linspace(20.0, 5.0, 50)[5:]:  # falling, past the turn
        a, b = brake(comp, level), brake(ref, level)
        assert a == pytest.approx(b - w)
    comp.reset()  # the compensator belongs to the brake: it survives a reset (still falling)
    assert brake(comp, 5.0) == pytest.approx(brake(ref, 5.0) - w)


def _at_rest_push(c: InteractionController, push_n: float, rdot: float = 0.0, ve: bool = True):
    """r at ``rdot`` (at rest by default), the user pushes ``push_n`` along r, a viscous-like VE
    that asks nothing at that speed (or no VE)."""
    f_ve = (0.0, 0.0, 0.0) if ve else None
    return c.step(DT, Q, (0.0, 0.0, rdot), (push_n, 0.0, 0.0), f_ve)


def test_static_friction_assist_lends_the_motor_to_a_push_at_rest() -> None:
    p = ControllerParams(enable_ramp_s=0.0)
    full = p.static_gain * p.fs_hat_n
    for ve in (True, False):  # with a VE (free mode or not) and in free motion alike
        out = _at_rest_push(InteractionController(p), 6.0, ve=ve)
        assert out.motor_mode and out.f_comp == pytest.approx(full)
        assert out.actuator[3] == pytest.approx(min(p.km_m * full, p.motor_torque_limit_nm))
        pull = _at_rest_push(InteractionController(p), -6.0, ve=ve)
        assert pull.motor_mode and pull.f_comp == pytest.approx(-full)
    # a light push gets its share; sliding at v_s or faster, nothing
    light = _at_rest_push(InteractionController(p), 0.5 * p.static_band_n)
    assert light.f_comp == pytest.approx(0.5 * full)
    half = _at_rest_push(InteractionController(p), 6.0, rdot=0.5 * p.static_speed_mps)
    sliding = _at_rest_push(InteractionController(p), 6.0, rdot=p.static_speed_mps)
    comp = InteractionController(p).step(DT, Q, (0, 0, p.static_speed_mps), (0, 0, 0), (0, 0, 0))
    assert sliding.f_comp == pytest.approx(comp.f_comp)  # only (2): the assist has faded out
    assert half.f_comp > sliding.f_comp
    # off: fs_hat_n = 0 (the paper) and the open loop
    assert _at_rest_push(InteractionController(p.with_changes(fs_hat_n=0.0)), 6.0).f_comp == 0.0
    assert ControllerParams.paper().fs_hat_n == 0.0
    off = _at_rest_push(InteractionController(p.with_changes(mode="off")), 6.0)
    assert off.actuator[3] == 0.0
