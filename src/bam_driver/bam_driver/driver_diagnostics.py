"""The BAM driver node's diagnostics (``/diagnostics``, 1 Hz): its statuses, in this order.

- ``<driver>: loop``: the real-time loop's timing (:func:`bam_msgs_py.diagnostics.loop_status`),
  or in lockstep the scheduler's health (steps, timeouts, the recorder gate);
- ``<driver>: state``: :func:`bam_driver.driver_status.state_health` with the node's counters
  (commands refused while inactive, rejected; the last software stop: its cycles and motor
  command, N·m; the lockstep steps and timeouts; the command latency: sample published →
  answering command received, steady clock, ns) and the commanding state of the lifecycle;
- ``<driver>: guard``: the passivity guard (:func:`~bam_driver.driver_status.guard_health`),
  while configured;
- ``<driver>: commander``: the one-commander rule and the core's command counts;
- ``<driver>: protections``: the weakened protections (read-only settings: for the driver's
  life);
- ``<driver>: can`` (backend ``can`` only): the bus and its devices, while configured.

The statuses are built from the node's own state when the publisher asks (no copy kept here).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from bam_driver.driver_status import can_health, guard_health, state_health
from bam_msgs_py.diagnostics import DiagnosticsPublisher, health_status, loop_status, status_label
from bam_msgs_py.protections import COMPONENT as PROTECTIONS
from bam_msgs_py.protections import protections_health

if TYPE_CHECKING:
    from bam_driver.driver_node import DriverNode

__all__ = ["driver_diagnostics"]


def driver_diagnostics(node: DriverNode) -> DiagnosticsPublisher:
    """The node's :class:`~bam_msgs_py.diagnostics.DiagnosticsPublisher` with every status of
    the module docstring added (the node's ``protections`` and settings already set)."""
    diag = DiagnosticsPublisher(node)
    name = status_label(node)
    diag.add(lambda: _loop(node, f"{name}: loop"), "loop")
    diag.add(lambda: health_status(f"{name}: state", _state(node)), "state")
    diag.add(
        lambda: (
            None
            if node.core is None
            else health_status(f"{name}: guard", guard_health(node.core.guard))
        ),
        "guard",
    )
    diag.add(lambda: health_status(f"{name}: commander", _commander(node)), "commander")
    diag.add(
        lambda: health_status(
            f"{name}: {PROTECTIONS}", protections_health(node.protections.active)
        ),
        PROTECTIONS,
    )
    if node._settings.value.backend == "can":
        diag.add(
            lambda: (
                None
                if node.backend is None
                else health_status(f"{name}: can", can_health(node.backend))
            ),
            "can",
        )
    return diag


def _loop(node: DriverNode, name: str) -> Any:
    if node.lockstep:
        return health_status(name, node.scheduler.health())
    return loop_status(name, node._loop.stats())


def _state(node: DriverNode) -> Any:
    frame = node._frame
    return state_health(
        node.core,
        None if frame is None else bool(frame.safe),
        {
            "commands_refused_inactive": node.commands_refused_inactive,
            "lifecycle_since_ns": node.lifecycle_since_ns,
            "last_stop_cycles": node.last_stop_cycles,
            "last_stop_motor_nm": node.last_stop_motor_nm,
            "backend": node._settings.value.backend,
            "lockstep": node.lockstep,
            "commands_rejected": node.commands_rejected,
            "lockstep_timeouts": node.scheduler.timeouts,
            "lockstep_steps": node.scheduler.steps,
            **node.commander.counts,
            "last_error": node.last_error,
            **node._latency.snapshot("latency"),
        },
        lifecycle=node.commanding_state,
    )


def _commander(node: DriverNode) -> Any:
    counts = {} if node.core is None else node.core.command_counts
    return node.commander.health(counts, node.commands_rejected)
