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
    """Node-level settings of the task node (structural, read-only; but ``switch_after_s``)."""

    rate_hz: float = spec(
        100.0, "target and marker publication rate", unit="Hz", range=(1.0, 1000.0), read_only=True
    )
    sim_config: str = spec(
        "", "sim.yaml giving the trajectory defaults ('' = config/sim.yaml)", read_only=True
    )
    switch_after_s: float = spec(
        0.0,
        "a change of the trajectory holds from this device time on (its phase starts there), "
        "if it is still ahead; else from now. Set it in the same request as the trajectory",
        unit="s",
        range=(0.0, 1e10),
    )

    def __post_init__(self) -> None:
        check_fields(self)
