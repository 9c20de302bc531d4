"""A tiny settings dataclass and a node serving it as parameters (for test_parameters.py).

Run as a process: ``python param_demo_node.py --ros-args --params-file FILE``. It prints
``SETTINGS {json}`` at start-up and ``CHANGED {json}`` after each accepted set, ``READY`` once
spinning; a settings error prints ``SETTINGS ERROR: ...`` and exits with 3.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from typing import Literal

NODE_NAME = "bam_param_demo"


@dataclass(frozen=True)
class Limits:
    lo: float = field(default=-1.0, metadata={"description": "lower limit", "range": (-10.0, 0.0)})
    hi: float = field(default=1.0, metadata={"description": "upper limit", "range": (0.0, 10.0)})


@dataclass(frozen=True)
class DemoSettings:
    gain: float = field(
        default=2.0, metadata={"description": "stiffness", "unit": "N/m", "range": (0.0, 100.0)}
    )
    rate_hz: int = field(
        default=1000, metadata={"description": "loop rate", "range": (1, 5000), "read_only": True}
    )
    enabled: bool = field(default=True, metadata={"description": "output on"})
    mode: Literal["viscous", "wall"] = field(default="viscous", metadata={"description": "VE"})
    weights: tuple[float, float, float] = field(
        default=(1.0, 1.0, 1.0),
        metadata={
            "description": "per-joint weight",
            "range": (0.0, 5.0),
            "constraints": "yaw, pitch, linear",
        },
    )
    tags: tuple[str, ...] = ()
    limits: Limits = Limits()

    def __post_init__(self) -> None:
        if self.limits.lo >= self.limits.hi:
            raise ValueError(f"limits.lo ({self.limits.lo}) must be < limits.hi ({self.limits.hi})")
        if self.mode == "wall" and self.gain < 1.0:
            raise ValueError(f"wall mode needs gain >= 1.0, got {self.gain}")


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from bam_msgs_py.parameters import ParameterBinding, ParameterSettingsError
    from bam_msgs_py.settings import to_dict

    rclpy.init(args=argv if argv is not None else sys.argv)
    node = rclpy.create_node(NODE_NAME)
    try:
        binding = ParameterBinding(
            node,
            DemoSettings(),
            on_change=lambda s: print("CHANGED", json.dumps(to_dict(s)), flush=True),
        )
    except (ParameterSettingsError, rclpy.exceptions.InvalidParameterValueException) as exc:
        print(f"SETTINGS ERROR: {exc}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
        return 3
    print("SETTINGS", json.dumps(to_dict(binding.value)), flush=True)
    print("READY", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
