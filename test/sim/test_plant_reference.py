"""Differential tests: the fast plant (:mod:`bam_sim.plant`, :mod:`bam_sim.joint_friction`)
against the plain reference of ``reference_plant.py`` on random trajectories.

Tolerance: 1e-12 relative (to the larger of 1 and the compared vector's magnitude, in SI units),
not bit-exact, because the reference evaluates the same physics in another order: M(q), Jᵀ f
and the impulse as numpy matrix products, the brakes' static curve with ``logaddexp``, Newton's
derivative as sech² instead of 1 − tanh². Each of these differs by rounding (~1e-16 relative;
the largest difference seen is ~4e-14 in SI units); the stick/slip and end-stop decisions are
continuous at their thresholds (Karnopp's v' tends to 0 there), so rounding does not grow into a
different trajectory, except at the linear axis' dead-band edges (a 1 mm/s jump), which a random
state meets within rounding with negligible probability. The one approximation of the
fast code, the Newton stopping rule of model (1)'s sliding root, is modelled by the reference
(``exact_root=False``) and bounded against the exact root in its own test below.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_plant import (
    ReferencePlant,
    linear_karnopp,
    revolute_karnopp,
    sliding_speed_exact,
    solve_joint,
)

from bam_sim.joint_friction import (
    linear_karnopp as fast_linear_karnopp,
)
from bam_sim.joint_friction import (
    revolute_karnopp as fast_revolute_karnopp,
)
from bam_sim.joint_friction import (
    solve_linear_joint,
    solve_revolute_joint,
)
from bam_sim.params import BrakeParams, MotorParams, PlantParams
from bam_sim.plant import SimulatedBAM

RTOL = 1e-12


def close(fast: object, ref: object, what: str) -> None:
    a, b = np.atleast_1d(np.asarray(fast, dtype=float)), np.atleast_1d(np.asarray(ref, dtype=float))
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def fl(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def log_fl(lo: float, hi: float) -> st.SearchStrategy[float]:
    return fl(math.log(lo), math.log(hi)).map(math.exp)


@st.composite
def plant_params(draw: st.DrawFn) -> PlantParams:
    """Plant parameters inside their spec ranges (a physical sub-range where a spec bound is
    decades away: masses, stiffnesses)."""
    brake = BrakeParams(
        torque_per_amp_NmpA=draw(fl(0.5, 20.0)),
        threshold_current_A=draw(fl(0.0, 0.1)),
        knee_width_A=draw(fl(0.001, 0.05)),
        saturation_torque_nm=draw(fl(0.5, 5.0)),
        hysteresis_A=draw(fl(0.0, 0.1)),
        hysteresis_plays=draw(st.integers(1, 6)),
        time_constant_s=draw(fl(0.015, 0.025)),
        residual_drag_nm=draw(fl(0.0, 0.05)),
        torque_scale=tuple(draw(fl(0.05, 2.0)) for _ in range(3)),  # type: ignore[arg-type]
    )
    motor = MotorParams(
        torque_limit_nm=draw(fl(0.01, 0.5)),
        electrical_time_constant_s=draw(st.sampled_from([0.0, 0.0003]) | fl(0.0, 0.01)),
    )
    return PlantParams(
        linear_mass_kg=draw(log_fl(0.3, 30.0)),
        moving_mass_kg=draw(fl(0.0, 20.0)),
        yaw_inertia0_kgm2=draw(log_fl(0.05, 5.0)),
        pitch_inertia0_kgm2=draw(log_fl(0.05, 5.0)),
        coulomb_friction=(draw(fl(0.0, 1.99)), draw(fl(0.0, 1.99)), draw(fl(0.0, 100.0))),
        viscous_friction=(draw(fl(0.0, 2.0)), draw(fl(0.0, 2.0)), draw(fl(0.0, 50.0))),
        friction_alpha_spm=draw(log_fl(0.5, 200.0)),
        linear_static_friction_ratio=draw(fl(0.0, 1.0)),
        linear_friction_noise_var_N2=draw(fl(0.0, 50.0)),
        linear_friction_noise_cutoff_hz=draw(log_fl(0.5, 200.0)),
        gravity_mps2=draw(fl(0.0, 20.0)),
        pitch_balance_moment_kgm=draw(fl(-0.5, 0.5)),
        pitch_balance_mass_kg=draw(fl(-1.0, 1.0)),
        pitch_balance_stiffness_Nmprad=draw(fl(-10.0, 10.0)),
        stop_stiffness=tuple(draw(log_fl(1e3, 1e6)) for _ in range(3)),  # type: ignore[arg-type]
        stop_damping=tuple(draw(fl(0.0, 1000.0)) for _ in range(3)),  # type: ignore[arg-type]
        max_substep_s=draw(fl(1e-4, 1e-3)),
        brake=brake,
        motor=motor,
    )


step_inputs = st.tuples(
    st.sampled_from([0.001, 0.0005]) | fl(1e-4, 3e-3),  # dt (s)
    st.tuples(fl(0.0, 0.7), fl(0.0, 0.7), fl(0.0, 0.7), fl(-0.6, 0.6)),  # A, A, A, N·m
    st.tuples(fl(-150.0, 150.0), fl(-150.0, 150.0), fl(-150.0, 150.0)),  # f_hand (N)
)


def compare(fast: SimulatedBAM, ref: ReferencePlant, k: int) -> None:
    close(fast.q, ref.q, f"q after step {k}")
    close(fast.qd, ref.v, f"qd after step {k}")
    close(fast.motor_torque_nm, ref.motor_tau_nm, "motor torque")
    close(fast.brake_capacities_nm(), ref.brakes.capacities_nm(), "brake capacities")
    close(fast.friction_noise_N, ref.noise_N, "friction noise w")
    e, w = fast.energy(), ref.works
    works_fast = [
        e.work_motor_J,
        e.work_brakes_J,
        e.work_friction_J,
        e.work_gravity_J,
        e.work_balance_J,
        e.work_hand_J,
        e.work_end_stops_J,
        e.work_numerical_J,
    ]
    works_ref = [
        w.motor,
        w.brakes,
        w.friction,
        w.gravity,
        w.balance,
        w.hand,
        w.end_stops,
        w.numerical,
    ]
    energies_ref = [
        ref.kinetic_energy_J(),
        ref.kinetic0_J,
        ref.stop_potential_J(),
        ref.balance_potential_J(),
    ]
    energies_fast = [e.kinetic_J, e.kinetic0_J, e.stop_potential_J, e.balance_potential_J]
    # the works and energies on one scale: each is a sum of many terms of that size
    scale = max(1.0, float(np.sum(np.abs(works_ref))), *np.abs(energies_ref))
    np.testing.assert_allclose(works_fast, works_ref, rtol=RTOL, atol=RTOL * scale)
    np.testing.assert_allclose(energies_fast, energies_ref, rtol=RTOL, atol=RTOL * scale)


@settings(max_examples=25, deadline=None)
@given(
    params=plant_params(),
    frac=st.tuples(fl(-0.02, 1.02), fl(-0.02, 1.02), fl(-0.02, 1.02)),
    qd0=st.tuples(fl(-3.0, 3.0), fl(-3.0, 3.0), fl(-2.0, 2.0)),
    steps=st.lists(step_inputs, min_size=1, max_size=25),
    seed=st.integers(0, 2**32 - 1),
)
def test_random_trajectories_agree_with_the_reference(params, frac, qd0, steps, seed) -> None:
    """Random parameters, state (end stops penetrated too), commands (beyond the amplifier and
    motor limits too), hand forces and dt: after every step the fast plant's state, actuators,
    noise and every entry of its energy ledger agree with the reference's."""
    lo, hi = np.array(params.q_min), np.array(params.q_max)
    q0 = np.clip(lo + np.array(frac) * (hi - lo), [-math.pi, -1.5, 0.01], [math.pi, 1.5, 4.9])
    fast = SimulatedBAM(params, seed=seed, q0=q0, qd0=qd0)
    ref = ReferencePlant(params, seed=seed, q0=q0, qd0=np.array(qd0))
    compare(fast, ref, 0)
    for k, (dt, cmd, f_hand) in enumerate(steps, start=1):
        fast.step(dt, list(cmd), list(f_hand))
        ref.step(dt, np.array(cmd), np.array(f_hand))
        compare(fast, ref, k)


@settings(max_examples=3, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), push=fl(0.0, 1.0), brake=fl(0.0, 0.3))
def test_default_plant_under_a_sustained_push_agrees(seed, push, brake) -> None:
    """The defaults over 300 ms with a constant push along r and the linear brake: sticking,
    breakaway and long slides with model (1) (the fast sliding the Newton rule matters in)."""
    params = PlantParams()
    fast = SimulatedBAM(params, seed=seed)
    ref = ReferencePlant(params, seed=seed)
    f_hand = [120.0 * push, 0.0, 0.0]
    cmd = [0.0, 0.0, brake, 0.05]
    for k in range(1, 301):
        fast.step(0.001, cmd, f_hand)
        ref.step(0.001, np.array(cmd), np.array(f_hand))
        compare(fast, ref, k)


# --------------------------------------------------------------------------- joint level
impulses = fl(-5.0, 5.0) | st.sampled_from([0.0, 1e-3, -1e-3])


@settings(max_examples=300, deadline=None)
@given(
    imp=impulses,
    M=log_fl(0.05, 10.0),
    h=fl(1e-4, 1e-3),
    b=fl(0.0, 2.0),
    C=fl(0.0, 300.0) | st.just(0.0),
    q=fl(-1.7, 1.7),
    k=log_fl(1e3, 1e6),
    d=fl(0.0, 1000.0),
)
def test_revolute_joint_matches_the_reference(imp, M, h, b, C, q, k, d) -> None:
    """Karnopp friction and the end stops of a revolute joint: exact (the same formula)."""
    assert fast_revolute_karnopp(imp, M + h * b, h, C) == revolute_karnopp(imp, M + h * b, h, C)
    ref = solve_joint(
        lambda P, K: revolute_karnopp(P, K, h, C), imp, M, b, h, q, -1.5708, 1.5708, k, d
    )
    v, f, stop = solve_revolute_joint(M, imp, h, b, C, q, -1.5708, 1.5708, k, d)
    close([v, f, stop], [ref.v, ref.coulomb, ref.stop], "revolute joint")
    if -1.5708 <= q <= 1.5708 and stop == 0.0:
        assert v * imp >= 0.0  # friction never reverses the joint ...
        if abs(imp) <= h * C:
            assert v == 0.0  # ... and sticks it exactly when it can absorb the impulse


linear_cases = st.fixed_dictionaries(
    {
        "imp": impulses,
        "M": log_fl(0.3, 30.0),
        "h": fl(1e-4, 1e-3),
        "b": fl(0.0, 50.0),
        "Cs": fl(0.0, 100.0),
        "Cb": fl(0.0, 300.0) | st.just(0.0),
        "a": log_fl(0.25, 100.0),
        "v_prev": fl(-2.0, 2.0) | st.sampled_from([0.0, 9.99e-4, -1e-3]),
        "s": fl(0.0, 1.0),
    }
)


@settings(max_examples=120, deadline=None)
@given(c=linear_cases, q=fl(0.2, 1.3), k=log_fl(1e3, 1e6), d=fl(0.0, 1000.0))
def test_linear_joint_matches_the_reference(c, q, k, d) -> None:
    """Model (1), the stick test and the end stops of the linear joint."""
    h, s, a, vp = c["h"], c["s"], c["a"], c["v_prev"]

    def ref_solve(P: float, K: float) -> tuple[float, float, float]:
        return linear_karnopp(P, K, h, c["Cs"], c["Cb"], a, vp, s)

    ref = solve_joint(ref_solve, c["imp"], c["M"], c["b"], h, q, 0.25, 1.25, k, d)
    fast = solve_linear_joint(
        c["M"], c["imp"], h, c["b"], c["Cs"], c["Cb"], a, vp, s, q, 0.25, 1.25, k, d
    )
    close(fast, [ref.v, ref.coulomb, ref.brake, ref.stop], "linear joint")
    if fast[3] == 0.0:
        assert fast[0] * c["imp"] >= 0.0  # without a stop force, friction never reverses it


@settings(max_examples=400, deadline=None)
@given(c=linear_cases)
def test_linear_sliding_speed_is_within_the_newton_rule_bound_of_the_root(c) -> None:
    """The plant's sliding speed against the exact root u* of model (1)'s implicit equation: to
    rounding when Newton starts below u*; when it starts above (fast sliding), one step, short
    of u* by at most |g''|max e0² / (2K), |g''|max = h Cs a² 4/(3√3), e0 = u0 − u*."""
    imp, h, Cs, Cb, a, s = c["imp"], c["h"], c["Cs"], c["Cb"], c["a"], c["s"]
    K = c["M"] + h * c["b"]
    v, f_coul, f_brake = fast_linear_karnopp(imp, K, h, Cs, Cb, a, c["v_prev"], s)
    if v == 0.0:
        return  # stuck: the exact case is the revolute one (see the trajectory tests)
    u_star = sliding_speed_exact(abs(imp), K, h, Cs, Cb, a)
    u0 = max((abs(imp) - h * (s * Cs + Cb)) / K, 0.0)
    e0 = u0 - u_star
    bound = 1e-12 * (1.0 + u_star)
    if e0 > 0.0:
        bound += 0.5 * h * Cs * a * a * (4.0 / (3.0 * math.sqrt(3.0))) * e0 * e0 / K
    assert abs(abs(v) - u_star) <= bound
    assert math.copysign(1.0, v) == math.copysign(1.0, imp)
    assert f_coul == -math.copysign(Cs * math.tanh(a * abs(v)), imp)
    assert f_brake == -math.copysign(Cb, imp)


def test_the_defaults_meet_the_newton_shortfall_and_it_is_small() -> None:
    """At the defaults a fast slide (0.5 m/s) starts Newton above the root: the plant's speed is
    short of the root, by less than 1e-7 relative (the documented approximation)."""
    p = PlantParams()
    h, K = 0.0005, p.linear_mass_kg + 0.0005 * p.viscous_friction[2]
    Cs, a, s = p.coulomb_friction[2], 0.5 * p.friction_alpha_spm, p.linear_static_friction_ratio
    imp = K * 0.5 + h * Cs * math.tanh(a * 0.5)
    v, _, _ = fast_linear_karnopp(imp, K, h, Cs, 0.0, a, 0.5, s)
    u_star = sliding_speed_exact(imp, K, h, Cs, 0.0, a)
    assert 0.0 < u_star - v < 1e-7 * u_star


def test_the_reference_draws_the_seeded_noise_stream() -> None:
    """The reference draws the plant's noise stream: same seed, same trajectory; another seed,
    another (the comparison above would otherwise pass for a noise-free plant only)."""
    params = dataclasses.replace(PlantParams(), linear_friction_noise_cutoff_hz=50.0)
    runs = []
    for seed in (5, 5, 6):
        ref = ReferencePlant(params, seed=seed, qd0=np.array([0.0, 0.0, 0.4]))
        for _ in range(50):
            ref.step(0.001, np.zeros(4), np.zeros(3))
        runs.append(ref.q[2])
    assert runs[0] == runs[1] != runs[2]
