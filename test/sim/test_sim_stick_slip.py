"""Stick-slip: braked joints hold without creep below their level and slip above it; friction
and brakes only ever oppose the motion."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid

from bam_control.kinematics import attitude
from bam_sim.params import PlantParams
from bam_sim.plant import SimulatedBAM

PARAMS = PlantParams()
BALANCED = dataclasses.replace(
    PARAMS,
    pitch_balance_moment_kgm=0.0,
    pitch_balance_mass_kg=0.0,
    pitch_balance_stiffness_Nmprad=0.0,
)
"""The plant with a perfect pitch balancer (no pitch torque from gravity)."""
NOMINAL = dataclasses.replace(
    BALANCED, brake=dataclasses.replace(PARAMS.brake, torque_scale=(1.0, 1.0, 1.0))
)
"""... and with brakes of the unit the driver's table was measured on."""
OFF = [0.0, 0.0, 0.0, 0.0]


def e_phi(q: np.ndarray) -> np.ndarray:
    return attitude(q)[:, 2]


def e_r(q: np.ndarray) -> np.ndarray:
    return attitude(q)[:, 0]


def pitch_capacity_nm(plant: SimulatedBAM) -> float:
    """The pitch joint's static holding torque now: its brake capacity through Kb + friction."""
    return plant.brake_capacities_nm()[1] / PARAMS.brake.kb[1] + PARAMS.coulomb_friction[1]


def test_braked_pitch_below_level_does_not_creep() -> None:
    plant = SimulatedBAM(BALANCED, seed=0)
    cmd = [0.0, 0.25, 0.0, 0.0]  # 0.25 A
    for _ in range(300):  # let the brake engage
        plant.step(0.001, cmd, [0.0, 0.0, 0.0])
    r = plant.q[2]
    force = 0.9 * pitch_capacity_nm(plant) / r  # N along e_φ: 90 % of the holding torque
    enc0 = plant.encoders()
    for _ in range(3000):
        plant.step(0.001, cmd, force * e_phi(plant.q))
        assert plant.qd[1] == 0.0
    np.testing.assert_array_equal(plant.encoders()[:2], enc0[:2])


def test_braked_pitch_above_level_moves() -> None:
    plant = SimulatedBAM(BALANCED, seed=0)
    cmd = [0.0, 0.25, 0.0, 0.0]
    for _ in range(300):
        plant.step(0.001, cmd, [0.0, 0.0, 0.0])
    force = 1.2 * pitch_capacity_nm(plant) / plant.q[2]
    phi0 = plant.q[1]
    for _ in range(200):
        plant.step(0.001, cmd, force * e_phi(plant.q))
        assert plant.qd[1] >= 0.0  # moves with the push, never against it
    assert plant.q[1] - phi0 > 1e-3


def test_linear_axis_held_by_friction_and_brake_then_slips() -> None:
    plant = SimulatedBAM(NOMINAL, seed=4)
    cmd = [0.5, 0.5, 0.05, 0.0]  # revolute axes locked; linear brake at 50 mA + 15.81 N friction
    for _ in range(300):
        plant.step(0.001, cmd, [0.0, 0.0, 0.0])
    r0 = plant.q[2]
    hold = (
        plant.brake_capacities_nm()[2] / PARAMS.brake.kb[2]
        + PARAMS.linear_static_friction_ratio * PARAMS.coulomb_friction[2]
    )
    assert 20.0 < hold < 60.0
    for _ in range(3000):
        plant.step(0.001, cmd, 0.6 * hold * e_r(plant.q))
    assert plant.q[2] == r0
    for _ in range(300):
        plant.step(0.001, cmd, 2.0 * hold * e_r(plant.q))
    assert plant.q[2] > r0 + 0.01


@pytest.mark.parametrize("ratio", [0.0, 0.5, 1.0])
def test_linear_breakaway_is_the_static_ratio_of_coulomb_friction(ratio: float) -> None:
    """At rest the linear joint holds s·F_c + drag (s = linear_static_friction_ratio): a push
    just below it sticks exactly, one just above it moves the joint, with the push's sign."""
    params = dataclasses.replace(
        BALANCED, linear_static_friction_ratio=ratio, linear_friction_noise_var_N2=0.0
    )
    for factor, moves in ((0.95, False), (1.05, True)):
        plant = SimulatedBAM(params, seed=3)
        drag = plant.brake_capacities_nm()[2] / params.brake.kb[2]  # the brake at 0 A
        breakaway = ratio * params.coulomb_friction[2] + drag
        r0 = plant.q[2]
        for _ in range(500):
            plant.step(0.001, OFF, factor * breakaway * e_r(plant.q))
            assert plant.qd[2] >= 0.0
        assert bool(plant.q[2] > r0) == moves, (ratio, factor)  # stuck: exactly r0


def test_friction_alone_never_propels_a_resting_joint() -> None:
    plant = SimulatedBAM(PARAMS, seed=11)
    q0 = plant.q
    noise = []
    for _ in range(3000):
        plant.step(0.001, OFF, [0.0, 0.0, 0.0])
        noise.append(plant.friction_noise_N)
    np.testing.assert_array_equal(plant.q, q0)
    np.testing.assert_array_equal(plant.qd, 0.0)
    assert np.var(noise) == pytest.approx(PARAMS.linear_friction_noise_var_N2, rel=0.8)


def test_friction_noise_has_the_table_I_variance() -> None:
    plant = SimulatedBAM(PARAMS, seed=7)
    samples = []
    for _ in range(60000):
        plant._noise.advance(0.001)
        samples.append(plant._noise.value)
    assert np.var(samples) == pytest.approx(5.47, rel=0.15)
    x = np.asarray(samples)
    # band-limited: lag-1 ms correlation ≈ exp(-2π f_c Δt)
    rho = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert rho == pytest.approx(math.exp(-2 * math.pi * 5.0 * 0.001), abs=0.01)


def test_sliding_linear_joint_stops_without_reversing() -> None:
    plant = SimulatedBAM(PARAMS, seed=2, qd0=[0.0, 0.0, 0.8])
    v = []
    for _ in range(400):
        plant.step(0.001, OFF, [0.0, 0.0, 0.0])
        v.append(plant.qd[2])
    v = np.asarray(v)
    assert np.all(v >= 0.0) and v[-1] == 0.0
    # no chatter once stopped: exactly zero
    stop = int(np.argmax(v == 0.0))
    assert np.all(v[stop:] == 0.0)
    # stop time = ∫ m dv / F(v) with F = model (1) + the brake's residual drag (a hard-sign
    # Coulomb term): the sigmoid makes friction fade near v = 0, so the tail is longer than a
    # hard-sign (F_c + B v) deceleration would give
    drag = PARAMS.brake.residual_drag_nm / PARAMS.brake.kb[2]
    vs = np.linspace(1e-3, 0.8, 20001)
    fric = (
        PARAMS.coulomb_friction[2] * np.tanh(0.5 * PARAMS.friction_alpha_spm * vs)
        + drag
        + PARAMS.viscous_friction[2] * vs
    )
    expected = float(trapezoid(PARAMS.linear_mass_kg / fric, vs))
    assert stop * 0.001 == pytest.approx(expected, rel=0.1)


def test_gravity_pulls_the_carriage_down_when_the_arm_points_up() -> None:
    plant = SimulatedBAM(BALANCED, seed=3, q0=[0.0, 0.69, 0.9])
    for _ in range(1500):
        plant.step(0.001, OFF, [0.0, 0.0, 0.0])
    assert plant.q[2] < 0.85
    assert plant.q[1] == 0.69  # the spring mechanism balances pitch: no pitch torque
    assert plant.energy().work_gravity_J > 0.0
    # pointing down, the carriage slides outward
    plant = SimulatedBAM(BALANCED, seed=3, q0=[0.0, -0.69, 0.6])
    for _ in range(1500):
        plant.step(0.001, OFF, [0.0, 0.0, 0.0])
    assert plant.q[2] > 0.65


def test_motor_drives_r_outward_for_positive_torque_and_saturates() -> None:
    plant = SimulatedBAM(PARAMS, seed=0)
    for _ in range(300):
        plant.step(0.001, [0.0, 0.0, 0.0, 0.13], [0.0, 0.0, 0.0])
    assert plant.q[2] > 0.76 and plant.energy().work_motor_J > 0.0
    plant = SimulatedBAM(PARAMS, seed=0)
    for _ in range(300):
        plant.step(0.001, [0.0, 0.0, 0.0, -5.0], [0.0, 0.0, 0.0])
    assert plant.q[2] < 0.76
    assert plant.motor_torque_nm == pytest.approx(-0.13)
    # 0.13 N·m / 2.125 mm = 61 N along r; below friction + the linear brake at 0.5 A it holds
    plant = SimulatedBAM(NOMINAL, seed=0)
    for _ in range(300):  # engage the brake first (20 ms lag)
        plant.step(0.001, [0.0, 0.0, 0.5, 0.0], [0.0, 0.0, 0.0])
    assert plant.brake_capacities_nm()[2] / PARAMS.brake.kb[2] + PARAMS.coulomb_friction[2] > 61.0
    for _ in range(500):
        plant.step(0.001, [0.0, 0.0, 0.5, 0.13], [0.0, 0.0, 0.0])
    assert plant.q[2] == 0.76


def _model_1(v: float | np.ndarray) -> float | np.ndarray:
    """Paper (1) with the plant's Table I values, plus the brake's residual drag (N)."""
    p = PARAMS
    drag = p.brake.residual_drag_nm / p.brake.kb[2]
    return (
        p.coulomb_friction[2] * (2.0 / (1.0 + np.exp(-p.friction_alpha_spm * v)) - 1.0)
        + p.viscous_friction[2] * v
        + drag
    )


@pytest.mark.parametrize("noisy", [False, True])
def test_steady_sliding_friction_follows_model_1(noisy: bool) -> None:
    """Constant push along e_r (φ = 0, no gravity) on a joint already sliding (a push below
    the static capacity F_c + drag would not break it loose): at the terminal speed the push
    equals the mean sliding friction, which must be (1) (+ drag), sigmoid zero crossing
    included."""
    params = BALANCED if noisy else dataclasses.replace(BALANCED, linear_friction_noise_var_N2=0.0)
    for k, v_target in enumerate((0.02, 0.05, 0.1, 0.2, 0.4)):
        push = float(_model_1(v_target))
        plant = SimulatedBAM(params, seed=20 + k, q0=[0.0, 0.0, 0.3], qd0=[0.0, 0.0, v_target])
        v = []
        for i in range(int(min(2.0, 0.8 / v_target) * 1000)):
            plant.step(0.001, OFF, [push, 0.0, 0.0])
            if i >= 300:  # past the breakaway transient (time constants ≤ 25 ms)
                v.append(plant.qd[2])
        assert plant.q[2] < PARAMS.q_max[2]  # never reached the end stop
        v_mean = float(np.mean(v))
        if not noisy:
            assert v_mean == pytest.approx(v_target, rel=2e-3)
        else:
            # mean friction at the measured mean speed matches (1) within the averaged noise:
            # w has σ = 2.34 N, 5 Hz band → σ of a ≥ 0.5 s mean ≈ 0.8 N
            assert float(_model_1(v_mean)) == pytest.approx(push, abs=1.2)
    # well below the sigmoid's knee the sliding friction is far below F_c: no hard sign
    assert _model_1(0.02) - 0.59 < 0.5 * PARAMS.coulomb_friction[2]
