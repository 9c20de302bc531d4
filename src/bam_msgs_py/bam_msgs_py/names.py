"""Names, frames and topics shared by every bam node (no ROS import).

Joint order is (yaw θ, pitch φ, linear r) everywhere: arrays, messages, parameters.
Actuator order is (brake on yaw, brake on pitch, brake on linear, motor on linear).

Actuator command units (``/bam/command``, ``effort`` field), all at the actuator shaft:
- brakes: torque magnitude in N·m, ≥ 0. A brake can only resist motion, so it has no sign.
- motor: signed torque in N·m; positive drives r outward (extends the arm).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Final


class ContractError(ValueError):
    """A message or value that breaks the bam contract (names, length, frame, finiteness, range)."""


class StartupError(RuntimeError):
    """A node that cannot start: a device or file it needs cannot be opened. The message is one
    line naming what and why; ``node`` names the node (its logger), if known.
    :func:`bam_msgs_py.node_process.run_nodes` logs it as one ERROR line and exits 2."""

    def __init__(self, message: str, node: str | None = None) -> None:
        super().__init__(message)
        self.node = node


JOINT_NAMES: Final[tuple[str, str, str]] = ("yaw", "pitch", "linear")
N_JOINTS: Final[int] = 3
YAW, PITCH, LINEAR = 0, 1, 2

ACTUATOR_NAMES: Final[tuple[str, str, str, str]] = (
    "brake_yaw",
    "brake_pitch",
    "brake_linear",
    "motor_linear",
)
N_ACTUATORS: Final[int] = 4
BRAKE_YAW, BRAKE_PITCH, BRAKE_LINEAR, MOTOR_LINEAR = 0, 1, 2, 3

BASE_FRAME: Final[str] = "bam_base"
"""Fixed frame at the shoulder: x forward, y left, z up; yaw about z, pitch is elevation."""
FT_FRAME: Final[str] = "bam_ft_sensor"
"""ATI Mini45 frame at the grip: x along the arm (radial), y azimuthal, z elevation direction."""


class Topics:
    """Topic names. Nothing outside bam_msgs_py spells a topic name.

    The device's topics are *relative* (``bam/joint_states``): a node resolves them in its own
    namespace, so the graph of ``ros2 launch bam_bringup graph.launch.py namespace:=left`` talks
    on ``/left/bam/joint_states`` and two devices (or a device and its simulated twin) share a
    ROS domain. In the root namespace they are ``/bam/...``, as before. ``/diagnostics``,
    ``/clock`` and ``/parameter_events`` stay global, the ROS convention (a status names its
    node's namespace: :func:`node_label`). A bag holds the resolved names (what ``ros2 bag
    record`` writes); :func:`bag_topic_keys` maps them back.
    """

    JOINT_STATES: Final[str] = "bam/joint_states"
    """sensor_msgs/JointState: yaw, pitch, linear position (rad, rad, m) and velocity."""
    WRENCH: Final[str] = "bam/wrench"
    """geometry_msgs/WrenchStamped in FT_FRAME: the force (N) and torque (N·m) the user applies."""
    VE_WRENCH: Final[str] = "bam/ve/wrench"
    """geometry_msgs/WrenchStamped in BASE_FRAME: f_ve, the force (N) the VE wants on the user."""
    COMMAND: Final[str] = "bam/command"
    """sensor_msgs/JointState named by ACTUATOR_NAMES: effort per actuator (N·m)."""
    ACTUATOR_STATE: Final[str] = "bam/actuator_state"
    """sensor_msgs/JointState named by ACTUATOR_NAMES: measured coil current (A) in ``effort``."""
    TARGET: Final[str] = "bam/target"
    """geometry_msgs/PointStamped in BASE_FRAME: the trajectory-task target (m)."""
    TARGET_TRAJECTORY: Final[str] = "bam/target/trajectory"
    """diagnostic_msgs/DiagnosticArray: the dot's trajectory from a device-time instant on,
    published by the task node when it changes (:mod:`bam_msgs_py.target_switch`); latched."""
    MARKERS: Final[str] = "bam/markers"
    """visualization_msgs/MarkerArray: target and grip position for RViz."""
    DIAGNOSTICS: Final[str] = "/diagnostics"
    CLOCK: Final[str] = "/clock"
    STUDY_TRIAL: Final[str] = "bam/study/trial"
    """diagnostic_msgs/DiagnosticArray: a study's trial marks (start, end, abort) and conditions
    (:mod:`bam_msgs_py.study_marks`), stamped with the device time of the event."""
    PARAMETER_EVENTS: Final[str] = "/parameter_events"
    """rcl_interfaces/ParameterEvent (:data:`PARAMETER_EVENT_TYPE`): every node's parameter
    declarations and changes; the recorder records it beside :data:`TOPIC_TYPES`."""
    DRIVER_TRANSITIONS: Final[str] = "bam_driver/transition_event"
    """lifecycle_msgs/TransitionEvent: the managed driver's state changes (what
    ``rclpy.lifecycle`` publishes on ``~/transition_event`` of the node named
    :attr:`NodeNames.DRIVER`); the controller resets its integrators when the driver is active
    again. Not part of a session's bag (the driver's status carries its lifecycle state)."""
    RECORDER_PROGRESS: Final[str] = "bam/recorder/progress"
    """builtin_interfaces/Time: the newest sample stamp a recorder has written on every live
    stream (a lockstep driver never runs more than ``lockstep_recorder_window_s`` ahead of it);
    :data:`RECORDING_DONE_STAMP_NS` once it records no more. Not part of a session's bag."""


RECORDING_DONE_STAMP_NS: Final[int] = (2**31 - 1) * 1_000_000_000
"""The progress (``Topics.RECORDER_PROGRESS``, ns; the largest builtin_interfaces/Time seconds) of
a recorder that records no more: no step is ever held for it."""

TOPIC_TYPES: Final[dict[str, str]] = {
    Topics.JOINT_STATES: "sensor_msgs/msg/JointState",
    Topics.WRENCH: "geometry_msgs/msg/WrenchStamped",
    Topics.VE_WRENCH: "geometry_msgs/msg/WrenchStamped",
    Topics.COMMAND: "sensor_msgs/msg/JointState",
    Topics.ACTUATOR_STATE: "sensor_msgs/msg/JointState",
    Topics.TARGET: "geometry_msgs/msg/PointStamped",
    Topics.MARKERS: "visualization_msgs/msg/MarkerArray",
    Topics.DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    Topics.STUDY_TRIAL: "diagnostic_msgs/msg/DiagnosticArray",
    Topics.TARGET_TRAJECTORY: "diagnostic_msgs/msg/DiagnosticArray",
}
"""Every topic a session consists of, with its ROS type (what a recorder subscribes to)."""

PARAMETER_EVENT_TYPE: Final[str] = "rcl_interfaces/msg/ParameterEvent"
"""The type of :attr:`Topics.PARAMETER_EVENTS`."""

STREAM_TOPICS: Final[tuple[str, ...]] = (
    Topics.JOINT_STATES,
    Topics.WRENCH,
    Topics.VE_WRENCH,
    Topics.COMMAND,
)
"""The 1 kHz streams: one message per driver cycle, each stamped with the cycle's sensor stamp."""

FUTURE_STAMP_TOLERANCE_NS: Final[int] = 250_000_000
"""An input stamped more than this after the receiving node clock's now is from the future:
rejected and counted (the driver stamps with the same clock, or with the sim time every node reads
on ``/clock``), so a forged far-future stamp cannot make every later real sample look old."""


def namespace_of(namespace: str) -> str:
    """A ROS namespace in its absolute form: ``""``/``"/"`` → ``"/"``, ``"left"`` → ``"/left"``.

    Raises ContractError for a name ROS would refuse (tokens of letters, digits and ``_``, not
    starting with a digit)."""
    ns = "/" + namespace.strip("/")
    tokens = ns.strip("/").split("/") if ns != "/" else []
    for token in tokens:
        if not (
            token
            and (token[0].isalpha() or token[0] == "_")
            and all(c.isascii() and (c.isalnum() or c == "_") for c in token)
        ):
            raise ContractError(
                f"namespace {namespace!r}: each part must be ASCII letters, digits and _ "
                "(not starting with a digit)"
            )
    return ns


def resolve(topic: str, namespace: str = "/") -> str:
    """The absolute name a node in ``namespace`` gives ``topic`` (a :class:`Topics` name):
    ``resolve(Topics.COMMAND, "/left")`` is ``/left/bam/command``; a global topic stays."""
    if topic.startswith("/"):
        return topic
    ns = namespace_of(namespace)
    return f"{ns.rstrip('/')}/{topic}"


def node_label(namespace: str, name: str) -> str:
    """How a node is named in a ``/diagnostics`` status and a bag's parameter events: its fully
    qualified name without the leading ``/`` (``bam_driver``; ``left/bam_driver``)."""
    return f"{namespace_of(namespace).strip('/')}/{name}".lstrip("/")


def label_in(label: str, namespace: str) -> str | None:
    """The node name of a :func:`node_label` (or a status name ``label: part``) that belongs
    to ``namespace``, without it; None for another namespace's."""
    prefix = namespace_of(namespace).strip("/")
    head, sep, tail = label.lstrip("/").partition(": ")
    node_ns, _, name = head.rpartition("/")
    if node_ns != prefix:
        return None
    return name + sep + tail


def bag_namespaces(topics: Iterable[str]) -> list[str]:
    """The namespaces whose driver streams a bag holds (by :attr:`Topics.JOINT_STATES`)."""
    tail = "/" + Topics.JOINT_STATES
    return sorted(namespace_of(t[: -len(tail)]) for t in topics if t.endswith(tail))


def bag_topic_keys(
    topics: Iterable[str], namespace: str | None = None
) -> tuple[str, dict[str, str]]:
    """(namespace, {bag topic: :class:`Topics` name}) for the session of one graph in a bag.

    ``namespace`` None: the one graph the bag holds (root if none); a bag of several graphs
    (two namespaced graphs recorded together) must be told which: ContractError names them."""
    topics = list(topics)
    if namespace is None:
        found = bag_namespaces(topics)
        if len(found) > 1:
            raise ContractError(
                f"the bag holds the graphs of namespaces {', '.join(found)}: choose one "
                "(--namespace)"
            )
        namespace = found[0] if found else "/"
    ns = namespace_of(namespace)
    keys = {resolve(t, ns): t for t in (*TOPIC_TYPES, Topics.PARAMETER_EVENTS)}
    return ns, {t: keys[t] for t in topics if t in keys}


class Services:
    """Service names, relative to the node that offers them (``~/``)."""

    TARE: Final[str] = "~/tare"
    ENABLE: Final[str] = "~/enable"
    RESET: Final[str] = "~/reset"


class NodeNames:
    """Default node names."""

    DRIVER: Final[str] = "bam_driver"
    CONTROLLER: Final[str] = "bam_controller"
    TASK: Final[str] = "bam_task"
    RECORDER: Final[str] = "bam_recorder"

    @staticmethod
    def virtual_env(kind: str) -> str:
        """Node name of a virtual-environment renderer of the given kind."""
        return f"bam_ve_{kind}"


class Executables:
    """Every executable of the stack as (package, executable): what ``ros2 run PACKAGE
    EXECUTABLE``, launch files and ``bam demo`` start."""

    DRIVER: Final[tuple[str, str]] = ("bam_driver", "driver")
    CONTROLLER: Final[tuple[str, str]] = ("bam_control", "controller")
    TASK: Final[tuple[str, str]] = ("bam_bringup", "task")
    CONTAINER: Final[tuple[str, str]] = ("bam_bringup", "container")
    RECORDER: Final[tuple[str, str]] = ("bam_session", "recorder")
    SIM_FIRMWARE: Final[tuple[str, str]] = ("bam_sim", "sim_firmware")
    BAM: Final[tuple[str, str]] = ("bam_experiments", "bam")
    """The ``bam`` command line."""

    @staticmethod
    def virtual_env(kind: str) -> tuple[str, str]:
        """The renderer of one VE kind (``viscous``, ``coulomb``, ``wall``, ``free``)."""
        return ("bam_virtual_env", kind)
