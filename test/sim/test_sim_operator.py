"""Operator (human hand) and target trajectory."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_sim.operator import Operator, TargetTrajectory
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
from bam_sim.plant import SimulatedBAM

QUIET = OperatorParams(tremor_std_N=0.0)


def test_pitch_target_is_an_arc_at_r_076() -> None:
    traj = TargetTrajectory(TrajectoryParams())
    for t in np.linspace(0.0, 5.0, 23):
        assert np.linalg.norm(traj.position(t)) == pytest.approx(0.76)
    assert traj.joint_position(0.0)[1] == 0.0
    assert traj.joint_position(1.0 / (4 * 0.3))[1] == pytest.approx(0.3)


@pytest.mark.parametrize("axis", ["yaw", "pitch", "linear"])
def test_velocity_is_the_derivative_of_position(axis: str) -> None:
    traj = TargetTrajectory(
        TrajectoryParams(
            axis=axis,
            centre=(0.3, 0.2, 0.8),
            amplitude=0.25,
            frequency_hz=0.2,
            sweep_to_hz=1.0,
            sweep_period_s=8.0,
        )
    )
    h = 1e-6
    for t in (0.0, 1.3, 2.7, 4.0, 6.1):
        fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
        np.testing.assert_allclose(traj.velocity(t), fd, atol=1e-6)
        fdq = (traj.joint_position(t + h) - traj.joint_position(t - h)) / (2 * h)
        np.testing.assert_allclose(traj.joint_velocity(t), fdq, atol=1e-6)


def test_frequency_sweep_for_identification() -> None:
    traj = TargetTrajectory(
        TrajectoryParams(axis="linear", frequency_hz=0.2, sweep_to_hz=1.0, sweep_period_s=10.0)
    )
    assert traj.frequency_hz(0.0) == pytest.approx(0.2)
    assert traj.frequency_hz(5.0) == pytest.approx(1.0)
    assert traj.frequency_hz(10.0) == pytest.approx(0.2)


def test_reaction_delay() -> None:
    traj = TargetTrajectory(TrajectoryParams(axis="linear", amplitude=0.3, frequency_hz=0.5))
    d = QUIET.reaction_delay_s
    assert 0.08 <= d <= 0.15
    delayed = Operator(QUIET, traj, seed=0)
    instant = Operator(dataclasses.replace(QUIET, reaction_delay_s=0.0), traj, seed=0)
    p, v = np.array([0.75, 0.0, 0.0]), np.zeros(3)
    for t in (0.2, 0.7, 1.9):
        np.testing.assert_allclose(delayed.force(t, p, v), instant.force(t - d, p, v))
    # standing on the delayed target, the operator does not push
    for t in (0.5, 1.5):
        f = delayed.force(t, traj.position(t - d), traj.velocity(t - d))
        np.testing.assert_allclose(f, 0.0, atol=1e-12)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(
    p=st.tuples(*[st.floats(-3.0, 3.0)] * 3),
    v=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    t=st.floats(0.0, 100.0),
)
def test_force_is_bounded(p, v, t) -> None:
    op = Operator(OperatorParams(), TargetTrajectory(TrajectoryParams()), seed=3)
    assert np.linalg.norm(op.force(t, p, v)) <= OperatorParams().max_force_N + 1e-9


def test_tremor_is_seeded_and_a_function_of_time() -> None:
    traj = TargetTrajectory(TrajectoryParams())
    a, b, c = (Operator(OperatorParams(), traj, seed=s) for s in (5, 5, 6))
    ts = np.arange(0.0, 20.0, 0.001)
    ta = np.array([a.tremor(t) for t in ts])
    tb = np.array([b.tremor(t) for t in ts[::-1]])[::-1]  # queried in reverse order
    np.testing.assert_array_equal(ta, tb)
    assert not np.array_equal(ta, np.array([c.tremor(t) for t in ts]))
    assert ta.std(axis=0) == pytest.approx([0.3] * 3, rel=0.2)


def test_closed_loop_operator_tracks_the_dot_on_an_unactuated_bam() -> None:
    params = PlantParams()
    plant = SimulatedBAM(params, seed=1)
    traj = TargetTrajectory(TrajectoryParams())
    op = Operator(OperatorParams(), traj, seed=1)
    err, fmax = [], 0.0
    for _ in range(6000):
        f = op.force(plant.t, plant.grip_position(), plant.grip_velocity())
        fmax = max(fmax, float(np.linalg.norm(f)))
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], f)
        err.append(np.linalg.norm(plant.grip_position() - traj.position(plant.t)))
    phi = 0.3 * math.sin(2 * math.pi * 0.3 * 6.0)
    assert abs(plant.q[1] - phi) < 0.15
    assert np.sqrt(np.mean(np.square(err[1000:]))) < 0.08  # m
    assert abs(plant.q[2] - 0.76) < 0.02  # the other axes are held by the arm's stiffness
    assert fmax <= 60.0 + 1e-9
