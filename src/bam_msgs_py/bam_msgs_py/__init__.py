"""The one contract of the bam stack.

Everything that two nodes must agree on lives here and nowhere else: joint and actuator names and
their order, frame ids, topic and service names, QoS profiles (``bam_msgs_py.qos``) and the
converters between standard messages and plain arrays (``bam_msgs_py.convert``). The node-side
helpers (``diagnostics``, ``parameters``) import rclpy too; ``names``, ``settings``, ``config`` and
``rt_loop`` are free of ROS, and they are all the cores import.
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
