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


def test_the_backend_operator_follows_a_switch_from_its_device_time() -> None:
    sim = load_sim_params()
    backend = SimBackend(sim, seed=1)
    new = dataclasses.replace(sim.trajectory, axis="linear", amplitude=0.2)
    for _ in range(100):  # 0.1 s of plant time
        backend.apply([0.0, 0.0, 0.0, 0.0])
        backend.advance(1e-3)
    # at the cycle stamped 1.100 s the dot will change at device time 1.500 s
    line = backend.follow_target(dataclasses.asdict(new), 1_500_000_000, 1_100_000_000)
    assert line.endswith("linear dot from device time 1.500 s")
    from_t = backend.trajectory.switches[-1]
    assert from_t == pytest.approx(backend.t + 0.4)
    tr, lt = backend.trajectory.at(from_t + 0.25)
    assert tr.params == new and lt == pytest.approx(0.25)
    late = backend.follow_target(dataclasses.asdict(new), 900_000_000, 1_100_000_000)
    assert "(late: from now)" in late and backend.trajectory.switches[-1] == backend.t
    with pytest.raises(ValueError, match="axis"):
        backend.follow_target({"axis": "roll"}, 0, 0)
