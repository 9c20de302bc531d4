"""The simulated operator follows the dot a study switches (bam_sim.TrajectorySchedule and
SimBackend.follow_target): the new trajectory from its device time, seen through the
operator's reaction delay; one trajectory from 0 is the trajectory itself, value for value."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bam_sim import TargetTrajectory, TrajectorySchedule, load_sim_params
from bam_sim.backend import SimBackend


def test_one_entry_is_the_trajectory_itself() -> None:
    tr = TargetTrajectory(load_sim_params().trajectory)
    sched = TrajectorySchedule(tr)
    for t in (0.0, 0.123, 7.5, 100.0):
        assert sched._cartesian(t) == tr._cartesian(t)
        np.testing.assert_array_equal(sched.position(t), tr.position(t))


def test_switches_keep_order_and_the_newest_request_wins() -> None:
    base = load_sim_params().trajectory
    a, b, c = (TargetTrajectory(dataclasses.replace(base, amplitude=x)) for x in (0.1, 0.2, 0.3))
    sched = TrajectorySchedule(a)
    sched.switch(b, 5.0)
    sched.switch(c, 9.0)
    assert sched.switches == [0.0, 5.0, 9.0]
    assert sched.at(4.0) == (a, 4.0) and sched.at(6.0) == (b, 1.0) and sched.at(10.0)[0] is c
    sched.switch(a, 7.0)  # a new plan from 7 s replaces what came after
    assert sched.switches == [0.0, 5.0, 7.0] and sched.at(10.0) == (a, 3.0)


def test_the_backend_operator_follows_a_switch_from_its_first_sample() -> None:
    """The dot changes at device time 1.500 s (told at the cycle stamped 1.100 s): from the first
    sample stamped after it the simulated operator follows the new dot, its time zero there; a
    switch asked for the past starts at the next step; a bad trajectory is refused."""
    sim = load_sim_params()
    backend = SimBackend(sim, seed=1)
    new = dataclasses.replace(sim.trajectory, axis="linear", amplitude=0.2)

    def step(n: int) -> None:
        for _ in range(n):
            backend.apply([0.0, 0.0, 0.0, 0.0])
            backend.advance(1e-3)

    step(1100)  # plant time 1.1 s: the cycle stamped 1.100 s starts here
    line = backend.follow_target(dataclasses.asdict(new), 1_500_000_000, 1_100_000_000)
    assert line.endswith("linear dot from device time 1.500 s")
    step(401)  # through the cycle stamped 1.500 s (its step starts at plant time 1.5): not yet
    assert backend.trajectory.switches == [0.0]
    step(1)  # the cycle stamped 1.501 s, the first after the instant, starts the trial
    (start,) = backend.trajectory.switches[1:]
    assert start == pytest.approx(1.501)
    tr, lt = backend.trajectory.at(start + 0.25)
    assert tr.params == new and lt == pytest.approx(0.25)
    late = backend.follow_target(dataclasses.asdict(sim.trajectory), 900_000_000, 1_502_000_000)
    assert "(late: from now)" in late
    step(1)
    assert backend.trajectory.switches[-1] == pytest.approx(1.502)
    with pytest.raises(ValueError, match="axis"):
        backend.follow_target({"axis": "roll"}, 0, 0)


def test_a_trial_meets_the_noise_a_batch_trial_of_the_seed_meets() -> None:
    """After its start a study's trial has the friction noise, the F/T noise and the tremor of a
    fresh backend of the same seed from t = 0 — the batch trial's — whatever ran before it."""
    sim = load_sim_params()
    a, b = SimBackend(sim, seed=4), SimBackend(sim, seed=4)
    for _ in range(777):
        a.apply([0.0, 0.0, 0.0, 0.0])
        a.advance(1e-3)
    a.follow_target(dataclasses.asdict(sim.trajectory), 777_000_000, 777_000_000)
    for _ in range(2):  # the cycle stamped 0.777 s, then 0.778 s: the first after, the trial's
        a.apply([0.0, 0.0, 0.0, 0.0])
        a.advance(1e-3)
    assert a.trajectory.switches[-1] == pytest.approx(0.778)
    b.apply([0.0, 0.0, 0.0, 0.0])
    b.advance(1e-3)
    t0 = a.trajectory.switches[-1]
    for k in range(1, 300):
        assert a.plant._noise.value == b.plant._noise.value, k
        # (between tremor grid points: at a point itself t0 + τ − t0 may round across it)
        assert a.operator._tremor_at(t0 + (k + 0.5) * 1e-3) == b.operator._tremor_at(
            (k + 0.5) * 1e-3
        ), k
        fa = a.plant.ft_reading_list()
        fb = b.plant.ft_reading_list()
        # the F/T noise streams: the same draws (the forces differ: the states differ)
        assert a.plant._ft._i == b.plant._ft._i and a.plant._ft._noise == b.plant._ft._noise
        del fa, fb
        for x in (a, b):
            x.apply([0.0, 0.0, 0.0, 0.0])
            x.advance(1e-3)
