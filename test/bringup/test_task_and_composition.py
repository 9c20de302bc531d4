"""The bringup nodes' ROS-free parts: bam_bringup.task.TaskState and bam_bringup.composition."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bam_bringup.composition import compose, split_argv
from bam_bringup.task import TaskState
from bam_sim import TargetTrajectory, load_sim_params

MS = 1_000_000


# --------------------------------------------------------------------------- task, container
def test_task_time_starts_at_the_first_tick_and_the_grip_follows_the_joints():
    traj = TargetTrajectory(load_sim_params().trajectory)
    task = TaskState(traj)
    assert task.grip is None
    first = task.tick(7 * 10**9)
    np.testing.assert_allclose(first, traj.position(0.0))
    np.testing.assert_allclose(task.tick(7 * 10**9 + 250 * MS), traj.position(0.25))
    task.joint_state(np.array([0.0, 0.0, 0.5]))
    assert task.grip == pytest.approx((0.5, 0.0, 0.0))
    task.rejected()
    h = task.health()
    assert h.values["ticks"] == 2 and h.values["joint_states"] == 1 and h.values["rejected"] == 1


def test_a_switched_trajectory_holds_from_its_device_time_with_its_phase_from_there():
    """A study changes the dot between trials: the new trajectory from the device time asked for
    (if still ahead, else from now), its own time zero there; the old one until then."""
    base = load_sim_params().trajectory
    old = TargetTrajectory(base)
    new = TargetTrajectory(dataclasses.replace(base, axis="linear", amplitude=0.2))
    task = TaskState(old)
    t0 = 5 * 10**9
    task.tick(t0)
    assert task.switch(new, t0 + 100 * MS, after_ns=t0 + 2000 * MS) == t0 + 2000 * MS
    np.testing.assert_allclose(task.tick(t0 + 1999 * MS), old.position(1.999))
    np.testing.assert_allclose(task.tick(t0 + 2000 * MS), new.position(0.0))
    np.testing.assert_allclose(task.tick(t0 + 2500 * MS), new.position(0.5))
    assert task.trajectory is new and task.health().values["axis"] == "linear"
    # asked for a past instant: from now
    assert task.switch(old, t0 + 3000 * MS, after_ns=t0) == t0 + 3000 * MS
    np.testing.assert_allclose(task.tick(t0 + 3100 * MS), old.position(0.1))
    assert task.health().values["switches"] == 2


def test_container_composition_from_its_flags():
    opts, ros = split_argv(["container", "--lockstep", "--seed", "3", "--ve", "none", "--no-task"])
    assert ros == ["container"]
    c = compose(opts)
    assert c.ve is None and not c.task
    assert c.driver == [("lockstep", True), ("seed", 3)] and c.others == [("use_sim_time", True)]
    opts, ros = split_argv(
        ["container", "--no-operator", "--params-file", "a.yaml", "--ros-args", "-p", "x:=1"]
    )
    assert ros == ["container", "--ros-args", "-p", "x:=1", "--ros-args", "--params-file", "a.yaml"]
    c = compose(opts)
    assert c.ve == "viscous" and c.task
    assert c.driver == [("operator_enabled", False)] and c.others == []
