"""The BAM driver node's sample streams: what one cycle's :class:`~bam_driver.driver_core.
SensorFrame` publishes.

Every cycle ``/bam/wrench`` (``bam_ft_sensor``: N, N·m) and ``/bam/joint_states`` (rad, rad/s),
stamped with the cycle time and sent as CDR bytes (:mod:`bam_msgs_py.convert`); every
``decimation``-th cycle ``/bam/actuator_state`` (the coil and motor currents, A). In lockstep
``/clock`` goes out first with the same stamp (the simulated time). The messages are reused;
:attr:`SampleStreams.published` keeps the last sample's stamp and the steady time it went out
(the command latency is measured from there).
"""

from __future__ import annotations

import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from bam_driver.driver_core import SensorFrame
from bam_msgs_py.convert import fill_actuator_state, joint_state_cdr, ns_to_stamp, wrench_cdr
from bam_msgs_py.names import FT_FRAME, Topics
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, STREAM_PUB_QOS

__all__ = ["SampleStreams"]


class SampleStreams:
    """The driver's publishers of the samples (module docstring) on ``node``."""

    def __init__(self, node: Any, *, decimation: int, lockstep: bool) -> None:
        self._decim = decimation
        self._act = JointState()
        self._clk = Clock()
        self.joint_states = node.create_publisher(JointState, Topics.JOINT_STATES, STREAM_PUB_QOS)
        self._wrench = node.create_publisher(WrenchStamped, Topics.WRENCH, STREAM_PUB_QOS)
        self._actuator = node.create_publisher(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
        self._clock = node.create_publisher(Clock, Topics.CLOCK, SENSOR_QOS) if lockstep else None
        self.published: tuple[int, int] = (-1, 0)
        """(stamp of the last sample published, ns; the steady clock then, ns)."""

    def publish(self, frame: SensorFrame, k: int) -> None:
        """Publish cycle ``k``'s samples (the actuator state when ``k`` is a multiple of the
        decimation)."""
        stamp = frame.stamp_ns
        if self._clock is not None:  # lockstep: the sim time first
            ns_to_stamp(stamp, self._clk.clock)
            self._clock.publish(self._clk)
        wrench = wrench_cdr(stamp, FT_FRAME, frame.force, frame.torque)
        joint_state = joint_state_cdr(stamp, frame.position, frame.velocity)
        self.published = (stamp, time.monotonic_ns())
        self._wrench.publish(wrench)
        self.joint_states.publish(joint_state)
        if k % self._decim == 0:
            fill_actuator_state(self._act, stamp, frame.currents)
            self._actuator.publish(self._act)
