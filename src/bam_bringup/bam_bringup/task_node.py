"""ROS 2 node of the trajectory task: the paper's oscillating dot (Sec. 4.1) and RViz markers.

Publishes the target grip position of :class:`bam_sim.TargetTrajectory` as
geometry_msgs/PointStamped on ``/bam/target`` (``bam_base``) at ``rate_hz`` (~100 Hz) on the node
clock (so ``use_sim_time`` works: under lockstep the dot follows simulated time), and a
visualization_msgs/MarkerArray on ``/bam/markers``: the target sphere (id 0) and the user's current
grip position p(q) from ``/bam/joint_states`` (id 1).

Node settings: :class:`bam_bringup.task_settings.TaskSettings` (``config/task.yaml``:
``rate_hz``, ``sim_config``; read-only). The trajectory comes from the ``trajectory`` section of
``config/sim.yaml`` (or ``sim_config``);
every field is a parameter (``axis``, ``centre``, ``amplitude``, ``frequency_hz``, ``sweep_to_hz``,
``sweep_period_s``) validated by TrajectoryParams. Target time and grip:
:class:`bam_bringup.task.TaskState` (task time t = node clock − the time of the first tick, s).

A change of the trajectory holds from the device time ``switch_after_s`` on, when that is still
ahead (set both in one request: a study changes the dot between trials at a device-time
instant), else from now; its phase starts there. The node then publishes the new trajectory
and that instant on ``/bam/target/trajectory`` (:class:`bam_msgs_py.target_switch.TargetSwitch`,
latched): on the simulated BAM the simulated operator follows the dot from the same sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from bam_bringup.task import TaskState
from bam_bringup.task_settings import TaskSettings
from bam_msgs_py.convert import joint_state_from_msg, ns_to_stamp
from bam_msgs_py.diagnostics import DiagnosticsPublisher, dict_status, health_status, status_label
from bam_msgs_py.names import BASE_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.node_process import run_nodes
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, SWITCH_QOS
from bam_msgs_py.settings import merge, to_dict
from bam_msgs_py.target_switch import STATUS_NAME as SWITCH_STATUS
from bam_msgs_py.target_switch import TargetSwitch
from bam_sim import TargetTrajectory, TrajectoryParams, load_sim_params


class TaskNode(Node):
    """Oscillating-dot target and markers (module docstring)."""

    def __init__(self, *, node_name: str = NodeNames.TASK, **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self._settings = ParameterBinding(
            self, TaskSettings(), validate=lambda m: merge(TaskSettings(), m)
        )
        s = self._settings.value
        traj = load_sim_params(s.sim_config or None).trajectory
        self._traj_params = ParameterBinding(
            self, traj, validate=lambda m: merge(TrajectoryParams(), m), on_change=self._on_traj
        )
        self.task = TaskState(TargetTrajectory(self._traj_params.value))
        self._pub_switch = self.create_publisher(
            DiagnosticArray, Topics.TARGET_TRAJECTORY, SWITCH_QOS
        )
        self._target = PointStamped()
        self._target.header.frame_id = BASE_FRAME
        self._markers = MarkerArray()
        self._markers.markers = [
            self._marker(0, "target", (1.0, 0.2, 0.2), 0.04),
            self._marker(1, "grip", (0.2, 0.6, 1.0), 0.03),
        ]
        self._pub_target = self.create_publisher(PointStamped, Topics.TARGET, STATE_QOS)
        self._pub_markers = self.create_publisher(MarkerArray, Topics.MARKERS, STATE_QOS)
        self.create_subscription(JointState, Topics.JOINT_STATES, self._on_joint_state, SENSOR_QOS)
        self.create_timer(1.0 / s.rate_hz, self._tick)
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(
            lambda: health_status(f"{status_label(self)}: state", self.task.health()), "state"
        )

    @staticmethod
    def _marker(mid: int, ns: str, rgb: tuple[float, float, float], size: float) -> Marker:
        m = Marker()
        m.header.frame_id = BASE_FRAME
        m.ns, m.id = ns, mid
        m.type, m.action = Marker.SPHERE, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = size
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = 1.0
        return m

    def _on_traj(self, params: TrajectoryParams) -> None:
        # rclpy has stored every parameter of the request by now: switch_after_s of the same set
        after_s = float(self.get_parameter("switch_after_s").value)
        now_ns = self.get_clock().now().nanoseconds
        from_ns = self.task.switch(TargetTrajectory(params), now_ns, round(after_s * 1e9))
        switch = TargetSwitch(from_ns, to_dict(params))
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_stamp(from_ns, msg.header.stamp)
        msg.status = [dict_status(SWITCH_STATUS, switch.to_values())]
        self._pub_switch.publish(msg)
        self.get_logger().info(
            f"trajectory: {params.axis} dot from device time {from_ns * 1e-9:.3f} s"
        )

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q = joint_state_from_msg(msg).position
        except ContractError:
            self.task.rejected()
            return
        self.task.joint_state(q)

    def _tick(self) -> None:
        now = self.get_clock().now()
        x, y, z = self.task.tick(now.nanoseconds)
        stamp = now.to_msg()
        self._target.header.stamp = stamp
        pt = self._target.point
        pt.x, pt.y, pt.z = x, y, z
        self._pub_target.publish(self._target)
        target, grip = self._markers.markers
        target.header.stamp = stamp
        target.pose.position.x, target.pose.position.y, target.pose.position.z = x, y, z
        if self.task.grip is not None:
            grip.header.stamp = stamp
            grip.pose.position.x, grip.pose.position.y, grip.pose.position.z = self.task.grip
            grip.action = Marker.ADD
        else:
            grip.action = Marker.DELETE
        self._pub_markers.publish(self._markers)


def main(argv: Sequence[str] | None = None) -> int:
    """``task --ros-args [-p amplitude:=0.2 ...] [-p use_sim_time:=true]``."""
    return run_nodes(lambda _args: [TaskNode()], argv)
