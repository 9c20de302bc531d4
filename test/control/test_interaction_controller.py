"""InteractionController: (10)-(12) and (9) against hand values; anti-windup, sign and free-mode
invariants (hypothesis)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.interaction_controller import ControllerOutput, InteractionController
from bam_control.kinematics import attitude, jacobian
from bam_control.params import ControllerParams

P = ControllerParams.paper()
"""The paper's controller (Table III): the hand-computed values below are of its laws."""
Q0 = np.array([0.0, 0.0, 0.5])  # e_r = x, e_θ = y, e_φ = z: Jᵀf = (0.5 f_y, 0.5 f_z, f_x)
ZERO = np.zeros(3)
DT = 0.001


def test_first_step_hand_values_linear_brake() -> None:
    c = InteractionController(P)
    # f_ve = −20 N along x (VE pushes the hand inward), hand pushes 16 N outward.
    out = c.step(DT, Q0, ZERO, [16.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    assert isinstance(out, ControllerOutput)
    # τ_ve = (0, 0, −20), τ_u = (0, 0, 16), e = τ_ve + τ_u = (0, 0, −4)
    np.testing.assert_allclose(out.error, [0.0, 0.0, -4.0])
    # u_r = τ_ve + Kp e = −24 N (integrators 0); band [5, 25] N -> inside, applied as is
    assert out.u_raw[2] == pytest.approx(-24.0) and out.u[2] == pytest.approx(-24.0)
    # yaw, pitch: no VE effort, no user effort -> u·τ_u = 0 >= 0 -> free
    assert out.free == (True, True, False)
    # F_comp (12) = 0 (ṙ = 0) + 0 (φ = 0) − 24; F_comp·F_r = −384 < δ -> brake Kb·24
    assert out.f_comp == pytest.approx(-24.0)
    assert not out.motor_mode
    np.testing.assert_allclose(out.actuator, [0.0, 0.0, 0.0085 * 24.0, 0.0])
    # second step: I_r = Kp·Ki·e·dt = 10·(−4)·0.001 = −0.04 enters u
    out2 = c.step(DT, Q0, ZERO, [16.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    assert out2.u_raw[2] == pytest.approx(-24.04)
    # (states after two updates: 2·(−0.04); S stays 0 inside the band)
    assert c.integrators[0][2] == pytest.approx(-0.08) and c.integrators[1][2] == 0.0


def test_saturation_band_and_e_s_integral() -> None:
    c = InteractionController(P)
    # Hand pushes 38 N against a 20 N VE: e = −20 + 38 = 18 -> u = −20 + 18 = −2: below the band
    # [η, 1+η]·20 = [5, 25] -> brake at the lower edge, e_s = τ_ve − u = −18.
    out = c.step(DT, Q0, ZERO, [38.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    assert out.u_raw[2] == pytest.approx(-2.0) and out.u[2] == pytest.approx(-5.0)
    i_state, s_state = c.integrators
    # I: Kp·Ki·e·dt = +0.18 pushes u further below the band -> frozen (conditional integration)
    assert i_state[2] == 0.0
    assert s_state[2] == pytest.approx(11.0 * DT * (-20.0 + 2.0))
    # Hand pushes 5 N against 20 N: u = −20 − 15 = −35 -> above (1+η)·20 = 25 -> saturated at −25
    c.reset()
    out = c.step(DT, Q0, ZERO, [5.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    assert out.u_raw[2] == pytest.approx(-35.0) and out.u[2] == pytest.approx(-25.0)
    assert c.integrators[1][2] == pytest.approx(11.0 * DT * (-20.0 + 35.0))
    # pitch axis, η = 0.75: u between 0 and η|τ_ve| is raised to the lower edge
    c.reset()
    f_ve = np.array([0.0, 0.0, -20.0])  # τ_ve pitch = r·f_z = −10 N·m
    out = c.step(DT, Q0, ZERO, [0.0, 0.0, 36.0], f_ve)  # τ_u = 18, e = 8, u = −2
    assert out.u_raw[1] == pytest.approx(-2.0)
    assert out.u[1] == pytest.approx(-7.5)  # η·|τ_ve|
    assert out.actuator[1] == pytest.approx(7.5 / 120.0)


def test_command_opposite_to_feed_forward_is_zero() -> None:
    c = InteractionController(P)
    for _ in range(100):  # hand 16 N into 20 N: e = −4, I fills the band up to the edge: I = −1
        c.step(DT, Q0, ZERO, [16.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    assert c.integrators[0][2] == pytest.approx(-1.0)
    # the VE reverses to +0.2 N, the hand barely touches: u = 0.2 + 0.3 − 1 = −0.5 opposes τ_ve
    out = c.step(DT, Q0, ZERO, [0.1, 0.0, 0.0], [0.2, 0.0, 0.0])
    assert out.u_raw[2] == pytest.approx(-0.5)
    assert not out.free[2]  # u·τ_u = −0.05 < 0
    assert out.u[2] == 0.0


def test_motor_mode_with_compensation_hand_values() -> None:
    c = InteractionController(P)
    q = np.array([0.0, 0.3, 0.6])
    qd = np.array([0.0, 0.0, 0.2])
    out = c.step(DT, q, qd, [5.0, 0.0, 0.0], None)  # no VE: free motion, compensation only
    sig = 2.0 / (1.0 + math.exp(-19.72 * 0.2)) - 1.0
    f_comp = 0.704 * 15.81 * sig + 7.59 * 0.2 + 3.56 * 9.81 * math.sin(0.3)
    assert out.f_comp == pytest.approx(f_comp, rel=1e-12)
    assert out.motor_mode  # F_comp·F_r ≈ 5·22.4 >= 3
    np.testing.assert_allclose(out.actuator, [0.0, 0.0, 0.0, 0.002125 * f_comp], rtol=1e-12)
    assert out.free == (True, True, True)
    np.testing.assert_array_equal(out.u, ZERO)
    # motor clamp at 0.13 N·m
    out = c.step(DT, q, [0.0, 0.0, 50.0], [5.0, 0.0, 0.0], None)
    assert out.actuator[3] == pytest.approx(0.13)
    # no user force: F_comp·F_r = 0 < δ -> the brake holds gravity
    out = c.step(DT, q, ZERO, [0.0, 0.0, 0.0], None)
    assert not out.motor_mode
    assert out.actuator[2] == pytest.approx(0.0085 * 3.56 * 9.81 * math.sin(0.3))


def test_revolute_brakes_follow_u_general_pose() -> None:
    c = InteractionController(P)
    q = np.array([0.4, -0.2, 0.8])
    j, a = jacobian(q), attitude(q)
    f_ve = np.array([3.0, -2.0, 1.5])
    tau_ve = j.T @ f_ve
    f_u = a.T @ (-0.9 * f_ve)  # the hand pushes back with 90 % of the VE force
    out = c.step(DT, q, ZERO, f_u, f_ve)
    e = tau_ve + j.T @ a @ f_u
    np.testing.assert_allclose(out.error, e, atol=1e-12)
    np.testing.assert_allclose(out.u_raw, tau_ve + np.array(P.kp) * e, atol=1e-12)
    assert not any(out.free)
    np.testing.assert_allclose(out.actuator[:2], np.abs(out.u[:2]) / 120.0, atol=1e-15)


def test_mode_off_is_open_loop() -> None:
    c = InteractionController(dataclasses.replace(P, mode="off"))
    f_ve = np.array([-30.0, 4.0, -10.0])
    out = c.step(DT, Q0, [0.0, 0.0, 0.3], [10.0, 1.0, 1.0], f_ve)
    # τ_ve = (0.5·4, 0.5·(−10), −30) = (2, −5, −30)
    np.testing.assert_allclose(out.actuator, [2.0 / 120, 5.0 / 120, 0.0085 * 30.0, 0.0])
    np.testing.assert_allclose(out.u, [2.0, -5.0, -30.0])
    assert out.f_comp == 0.0 and not out.motor_mode and out.free == (False, False, False)
    assert c.integrators == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(c.step(DT, Q0, ZERO, ZERO, None).actuator, np.zeros(4))


def test_brake_limits() -> None:
    c = InteractionController(P)
    out = c.step(DT, [0.0, 0.0, 1.0], ZERO, [0.0, -500.0, 0.0], [0.0, 400.0, 0.0])
    assert out.actuator[0] == pytest.approx(1.69)  # 400·1.25/120 = 4.2 N·m clamped


def test_free_mode_enters_and_resets_integrals() -> None:
    c = InteractionController(P)
    f_ve = np.array([-20.0, 0.0, 0.0])
    for _ in range(200):  # hand pushes 18 N into a 20 N VE: integrators build up
        out = c.step(DT, Q0, ZERO, [18.0, 0.0, 0.0], f_ve)
    assert not out.free[2]
    assert c.integrators[0][2] == pytest.approx(-3.0)  # room to the band edge: 25 − 22
    # the hand pulls back (force along the VE's direction): u_r·τ_u,r >= 0 -> free
    out = c.step(DT, Q0, ZERO, [-2.0, 0.0, 0.0], f_ve)
    assert out.free[2] and out.u[2] == 0.0
    assert c.integrators[0][2] == 0.0 and c.integrators[1][2] == 0.0
    # brake off on the linear axis apart from the compensator (ṙ = 0, φ = 0 -> F_comp = 0)
    assert out.f_comp == 0.0 and out.actuator[2] == 0.0
    # pushing again leaves free mode, starting from zero integrators
    out = c.step(DT, Q0, ZERO, [18.0, 0.0, 0.0], f_ve)
    assert not out.free[2] and out.u_raw[2] == pytest.approx(-20.0 - 2.0)


def test_threshold_delays_free_mode() -> None:
    c = InteractionController(dataclasses.replace(P, free_threshold=100.0))
    f_ve = np.array([-20.0, 0.0, 0.0])
    out = c.step(DT, Q0, ZERO, [-2.0, 0.0, 0.0], f_ve)  # u·τ_u = (−20 − 22)·(−2) = 84 < 100
    assert not out.free[2]
    out = c.step(DT, Q0, ZERO, [-5.0, 0.0, 0.0], f_ve)
    assert out.free[2]


def test_gain_change_does_not_jump() -> None:
    a, b = InteractionController(P), InteractionController(P)
    f_ve = np.array([-20.0, 8.0, -6.0])
    f_u = np.array([12.0, -5.0, 4.0])
    for _ in range(300):
        a.step(DT, Q0, ZERO, f_u, f_ve)
        b.step(DT, Q0, ZERO, f_u, f_ve)
    new = P.with_changes(kp=[0.5, 0.8, 0.6], ki=[2.0, 3.0, 4.0], kis=[1.0, 2.4, 2.4])
    b.set_params(new)
    ua = a.step(DT, Q0, ZERO, f_u, f_ve).u_raw
    ub = b.step(DT, Q0, ZERO, f_u, f_ve).u_raw
    np.testing.assert_allclose(ub, ua, atol=1e-12)
    assert b.params is new


def test_non_finite_input_raises_and_keeps_state() -> None:
    c = InteractionController(P)
    c.step(DT, Q0, ZERO, [15.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    before = c.integrators
    for args in (
        (DT, [0.0, math.nan, 0.5], ZERO, ZERO, ZERO),
        (DT, Q0, [0.0, 0.0, math.inf], ZERO, ZERO),
        (DT, Q0, ZERO, [math.nan, 0.0, 0.0], ZERO),
        (DT, Q0, ZERO, ZERO, [0.0, -math.inf, 0.0]),
        (math.nan, Q0, ZERO, ZERO, ZERO),
        (0.0, Q0, ZERO, ZERO, ZERO),
        (DT, [0.0, 0.5], ZERO, ZERO, ZERO),
    ):
        with pytest.raises(ValueError):
            c.step(*args)
    assert c.integrators == before


def test_reset_zeroes_state() -> None:
    c = InteractionController()
    for _ in range(10):
        c.step(DT, Q0, ZERO, [5.0, 0.0, 0.0], [-20.0, 0.0, 0.0])
    c.reset()
    assert c.integrators == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert c.free == (False, False, False)


# --- invariants ---------------------------------------------------------------------------

joint = st.sampled_from([0, 1, 2])


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(
    joint,
    st.floats(5.0, 150.0),  # |VE effort| on the joint
    st.floats(0.0, 0.95),  # the hand saturates at this fraction of it
    st.floats(0.0, 3.0),  # sensor noise SD (N)
    st.sampled_from([0.0005, 0.001, 0.004]),
    st.booleans(),
    st.integers(0, 2**31 - 1),
)
def test_no_windup_when_user_force_saturates(
    j: int, mag: float, frac: float, noise: float, dt: float, negative: bool, seed: int
) -> None:
    """Stuck in a stiff wall (Sec. 3.2): e stays one-signed for 5000 steps; both integrator states
    must stay bounded (pure integration would reach Kp·Ki·|e|·5 s, i.e. hundreds of N)."""
    rng = np.random.default_rng(seed)
    c = InteractionController(P)
    sign = -1.0 if negative else 1.0
    r = 0.5
    # pose q = (0, 0, r): τ_ve = (r f_y, r f_z, f_x), τ_u = (r fu_y, r fu_z, fu_x)
    scale = r if j < 2 else 1.0
    axis = (1, 2, 0)[j]
    f_ve = np.zeros(3)
    f_ve[axis] = sign * mag / scale
    peak = 0.0
    tau_ve = sign * mag
    for _ in range(5000):
        f_u = rng.normal(0.0, noise, 3)
        f_u[axis] += -frac * f_ve[axis]
        out = c.step(dt, [0.0, 0.0, r], ZERO, f_u, f_ve)
        i_state, s_state = c.integrators
        peak = max(peak, abs(i_state[j]), abs(s_state[j]))
        if not out.free[j]:
            assert out.u[j] * tau_ve >= 0.0
    e_max = mag * (1.0 - frac) + 4.0 * noise * scale + 1e-9
    bound = (1.0 + P.eta[j]) * mag + P.kp[j] * e_max + 1.0
    assert peak <= bound, f"integrator wound up to {peak:.1f} (bound {bound:.1f})"
    assert i_state[j] * s_state[j] >= 0.0


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.001, 0.002]))
def test_brake_never_opposes_feed_forward(seed: int, dt: float) -> None:
    """Random poses, VE and hand forces: applied u_i has the sign of (Jᵀf_ve)_i or is 0, stays
    within (1+η)|Jᵀf_ve|_i, brakes are >= 0, free joints have u_i = 0 (11.a, Sec. 3.2)."""
    rng = np.random.default_rng(seed)
    c = InteractionController(P)
    q = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(0.2, 1.2)])
    f_ve = rng.normal(0.0, 30.0, 3)
    for k in range(400):
        if k % 50 == 0:
            f_ve = rng.normal(0.0, 30.0, 3)
            q = q + rng.normal(0.0, 0.05, 3)
        f_u = attitude(q).T @ (-rng.uniform(0.0, 1.5) * f_ve) + rng.normal(0.0, 2.0, 3)
        out = c.step(dt, q, rng.normal(0.0, 0.2, 3), f_u, f_ve)
        tau_ve = jacobian(q).T @ f_ve
        assert np.all(out.actuator[:3] >= 0.0)
        for i in range(3):
            if out.free[i]:
                assert out.u[i] == 0.0
            else:
                assert out.u[i] * tau_ve[i] >= 0.0
                assert abs(out.u[i]) <= (1.0 + P.eta[i]) * abs(tau_ve[i]) + 1e-9
        np.testing.assert_allclose(
            out.actuator[:2],
            np.minimum(np.abs(out.u[:2]) * P.kb_yaw, P.brake_torque_limit_nm[:2]),
            atol=1e-12,
        )


@settings(max_examples=40, deadline=None)
@given(joint, st.floats(5.0, 100.0), st.floats(0.1, 0.9), st.integers(20, 400))
def test_free_mode_entry_resets_integrals(j: int, mag: float, frac: float, n: int) -> None:
    c = InteractionController(P)
    axis = (1, 2, 0)[j]
    f_ve = np.zeros(3)
    f_ve[axis] = -mag
    f_u = np.zeros(3)
    f_u[axis] = frac * mag  # pushing into the VE
    for _ in range(n):
        out = c.step(DT, [0.0, 0.0, 0.5], ZERO, f_u, f_ve)
        assert not out.free[j]
    f_u[axis] = -0.5  # letting go / pulling back along the VE force
    out = c.step(DT, [0.0, 0.0, 0.5], ZERO, f_u, f_ve)
    assert out.free[j]
    assert c.integrators[0][j] == 0.0 and c.integrators[1][j] == 0.0
    assert out.u[j] == 0.0 and (j == 2 or out.actuator[j] == 0.0)
