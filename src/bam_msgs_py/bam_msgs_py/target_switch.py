"""The dot's trajectory, switched at a device-time instant (no ROS import).

The task node shows the target (the paper's oscillating dot, Sec. 4.1). When its trajectory
parameters change it publishes a :class:`TargetSwitch` on
:data:`bam_msgs_py.names.Topics.TARGET_TRAJECTORY`: a standard ``diagnostic_msgs/
DiagnosticArray`` with one status named :data:`STATUS_NAME` whose key/values are the trajectory's
fields (JSON values) and ``from_ns``, the device time from which it holds (its phase starts
there). Anyone who follows the dot follows it from that instant: the task node's own target and
markers, and on the simulated BAM the simulated operator (the driver's ``sim`` backend), so a
study can change the dot between trials and the simulated hand tracks the new one from the same
sample, in lockstep as reproducibly as the rest of the run.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

__all__ = ["STATUS_NAME", "TargetSwitch"]

STATUS_NAME: Final[str] = "bam_task: trajectory"
"""The name of the one status a switch's DiagnosticArray carries."""


@dataclass(frozen=True)
class TargetSwitch:
    """``trajectory``: the trajectory's parameters (the fields of ``bam_sim.TrajectoryParams``,
    JSON-serialisable values); ``from_ns``: the device time (ns) from which it holds, its phase
    zero there."""

    from_ns: int
    trajectory: Mapping[str, Any] = field(default_factory=dict)

    def to_values(self) -> dict[str, str]:
        """The status' key/value pairs: ``from_ns`` and each field as JSON."""
        out = {"from_ns": str(int(self.from_ns))}
        out.update({k: json.dumps(v) for k, v in self.trajectory.items()})
        return out

    @classmethod
    def from_values(cls, values: Mapping[str, str]) -> TargetSwitch:
        """The switch of a status' key/values; ValueError naming the key when malformed."""
        try:
            from_ns = int(values["from_ns"])
        except KeyError:
            raise ValueError("target switch: no 'from_ns'") from None
        except ValueError as exc:
            raise ValueError(f"target switch: from_ns {values['from_ns']!r}: {exc}") from exc
        trajectory: dict[str, Any] = {}
        for k, raw in values.items():
            if k == "from_ns":
                continue
            try:
                v = json.loads(raw)
            except ValueError as exc:
                raise ValueError(f"target switch: {k} {raw!r}: {exc}") from exc
            trajectory[k] = tuple(v) if isinstance(v, list) else v
        return cls(from_ns, trajectory)
