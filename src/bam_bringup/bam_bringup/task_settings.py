"""The task node's own settings (no ROS import): ``config/task.yaml``, node ``bam_task``.

The trajectory itself is not here: the task node shows the ``trajectory`` section of
``config/sim.yaml`` (:class:`bam_sim.TrajectoryParams`, the same dot the simulated
operator follows), and declares its fields as parameters next to these.
"""

from __future__ import annotations

from dataclasses import dataclass

from bam_msgs_py.param_spec import check_fields, spec

__all__ = ["TaskSettings"]


@dataclass(frozen=True)
class TaskSettings:
    """Node-level settings of the task node (structural: read-only)."""

    rate_hz: float = spec(
        100.0, "target and marker publication rate", unit="Hz", range=(1.0, 1000.0), read_only=True
    )
    sim_config: str = spec(
        "", "sim.yaml giving the trajectory defaults ('' = config/sim.yaml)", read_only=True
    )

    def __post_init__(self) -> None:
        check_fields(self)
