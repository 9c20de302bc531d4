"""The trajectory task's state without ROS: the target dot and the user's grip (no ROS import).

:class:`TaskState` gives the target grip position of the trajectories in force
(:class:`bam_sim.TrajectorySchedule`) at a node-clock time: the first trajectory's time runs
from the first tick (under lockstep the dot follows simulated time), a later one's from the
device time it was switched at (:meth:`TaskState.switch`, :mod:`bam_msgs_py.target_switch`).
It keeps the user's latest grip position p(q) from the joint states (the 1 kHz stream is only
sampled: the task node publishes at its own rate).
"""

from __future__ import annotations

import math
from typing import Any

from bam_control.kinematics import grip_position
from bam_msgs_py.health import Health
from bam_sim import TargetTrajectory, TrajectorySchedule

__all__ = ["TaskState"]

Point = tuple[float, float, float]


class TaskState:
    """Target and grip of the task node (module docstring)."""

    def __init__(self, trajectory: TargetTrajectory) -> None:
        self._first = trajectory
        self.schedule: TrajectorySchedule | None = None
        """The trajectories in force by task time (s from the first tick); None before it."""
        self._t0_ns = 0
        self.grip: Point | None = None
        """The latest grip position p(q) (m, ``bam_base``); None before the first joint state."""
        self.counts = {"ticks": 0, "joint_states": 0, "rejected": 0, "switches": 0}

    @property
    def trajectory(self) -> TargetTrajectory:
        """The latest trajectory scheduled."""
        return self._first if self.schedule is None else self.schedule.at(math.inf)[0]

    def switch(self, trajectory: TargetTrajectory, now_ns: int, after_ns: int = 0) -> int:
        """Show ``trajectory`` from ``after_ns`` (device time, ns) on if that is still ahead of
        ``now_ns``, else from ``now_ns``; its phase starts there. Returns the device time it
        holds from (what the task node publishes in its :class:`~bam_msgs_py.target_switch.
        TargetSwitch`)."""
        from_ns = after_ns if after_ns > now_ns else now_ns
        self.counts["switches"] += 1
        if self.schedule is None:  # before the first tick: it replaces the first trajectory
            self._first = trajectory
            return from_ns
        self.schedule.switch(trajectory, (from_ns - self._t0_ns) * 1e-9)
        return from_ns

    def tick(self, now_ns: int) -> Point:
        """The target position (m, ``bam_base``) to publish at node time ``now_ns``."""
        self.counts["ticks"] += 1
        if self.schedule is None:  # task time 0 at the first tick (in s from there)
            self._t0_ns = now_ns
            self.schedule = TrajectorySchedule(self._first)
        x, y, z = (float(v) for v in self.schedule.position((now_ns - self._t0_ns) * 1e-9))
        return x, y, z

    def joint_state(self, q: Any) -> None:
        """A valid joint sample: the grip moves to p(q)."""
        self.counts["joint_states"] += 1
        x, y, z = grip_position(float(q[0]), float(q[1]), float(q[2]))
        self.grip = (float(x), float(y), float(z))

    def rejected(self) -> None:
        """A joint-state message that breaks the contract."""
        self.counts["rejected"] += 1

    def health(self) -> Health:
        """The task's status: its axis and counts."""
        return Health({"axis": self.trajectory.params.axis, **self.counts})
