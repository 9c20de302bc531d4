"""The one contract of the bam stack.

Everything that two nodes must agree on lives here and nowhere else: joint and actuator names and
their order, frame ids, topic and service names, QoS profiles (``bam_msgs_py.qos``, the only module
that imports rclpy) and the converters between standard messages and plain arrays
(``bam_msgs_py.convert``). Cores import :mod:`bam_msgs_py.names` only, which is free of ROS.
"""

from bam_msgs_py.names import (
    ACTUATOR_NAMES,
    BASE_FRAME,
    FT_FRAME,
    JOINT_NAMES,
    N_ACTUATORS,
    N_JOINTS,
    ContractError,
)

__all__ = [
    "ACTUATOR_NAMES",
    "BASE_FRAME",
    "FT_FRAME",
    "JOINT_NAMES",
    "N_ACTUATORS",
    "N_JOINTS",
    "ContractError",
]
