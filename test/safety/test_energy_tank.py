"""The driver's energy tank (issue #19): what it charges the motor with, and that it never falls
below 0 — enforced before the energy leaves, on the guard alone and in closed-loop sessions.

The closed-loop tests compare the guard's figures with the simulated plant's exact ledger: the
simulator knows the motor's true work.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bam_control.friction import friction_power, gravity_compensation, motor_force_beyond_hold
from bam_driver.passivity_guard import GuardParams, PassivityGuard
from bam_experiments.sweep import GRID

DT = 1e-3
GP = GuardParams()
KM = GP.km_m

_state = st.tuples(
    st.floats(-0.2, 0.2, allow_nan=False),  # commanded motor torque (N·m; ±94 N at the belt)
    st.floats(-2.0, 2.0, allow_nan=False),  # measured ṙ (m/s)
    st.floats(-0.8, 0.8, allow_nan=False),  # φ (rad)
    st.one_of(st.just(0.0), st.floats(-60.0, 60.0, allow_nan=False)),  # the push F_r (N)
)
_params = st.builds(
    lambda cap, initial, low, sigma2, bfrac: GuardParams(
        tank_max_j=cap,
        tank_initial_j=initial * cap,
        tank_low_j=low * cap,
        sigma2_n2=sigma2,
        dissipation_b_fraction=bfrac,
    ),
    st.floats(1e-3, 5.0),
    st.floats(0.0, 1.0),
    st.floats(1e-3, 1.0),
    st.sampled_from([5.47, 60.0]),  # Table I, or F_low ≈ 0: almost no credit
    st.sampled_from([0.0, 0.8]),
)


@settings(max_examples=200, deadline=None)
@given(params=_params, steps=st.lists(_state, min_size=1, max_size=300))
def test_the_tank_never_falls_below_zero_whatever_is_commanded(params, steps) -> None:
    """Any command sequence, any state, any tank size: after every period the level is in
    [0, capacity], the applied force inside the envelope, and the level moved by exactly the
    certain dissipation minus the power beyond the hold of the force that was applied (the cap
    acted before the energy left: nothing was counted after and then forgiven)."""
    guard = PassivityGuard(params)
    st_ = guard.state
    f_low, b_low = params.f_low_n, params.dissipation_b_fraction * params.b_hat_nspm
    for torque, rdot, phi, push in steps:
        before = st_.tank_level_j
        lo, hi = guard.envelope_n(rdot, phi, push)
        force = guard.filter(DT, torque, rdot, phi, push) / KM
        assert lo - 1e-9 <= force <= hi + 1e-9
        assert 0.0 <= st_.tank_level_j <= params.tank_max_j
        hold = gravity_compensation(phi, params.mass_kg, params.gravity_mps2)
        power = motor_force_beyond_hold(force, hold) * rdot
        credit = friction_power(rdot, f_low, b_low, params.alpha_spm)
        # the power that left fits in what the tank held plus this period's dissipation
        assert power * DT <= before + credit * DT + 1e-12
        expected = min(params.tank_max_j, before + (credit - power) * DT)
        assert st_.tank_level_j == pytest.approx(max(0.0, expected), abs=1e-12)
    assert st_.tank_min_j >= 0.0


@settings(max_examples=100, deadline=None)
@given(steps=st.lists(_state, min_size=1, max_size=200))
def test_a_motor_inside_the_hold_band_costs_the_tank_nothing(steps) -> None:
    """The motor off, or holding part of the weight (between 0 and m g sin φ), however the
    carriage slides: gravity's work is not the motor's, the level only ever rises (credits) and
    nothing is clamped. The old charge ``(F_m − m g sin φ)·ṙ`` drained the tank on every
    descent while the brake held the carriage (the pitch demo's tank went to −3.2 J)."""
    guard = PassivityGuard()
    for share, rdot, phi, _ in steps:
        hold = guard.gravity_force_n(phi)
        torque = abs(share) * 5.0 * hold * KM  # 0 … 1 × the hold, same sign
        torque = math.copysign(min(abs(torque), abs(hold) * KM), hold)
        before = guard.state.tank_level_j
        guard.filter(DT, torque, rdot, phi)
        assert guard.state.tank_level_j >= before
    # (a force exactly at the hold, through τ/Km and back, can land an ulp beyond it)
    assert guard.state.clamped == 0 and abs(guard.state.net_motor_j) < 1e-12


@pytest.mark.parametrize("low_j", [0.25, 1e-6])
def test_at_an_empty_tank_only_the_gravity_band_is_left(low_j) -> None:
    """No credit (F̂c − 2σ ≤ 0, no viscous credit) and a controller that keeps compensating along
    the motion: the tank drains towards 0 — through the soft landing below ``tank_low_j``, or,
    with a low level of 1 µJ, straight into the cap — never past it; then the motor may hold
    gravity and nothing more, and the refused compensation is counted as withheld."""
    guard = PassivityGuard(
        GuardParams(sigma2_n2=70.0, dissipation_b_fraction=0.0, tank_low_j=low_j)
    )
    phi, rdot = 0.3, 0.4
    hold = guard.gravity_force_n(phi)
    ask = (hold + 10.0) * KM
    for _ in range(5000):
        out = guard.filter(DT, ask, rdot, phi)
    st_ = guard.state
    assert st_.credited_j == 0.0
    assert st_.tank_min_j >= 0.0 and st_.tank_level_j < 1e-9
    assert out / KM == pytest.approx(hold, abs=1e-6)
    assert st_.tank_limited > 0 and st_.withheld_j > 0.0
    # what left beyond the hold is what the tank had to begin with, not a joule more
    assert st_.net_motor_j == pytest.approx(GuardParams().tank_initial_j, abs=1e-9)


def test_a_disabled_guard_passes_the_command_and_still_accounts_it() -> None:
    """guard.enabled false: no envelope and no cap (the tank's level shows how far below 0 the
    unguarded motor drew); the figures keep counting for the audit."""
    guard = PassivityGuard(GuardParams(enabled=False, sigma2_n2=60.0, dissipation_b_fraction=0.0))
    for _ in range(2000):
        assert guard.filter(DT, 0.1, 0.5, 0.0) == 0.1
    st_ = guard.state
    assert st_.clamped == 0 and st_.tank_level_j < 0.0
    assert st_.net_motor_j == pytest.approx(0.1 / KM * 0.5 * 2000 * DT)


# ---------------------------------------------------------------- closed loop, against the plant


def _true_work(trace) -> tuple[float, float]:
    """The plant's motor work over the trace (its ledger) and the same work beyond the hold the
    motor provided, at the true displacements (the guard's definition, at the guard's mass)."""
    from bam_experiments.closed_loop import Trace

    col = Trace.ENERGY_COLUMNS.index("motor")
    force = trace.applied[1:, 3] / KM
    dr = np.diff(trace.q[:, 2])
    hold = gravity_compensation(trace.q[:-1, 1], GP.mass_kg, GP.gravity_mps2)
    beyond = float(np.sum(motor_force_beyond_hold(force, hold) * dr))
    return float(trace.energy[-1, col] - trace.energy[0, col]), beyond


def _close(guard_j: float, true_j: float) -> bool:
    """Within 0.1 J or 5 % (issue #19)."""
    return abs(guard_j - true_j) <= max(0.1, 0.05 * abs(true_j))


@pytest.mark.slow
@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    trial=st.sampled_from(
        [("viscous", "pitch"), ("coulomb", "pitch"), ("viscous", "linear"), ("coulomb", "linear")]
    ),
    control=st.sampled_from(["on", "off"]),
    cell=st.integers(0, len(GRID) - 1),
    stiffness=st.floats(0.5, 2.0),
    delay_s=st.sampled_from([0.08, 0.12, 0.2]),
    seed=st.integers(0, 1000),
)
def test_random_sessions_keep_the_tank_above_zero_and_agree_with_the_plant(
    trial, control, cell, stiffness, delay_s, seed
) -> None:
    """Random sessions on both axes (trial, control, a sweep cell's plant deviation, the
    operator's stiffness and delay, seed): the tank never below 0, and the guard's figures equal
    the plant's truth within 0.1 J or 5 %: the motor's whole work, and its work beyond the hold."""
    import dataclasses

    from bam_experiments.protocols import load_config, run_trial
    from bam_experiments.sweep import apply_cell

    cfg = apply_cell(load_config(), GRID[cell])
    op = cfg.sim.operator
    op = dataclasses.replace(
        op, stiffness_Npm=op.stiffness_Npm * stiffness, reaction_delay_s=delay_s
    )
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, operator=op))
    res = run_trial(cfg, trial[0], trial[1], control, seed, duration_s=6.0)
    g = res.trace.guard
    assert g is not None and g.tank_min_j >= 0.0 and g.tank_level_j >= 0.0
    whole, beyond = _true_work(res.trace)
    assert _close(g.motor_work_j, whole), (g.motor_work_j, whole)
    assert _close(g.net_motor_j, beyond), (g.net_motor_j, beyond)


@pytest.mark.slow
@pytest.mark.parametrize("field", ["viscous", "coulomb"])
@pytest.mark.parametrize("control", ["off", "on"])
def test_pitch_trials_clamp_nothing(field, control) -> None:
    """The paper's pitch trials (seed 0, full length): the carriage slides a little under the
    brake as φ swings, and gravity's work there is not charged to the motor, so the tank clamps
    nothing and never nears its low level; the guard's motor work is the plant's."""
    from bam_experiments.protocols import load_config, run_trial

    res = run_trial(load_config(), field, "pitch", control, 0)
    g = res.trace.guard
    assert g is not None
    assert g.clamped == 0 and g.tank_limited == 0 and g.withheld_j == 0.0
    assert g.tank_min_j >= GP.tank_initial_j - 1e-9
    whole, beyond = _true_work(res.trace)
    assert _close(g.motor_work_j, whole) and _close(g.net_motor_j, beyond)
