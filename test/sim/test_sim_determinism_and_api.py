"""Determinism under a seed and input validation of the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from bam_sim.backend import SimBackend
from bam_sim.brake import BrakeBank
from bam_sim.operator import Operator, TargetTrajectory
from bam_sim.params import OperatorParams, PlantParams, SimParams, TrajectoryParams
from bam_sim.plant import SimulatedBAM

PARAMS = PlantParams()


def run(seed: int, steps: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    plant = SimulatedBAM(PARAMS, seed=seed)
    op = Operator(OperatorParams(), TargetTrajectory(TrajectoryParams(axis="linear")), seed=seed)
    states, readings = [], []
    for _ in range(steps):
        f = op.force(plant.t, plant.grip_position(), plant.grip_velocity())
        plant.step(0.001, [0.0, 0.0, 0.0, 0.02], f)
        states.append(np.concatenate([plant.q, plant.qd]))
        readings.append(plant.ft_reading()[0])
    return np.array(states), np.array(readings)


def test_same_seed_same_trajectory_different_seed_different_noise() -> None:
    a_states, a_ft = run(1)
    b_states, b_ft = run(1)
    c_states, c_ft = run(2)
    np.testing.assert_array_equal(a_states, b_states)
    np.testing.assert_array_equal(a_ft, b_ft)
    assert not np.array_equal(a_states, c_states)
    assert not np.array_equal(a_ft, c_ft)


def test_sensor_reads_do_not_change_the_physics() -> None:
    p1 = SimulatedBAM(PARAMS, seed=9, qd0=[0.0, 0.0, 0.5])
    p2 = SimulatedBAM(PARAMS, seed=9, qd0=[0.0, 0.0, 0.5])
    for k in range(500):
        for p in (p1, p2):
            p.step(0.001, [0.0, 0.0, 0.0, 0.05], [0.0, 0.0, 0.0])
        if k % 3 == 0:
            p1.ft_reading()
            p1.encoders()
    np.testing.assert_array_equal(p1.q, p2.q)


@pytest.mark.parametrize(
    ("cmd", "force", "dt"),
    [
        ([0.0, float("nan"), 0.0, 0.0], [0.0, 0.0, 0.0], 0.001),
        ([-0.1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.001),
        ([0.0, 0.0, -1e-9, 0.0], [0.0, 0.0, 0.0], 0.001),
        ([0.0, 0.0, 0.0, float("inf")], [0.0, 0.0, 0.0], 0.001),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.001),
        (np.zeros((2, 2)), [0.0, 0.0, 0.0], 0.001),
        ([0.0, 0.0, 0.0, 0.0], [0.0, float("nan"), 0.0], 0.001),
        ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0], 0.001),
        ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0),
        ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], float("nan")),
        (["a", 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.001),
    ],
)
def test_invalid_inputs_raise_and_leave_the_state_alone(cmd, force, dt) -> None:
    plant = SimulatedBAM(PARAMS, seed=0, qd0=[0.1, 0.1, 0.1])
    q, qd, t = plant.q, plant.qd, plant.t
    with pytest.raises(ValueError):
        plant.step(dt, cmd, force)
    np.testing.assert_array_equal(plant.q, q)
    np.testing.assert_array_equal(plant.qd, qd)
    assert plant.t == t


def test_substeps_and_time() -> None:
    plant = SimulatedBAM(PARAMS, seed=0)
    plant.step(0.001, [0.0] * 4, [0.0] * 3)
    plant.step(0.0105, [0.0] * 4, [0.0] * 3)  # any dt: ceil(dt / max_substep) substeps
    assert plant.t == pytest.approx(0.0115)
    with pytest.raises(ValueError):
        SimulatedBAM(PARAMS, seed=0, q0=[0.0, 0.0])


def test_list_accessors_are_the_state_and_stay_as_they_were() -> None:
    plant = SimulatedBAM(PARAMS, seed=4, qd0=[0.1, -0.2, 0.3])
    kept = []
    for _ in range(50):
        plant.step(0.001, [0.05, 0.05, 0.05, 0.0], [1.0, -2.0, 3.0])
        q, qd = plant.q_list(), plant.qd_list()
        assert q == plant.q.tolist() and qd == plant.qd.tolist()
        kept.append((q, list(q), qd, list(qd)))
    # a list handed out is never changed by later steps (the batch loop keeps them as rows)
    assert all(a == b and c == d for a, b, c, d in kept)
    assert kept[0][0] != kept[-1][0]


def test_plant_steps_the_brake_lag_as_the_bank_does() -> None:
    plant = SimulatedBAM(PARAMS, seed=0)
    bank = BrakeBank(PARAMS.brake)
    for k in range(40):
        i = 0.3 if k < 20 else 0.1
        plant.step(0.001, [i, i / 2, i / 3, 0.0], [0.0, 0.0, 0.0])
        bank.set_current(i, i / 2, i / 3)
        for _ in range(2):  # the default 2 substeps of 0.5 ms
            expected = bank.advance(0.0005)
        assert plant.brake_capacities_nm().tolist() == list(expected)
    assert bank.lag_factor(0.0005) == pytest.approx(
        1.0 - np.exp(-0.0005 / PARAMS.brake.time_constant_s)
    )


def test_backend_last_hand_list_is_the_hand_force_of_the_last_step() -> None:
    be = SimBackend(SimParams(), seed=1)
    for _ in range(5):
        be.advance(0.001)
        hand = be.last_hand_list()
        assert hand == be.last_hand_force.tolist() and any(hand)
