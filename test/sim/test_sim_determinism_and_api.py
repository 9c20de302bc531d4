"""Determinism under a seed and input validation of the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from bam_sim.operator import Operator, TargetTrajectory
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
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
