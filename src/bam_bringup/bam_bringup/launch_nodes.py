"""What both launch files build (a ROS shell: imports launch and launch_ros): a Node action per
executable, the optional recorder, and the description that declares the arguments of
:mod:`bam_bringup.launch_args` and builds the nodes from their checked values.

SIGINT (Ctrl-C) to ``ros2 launch`` stops every node (launch sends SIGINT, then SIGTERM). SIGTERM
or SIGKILL to it would leave them running, orphaned (launch on SIGTERM only cancels itself:
ros2/launch#666); so each node is told the launch process's pid and asks the kernel for SIGTERM
when its parent ends (:func:`bam_msgs_py.node_process.stop_with_launcher`): the graph stops as
cleanly as on Ctrl-C, the driver applying its safe command.

Every node runs in the ``namespace`` argument's namespace (its topics resolve there: bam's names
are relative); with a namespace ``/clock`` is remapped into it too, so two lockstep graphs keep
their device times apart. The driver is a managed node: :func:`driver` starts it as a launch_ros
``LifecycleNode`` and, with ``autostart`` (default), emits *configure* when its process starts
and *activate* when that configure has succeeded (only then: a later deactivate, the software
stop, is left alone). :func:`visualisation` adds ``robot_state_publisher`` (fed by the driver's
joint states) when it is installed, and RViz on ``rviz:=true``."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from launch import LaunchContext, LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
)
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from bam_bringup.launch_args import ARGUMENTS, LaunchSettings, resolve
from bam_msgs_py.names import Executables, NodeNames, Topics
from bam_msgs_py.names import resolve as resolve_topic
from bam_msgs_py.node_process import LAUNCHER_ENV

Action = object  # a launch action or substitution-free entity


def node(executable: tuple[str, str], s: LaunchSettings | None = None, **kwargs: object) -> Node:
    """A Node action for one of ``Executables`` (package, executable), its output on screen, in
    the graph's namespace (``s``), stopping when the launch process ends, however it ends
    (:data:`LAUNCHER_ENV` = this process's pid:
    :func:`bam_msgs_py.node_process.stop_with_launcher`).
    """
    return Node(
        package=executable[0],
        executable=executable[1],
        output="screen",
        additional_env={LAUNCHER_ENV: str(os.getpid())},
        **_namespaced(s),
        **kwargs,
    )


def params_file(s: LaunchSettings, path: Path) -> str:
    """The params file to give a node of the graph: ``path`` itself in the root namespace; else
    a copy whose node keys (``bam_controller:``) are put in the namespace (``/left/
    bam_controller:``): ROS matches a params file's key against the node's fully qualified
    name, so a file keyed for the root would silently not apply under ``namespace:=left``."""
    if s.namespace == "/":
        return str(path)
    import tempfile

    import yaml

    from bam_bringup.processes import keyed_params

    doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    keyed = keyed_params({str(k): v for k, v in doc.items()}, s.namespace)
    folder = Path(tempfile.gettempdir()) / f"bam-launch-{os.getpid()}"
    folder.mkdir(exist_ok=True)
    out = folder / f"{s.namespace.strip('/').replace('/', '_')}-{path.name}"
    out.write_text(yaml.safe_dump(keyed, sort_keys=False), encoding="utf-8")
    return str(out)


def _namespaced(s: LaunchSettings | None) -> dict[str, object]:
    if s is None or s.namespace == "/":
        return {}
    return {"namespace": s.namespace, "remappings": [(Topics.CLOCK, Topics.CLOCK.lstrip("/"))]}


def driver(s: LaunchSettings, parameters: list[object]) -> list[Action]:
    """The managed driver and, with ``autostart``, the events that configure and activate it."""
    action = LifecycleNode(
        package=Executables.DRIVER[0],
        executable=Executables.DRIVER[1],
        name=NodeNames.DRIVER,
        namespace=s.namespace,
        output="screen",
        additional_env={LAUNCHER_ENV: str(os.getpid())},
        parameters=[*parameters, {"autostart": False}],
        remappings=_namespaced(s).get("remappings", []),
    )
    if not s.autostart:
        return [
            action,
            LogInfo(
                msg=f"autostart:=false: {resolve_topic(NodeNames.DRIVER, s.namespace)} waits "
                "unconfigured (ros2 lifecycle set ... configure, then activate)"
            ),
        ]

    def change(transition: int) -> EmitEvent:
        return EmitEvent(
            event=ChangeState(
                lifecycle_node_matcher=lambda a: a is action, transition_id=transition
            )
        )

    return [
        RegisterEventHandler(
            OnStateTransition(
                target_lifecycle_node=action,
                start_state="configuring",
                goal_state="inactive",
                entities=[change(Transition.TRANSITION_ACTIVATE)],
            )
        ),
        action,
        change(Transition.TRANSITION_CONFIGURE),
    ]


def visualisation(s: LaunchSettings) -> list[Action]:
    """``robot_state_publisher`` with bam_description's URDF, fed by the driver's joint states
    (frames prefixed with the namespace: ``/tf`` is global), when it is installed; RViz with
    bam_description's config on ``rviz:=true``. Missing packages are said, not fatal."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    def installed(package: str) -> bool:
        try:
            get_package_share_directory(package)
        except (PackageNotFoundError, OSError):  # OSError: no ament index at all
            return False
        return True

    out: list[Action] = []
    prefix = "" if s.namespace == "/" else s.namespace.strip("/") + "/"
    if installed("robot_state_publisher"):
        from bam_description import robot_description

        out.append(
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                output="screen",
                parameters=[{"robot_description": robot_description(), "frame_prefix": prefix}],
                remappings=[("joint_states", Topics.JOINT_STATES)],
                **{k: v for k, v in _namespaced(s).items() if k == "namespace"},
            )
        )
    else:
        out.append(LogInfo(msg="robot_state_publisher is not installed: no /tf of the arm"))
    if s.rviz:
        if installed("rviz2"):
            from bam_description import rviz_config

            out.append(
                Node(
                    package="rviz2",
                    executable="rviz2",
                    arguments=["-d", str(rviz_config())],
                    output="screen",
                    **{k: v for k, v in _namespaced(s).items() if k == "namespace"},
                )
            )
        else:
            out.append(LogInfo(msg="rviz:=true but rviz2 is not installed"))
    return out


RECORDER_STOP_S = 30.0
"""Seconds launch waits, after SIGINT, for the recorder to finish its bag before SIGTERM."""


def recorder(s: LaunchSettings) -> list[Node]:
    """The session recorder when ``record`` is true (on sim time in lockstep), else nothing."""
    if not s.record:
        return []
    return [
        node(
            Executables.RECORDER,
            s,
            arguments=["--out", str(s.record_out)],
            parameters=[{"use_sim_time": s.lockstep}],
            # On Ctrl-C the recorder drains the streams (at most 20 s: RecorderNode.drain), asks
            # for the parameters and closes the bag: launch's default 5 s before SIGTERM would
            # cut that short on a loaded machine.
            sigterm_timeout=str(RECORDER_STOP_S),
        )
    ]


def description(nodes: Callable[[LaunchSettings], list[Action]]) -> LaunchDescription:
    """The launch arguments, then the nodes ``nodes`` builds from their resolved values."""

    def build(context: LaunchContext) -> list[Action]:
        return nodes(
            resolve({a.name: LaunchConfiguration(a.name).perform(context) for a in ARGUMENTS})
        )

    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
                for a in ARGUMENTS
            ),
            OpaqueFunction(function=build),
        ]
    )
