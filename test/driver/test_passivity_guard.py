"""The driver's passivity guard and energy tank: invariants, and a hostile motor on the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_driver.driver_params import load_driver_params
from bam_driver.passivity_guard import GuardParams, PassivityGuard
from bam_sim.params import load_sim_params
from bam_sim.plant import SimulatedBAM

KM = GuardParams().km_m
finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(
    torque=st.floats(-10, 10, allow_nan=False),
    rdot=st.floats(-2, 2, allow_nan=False),
    phi=st.floats(-0.7, 0.7, allow_nan=False),
    push=st.one_of(st.just(0.0), st.floats(-100, 100, allow_nan=False)),
)
def test_output_always_inside_the_envelope(torque, rdot, phi, push):
    guard = PassivityGuard()
    lo, hi = guard.envelope_n(rdot, phi, push)
    out = guard.filter(1e-3, torque, rdot, phi, push) / KM
    assert lo - 1e-9 <= out <= hi + 1e-9
    fg = guard.gravity_force_n(phi)
    p = guard.params
    # Never more than the gravity hold plus the compensator at the bound along the motion and
    # the static assist near rest, and the guard never makes a command: a motor that is off
    # stays off.
    static = p.static_gain_max * p.fs_hat_n if abs(rdot) < p.static_speed_mps else 0.0
    assert abs(out) <= abs(fg) + p.kc_max * p.fc_hat_n + p.b_hat_nspm * abs(rdot) + static + 1e-9
    if out * torque < 0:
        raise AssertionError("the guard reversed the command")
    assert abs(out) <= abs(torque / KM) + 1e-9
    assert PassivityGuard().filter(1e-3, 0.0, rdot, phi, push) == 0.0
    if abs(rdot) < 1e-12:  # at rest: beyond the gravity hold only along the push
        assert (out - fg) * push >= -1e-9 or abs(out) <= abs(fg) + 1e-9


def test_at_rest_at_most_the_gravity_hold_passes():
    guard = PassivityGuard()
    phi = 0.4
    out = guard.filter(1e-3, 0.13, 0.0, phi)
    assert out == pytest.approx(KM * 3.56 * 9.81 * math.sin(phi))
    assert guard.state.clamped == 1
    assert guard.filter(1e-3, -0.05, 0.0, phi) == 0.0  # pulling the carriage down: not allowed
    assert guard.filter(1e-3, 0.01, 0.0, phi) == 0.01  # less than the hold: allowed


def test_at_rest_a_measured_push_is_lent_the_static_assist_and_nothing_more():
    p = GuardParams()
    full = p.static_gain_max * p.fs_hat_n
    phi = 0.2
    fg = 3.56 * 9.81 * math.sin(phi)
    guard = PassivityGuard()
    # a push of 5 N outward: up to the hold + K_s·F̂s outward, and not inward beyond 0
    assert guard.filter(1e-3, 0.13, 0.0, phi, 5.0) == pytest.approx(KM * (fg + full))
    assert guard.filter(1e-3, -0.13, 0.0, phi, 5.0) == 0.0
    # inward push: the envelope goes below the hold by the assist, inward
    lo, hi = guard.envelope_n(0.0, phi, -5.0)
    assert lo == pytest.approx(min(0.0, fg - full)) and hi == pytest.approx(fg)
    # a light push gets its share; sliding at v_s or faster, only (2) is left
    assert guard.envelope_n(0.0, 0.0, 0.5 * p.static_band_n)[1] == pytest.approx(0.5 * full)
    moving = guard.envelope_n(p.static_speed_mps, 0.0, 5.0)
    assert moving == guard.envelope_n(p.static_speed_mps, 0.0, 0.0)
    # F̂s = 0: the gravity hold only, as without a push
    off = PassivityGuard(GuardParams(fs_hat_n=0.0))
    assert off.envelope_n(0.0, phi, 5.0) == off.envelope_n(0.0, phi, 0.0)
    assert guard.filter(1e-3, 0.01, 0.0, phi, math.nan) == 0.0  # a non-finite push: motor off


def test_a_valid_compensation_passes_unchanged():
    guard = PassivityGuard()
    rdot, phi = 0.2, 0.1
    p = guard.params
    gravity = 3.56 * 9.81 * math.sin(phi)
    f = 0.5 * p.kc_max * p.fc_hat_n * math.tanh(0.5 * p.alpha_spm * rdot) + gravity
    assert guard.filter(1e-3, KM * f, rdot, phi) == pytest.approx(KM * f)
    assert guard.state.clamped == 0


def test_non_finite_input_gives_zero_torque():
    guard = PassivityGuard()
    assert guard.filter(1e-3, math.nan, 0.1, 0.0) == 0.0
    assert guard.filter(1e-3, 0.01, math.inf, 0.0) == 0.0
    assert guard.state.clamped == 2


def test_tank_empties_under_sustained_injection_and_scales_compensation_down():
    guard = PassivityGuard(
        GuardParams(tank_initial_j=0.5, tank_low_j=0.5, dissipation_b_fraction=0.0, sigma2_n2=60.0)
    )
    # F_low = 15.81 - 2·7.75 < 0.4 N: almost no credit; full compensation drains the tank.
    rdot = 0.3
    for _ in range(5000):
        guard.filter(1e-3, 0.13, rdot, 0.0)
    assert guard.state.tank_level_j < 0.05
    assert guard.state.tank_min_j == guard.state.tank_level_j  # every cycle counted
    _lo, hi = guard.envelope_n(rdot, 0.0)
    assert hi < 0.2 * guard.params.kc_max * guard.params.fc_hat_n
    assert guard.state.tank_limited > 0
    assert guard.state.injected_j <= 0.5 + guard.state.credited_j + 1e-6
    low = guard.state.tank_min_j
    for _ in range(2000):  # moving with the motor off: the tank is charged again
        guard.filter(1e-3, 0.0, rdot, 0.0)
    assert guard.state.tank_level_j > low + 0.001 and guard.state.tank_min_j == low


def test_invalid_parameters_raise_with_reason():
    with pytest.raises(ValueError, match=r"kc_max: must be in \[0, 1\], got 1\.2"):
        GuardParams(kc_max=1.2)
    with pytest.raises(ValueError, match=r"dissipation_b_fraction: must be in \[0, 1\]"):
        GuardParams(dissipation_b_fraction=1.5)  # the tank's dissipation is an under-estimate
    with pytest.raises(ValueError, match="tank_initial_j"):
        GuardParams(tank_initial_j=5.0)
    with pytest.raises(ValueError, match=r"guard\.fc_hat_n: must be in \(0, 500\]"):
        load_driver_params({"guard": {"fc_hat_n": 0.0}})


@pytest.mark.parametrize("phi", [0.0, 0.3])
def test_hostile_motor_cannot_make_the_plant_active(phi):
    """A 'controller' that always pushes the motor at its limit along the motion, with nobody on
    the grip: with the guard the carriage's mechanical energy never grows beyond the tank's
    initial charge; without it the motor accelerates the carriage into the end stops."""
    plant_params = load_sim_params().plant

    def run(guarded: bool) -> float:
        plant = SimulatedBAM(plant_params, seed=3, q0=(0.0, phi, 0.7), qd0=(0.0, 0.0, 0.3))
        guard = PassivityGuard()
        worst = 0.0
        rdot = 0.3
        for _ in range(3000):
            hostile = 0.13 if rdot >= 0 else -0.13
            motor = guard.filter(1e-3, hostile, rdot, phi) if guarded else hostile
            plant.step(1e-3, np.array([0.0, 0.0, 0.0, motor]), np.zeros(3))
            rdot = float(plant.qd[2])
            led = plant.energy()
            gained = led.kinetic_J - led.kinetic0_J - led.work_gravity_J
            worst = max(worst, gained)
        return worst

    assert run(guarded=True) <= GuardParams().tank_initial_j + 1e-3
    assert run(guarded=False) > 5.0


def test_a_phantom_push_cannot_run_the_plant_beyond_the_tank():
    """The F/T claims a 20 N outward push that nobody makes and a hostile 'controller' asks the
    motor's limit outward all the time: at rest the guard lends it only K_s·F̂s (below the
    breakaway force with 95 % confidence, so the carriage mostly stays put) and the tank bounds
    what it can gain where the static friction dips below it; without the guard the motor drives
    the carriage into the end stop."""
    plant_params = load_sim_params().plant

    def run(guarded: bool) -> tuple[float, float]:
        plant = SimulatedBAM(plant_params, seed=5, q0=(0.0, 0.0, 0.7))
        guard = PassivityGuard()
        worst, rdot = 0.0, 0.0
        for _ in range(5000):
            motor = guard.filter(1e-3, 0.13, rdot, 0.0, 20.0) if guarded else 0.13
            plant.step(1e-3, np.array([0.0, 0.0, 0.0, motor]), np.zeros(3))
            rdot = float(plant.qd[2])
            led = plant.energy()
            worst = max(worst, led.kinetic_J - led.kinetic0_J - led.work_gravity_J)
        return worst, float(plant.q[2]) - 0.7

    gained, moved = run(guarded=True)
    assert gained <= GuardParams().tank_initial_j + 1e-3
    assert abs(moved) < 0.1  # 4.1 cm of creep in 5 s where the static friction dips (seed 5)
    _gained, moved_free = run(guarded=False)
    assert moved_free > 0.3


def test_a_rounding_error_past_the_edge_is_put_back_but_not_counted():
    guard = PassivityGuard()
    rdot, phi = 0.2, 0.1
    _lo, hi = guard.envelope_n(rdot, phi)
    out = guard.filter(1e-3, KM * (hi + 1e-12), rdot, phi) / KM
    assert out == pytest.approx(hi, abs=1e-12) and out <= hi + 1e-15
    assert guard.state.clamped == 0
    guard.filter(1e-3, KM * (hi + 1e-6), rdot, phi)
    assert guard.state.clamped == 1
