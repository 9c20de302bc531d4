"""The paper's law (bam_control.force_tracking): ControllerParams.paper() runs no stage and IS the
law (10)/(11) with the free mode, plus (12) and (9); invariants of the law (hypothesis)."""

from __future__ import annotations

import numpy as np
from controller_trajectories import trajectory
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control import force_tracking
from bam_control.band_modifiers import gain_table
from bam_control.friction import linear_axis_total
from bam_control.hybrid_switch import HybridSwitch
from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import jt_a_times, jt_times
from bam_control.params import ControllerParams

STAGES = (
    "inertia feed-forward",
    "static-friction assist",
    "inertia band",
    "gain schedule",
    "filtered release",
    "free-mode gate",
    "brake-gain observer",
    "hysteresis compensation",
    "open-loop fallback",
    "enable ramp",
)


def test_paper_params_run_no_stage_and_the_defaults_run_theirs() -> None:
    assert InteractionController(ControllerParams.paper()).stages == ()
    defaults = InteractionController(ControllerParams()).stages
    assert set(defaults) <= set(STAGES)
    assert "inertia band" in defaults and "brake-gain observer" in defaults
    assert "open-loop fallback" in defaults
    ramping = InteractionController(ControllerParams.paper())
    ramping.start_ramp()
    assert ramping.stages == ("enable ramp",)


def _paper_step(p: ControllerParams, state, dt, q, qd, f_u, f_ve):
    """The bare law + (12) + (9) + Kb, as docs/CONTROLLER.md's "One period" says for no stage."""
    th, ph, r = q
    ff = jt_times(th, ph, r, *(f_ve if f_ve is not None else (0.0, 0.0, 0.0)))
    tu = jt_a_times(ph, r, *f_u)
    if f_ve is None:
        state, u, free = force_tracking.ForceTrackingState(), (0.0, 0.0, 0.0), (True,) * 3
    else:
        state, out = force_tracking.step(state, ff, tu, gain_table(p), dt, p.free_threshold)
        u, free = out.u, out.free
    f_comp = linear_axis_total(
        qd[2], ph, u[2], p.fc_hat_n, p.b_hat_nspm, p.alpha_spm, p.kc, p.mass_kg, p.gravity_mps2
    )
    lim = p.brake_torque_limit_nm
    switch = HybridSwitch(p.delta, p.km_m, p.kb_linear_m, p.motor_torque_limit_nm, lim[2])
    motor, b2, motor_mode = switch(f_comp, f_u[0])
    b0 = min(p.kb_yaw * abs(u[0]), lim[0])
    b1 = min(p.kb_pitch * abs(u[1]), lim[1])
    return state, [b0, b1, b2, motor], u, free, motor_mode, f_comp


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dt=st.sampled_from([0.0005, 0.001, 0.002]),
    kp=st.floats(0.0, 8.0),
    ki=st.floats(0.0, 40.0),
    extra_kis=st.floats(0.0, 100.0),
    eta=st.floats(0.0, 1.0),
)
def test_paper_params_are_the_bare_law_bit_for_bit(seed, dt, kp, ki, extra_kis, eta) -> None:
    p = ControllerParams.paper(
        kp=(kp, 1.0, kp),
        ki=(ki, 5.0, ki),
        kis=(kp * ki + extra_kis, 6.0, kp * ki + extra_kis),
        eta=(eta, 0.75, eta),
    )
    ctrl = InteractionController(p)
    state = force_tracking.ForceTrackingState()
    for q, qd, f_u, f_ve in trajectory(seed, 150, dt):
        got = ctrl.step_lists(dt, q, qd, f_u, f_ve)
        state, act, u, free, motor_mode, f_comp = _paper_step(p, state, dt, q, qd, f_u, f_ve)
        assert got.actuator == act
        assert tuple(got.u) == tuple(u) and got.free == free
        assert got.motor_mode == motor_mode and got.f_comp == f_comp
        assert ctrl.integrators == (state.integral, state.saturation)


@settings(max_examples=200, deadline=None)
@given(
    u=st.floats(-50, 50),
    f=st.floats(-30, 30),
    e=st.floats(-30, 30),
    integral=st.floats(-20, 20),
    kp_ki=st.floats(0, 400),
    kis=st.floats(0, 2000),
    eta=st.floats(0, 1),
)
def test_track_keeps_the_brake_in_the_band_and_the_integrators_sign_consistent(
    u: float, f: float, e: float, integral: float, kp_ki: float, kis: float, eta: float
) -> None:
    saturation = abs(integral) * 0.5 * (1.0 if integral >= 0.0 else -1.0)  # I·S ≥ 0 before
    lo, hi = force_tracking.paper_band(abs(f), eta)
    u_app, i_new, s_new = force_tracking.track(
        u, f, e, integral, saturation, kp_ki, kis, lo, hi, 0.001
    )
    if f == 0.0:
        assert u_app == 0.0
    else:
        s = u_app * np.sign(f)
        assert u_app == 0.0 or lo <= s <= hi  # a brake: inside the band, or released
        assert s >= 0.0  # never opposite to the feed-forward
    assert i_new * s_new >= 0.0  # the bookkeeping keeps I·S ≥ 0
    # inside the band the Ki increment alone never takes u across an edge (u depends on I + S)
    if f != 0.0 and lo <= u * np.sign(f) <= hi:
        u_next = u + (i_new + s_new) - (integral + saturation)
        assert lo - 1e-9 <= u_next * np.sign(f) <= hi + 1e-9
