"""The trajectory task's state without ROS: the target dot and the user's grip (no ROS import).

:class:`TaskState` gives the target grip position of a :class:`bam_sim.TargetTrajectory` at a
node-clock time (task time t = now − the time of the first tick, s; under lockstep the dot
follows simulated time) and keeps the user's latest grip position p(q) from the joint states
(the 1 kHz stream is only sampled: the task node publishes at its own rate).
"""

from __future__ import annotations

from typing import Any

from bam_control.kinematics import grip_position
from bam_msgs_py.health import Health
from bam_sim import TargetTrajectory

__all__ = ["TaskState"]

Point = tuple[float, float, float]


class TaskState:
    """Target and grip of the task node (module docstring); ``trajectory`` may be swapped."""

    def __init__(self, trajectory: TargetTrajectory) -> None:
        self.trajectory = trajectory
        self.grip: Point | None = None
        """The latest grip position p(q) (m, ``bam_base``); None before the first joint state."""
        self.counts = {"ticks": 0, "joint_states": 0, "rejected": 0}
        self._t0_ns: int | None = None

    def target_time(self, now_ns: int) -> float:
        """Task time (s) at node time ``now_ns``: 0 at the first call."""
        if self._t0_ns is None:
            self._t0_ns = now_ns
        return (now_ns - self._t0_ns) * 1e-9

    def tick(self, now_ns: int) -> Point:
        """The target position (m, ``bam_base``) to publish at node time ``now_ns``."""
        self.counts["ticks"] += 1
        x, y, z = (float(v) for v in self.trajectory.position(self.target_time(now_ns)))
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
