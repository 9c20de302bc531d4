"""The driver's ``/diagnostics`` statuses as plain values (no ROS import).

Each function returns a :class:`bam_msgs_py.health.Health`; the driver node names it
``<node>: state``, ``guard`` or ``can`` and publishes it (the loop status comes from
``bam_msgs_py.diagnostics.loop_status`` in real time, from
:meth:`bam_driver.lockstep.LockstepScheduler.health` in lockstep; the commander status from
:meth:`bam_driver.commander_policy.CommanderPolicy.health`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from bam_driver.driver_core import DriverCore
from bam_driver.passivity_guard import PassivityGuard
from bam_msgs_py.health import ERROR, OK, WARN, Health

__all__ = ["can_health", "guard_health", "state_health"]


LIFECYCLE_MESSAGES = {
    "inactive": "WARN: inactive (software stop): safe command applied, commands refused",
    "unconfigured": "WARN: unconfigured: backend closed, nothing commanded",
    "finalized": "WARN: finalized: backend closed",
}
"""The ``<driver>: state`` message of each lifecycle state but active (a latched fault's wins)."""


def state_health(
    core: DriverCore | None,
    safe: bool | None,
    values: Mapping[str, Any],
    lifecycle: str = "active",
) -> Health:
    """The driver's state: its ``lifecycle`` state (``unconfigured``, ``inactive``, ``active``,
    ``finalized``), ``values`` (the node's: backend, lockstep, counts, last error, latency) with
    DriverCore's counters, the command-stamp gate's counts, the watchdog (``safe`` of the last
    frame, None before the first), the latched fault and the tare. ERROR while a fault is
    latched (the driver is then unconfigured, its backend kept open for the safe command, until a
    configure resets it), WARN while not active or while the safe command is applied."""
    if core is None:
        out0 = {**values, "lifecycle": lifecycle, "safe": True, "fault": ""}
        return Health(out0, WARN, LIFECYCLE_MESSAGES.get(lifecycle, f"WARN: {lifecycle}"))
    core_values = {**core.counters, **core.command_counts}
    out: dict[str, Any] = {**core_values, **values, "lifecycle": lifecycle}
    stale = safe is None or safe
    tare = core.tare_result
    out.update(
        watchdog="stale (safe command)" if stale else "commanding",
        safe=bool(stale),
        fault=core.fault,
        tare="none" if tare is None else tare.status,
    )
    if core.fault:
        return Health(
            out,
            ERROR,
            f"fault: {core.fault} ({lifecycle}; safe command applied until a configure, "
            "or ~/reset, resets it)",
        )
    if lifecycle != "active":
        return Health(out, WARN, LIFECYCLE_MESSAGES.get(lifecycle, f"WARN: {lifecycle}"))
    if stale:
        return Health(out, WARN, "WARN: no fresh command, safe command applied")
    return Health(out, OK)


def guard_health(guard: PassivityGuard) -> Health:
    """The passivity guard and energy tank of this session (bags carry them): WARN while the
    guard is disabled or has clamped a motor command. ``tank_min_j`` is the lowest level the
    tank has reached; ``withheld_j`` the compensation work its clamps withheld; ``motor_work_j``
    the motor's whole work (hold included), ``net_motor_j`` its work beyond the hold."""
    st = guard.state
    values: dict[str, Any] = {
        "enabled": guard.params.enabled,
        "guard_cycles": st.cycles,
        "guard_clamped": st.clamped,
        "tank_limited": st.tank_limited,
        "tank_level_j": st.tank_level_j,
        "tank_min_j": st.tank_min_j,
        "tank_initial_j": guard.params.tank_initial_j,
        "tank_max_j": guard.params.tank_max_j,
        "motor_work_j": st.motor_work_j,
        "injected_j": st.injected_j,
        "credited_j": st.credited_j,
        "net_motor_j": st.net_motor_j,
        "withheld_j": st.withheld_j,
    }
    if not guard.params.enabled:
        return Health(values, WARN, "passivity guard disabled")
    if st.clamped:
        return Health(values, WARN, f"{st.clamped} motor commands clamped")
    return Health(values, OK)


def can_health(backend: Any) -> Health:
    """backend can (a :class:`bam_driver.can.backend.CanBackend`): latched faults (code, source,
    detail, cycle), the latch's counts per code, the frame counters and the drive's CiA 402
    state; ERROR while a fault is latched (until ``~/reset``)."""
    faults = backend.faults()
    values: dict[str, Any] = {
        "faults": len(faults),
        "fault_codes": ",".join(f.code.value for f in faults),
        "cycle": backend.cycle,
        "drive_state": backend.motor.state,
    }
    for i, f in enumerate(faults[:8]):
        values[f"fault_{i}"] = str(f)
    values.update(backend.counters)
    values.update({f"latched_{k}": v for k, v in backend.latch.counts.items()})
    if faults:
        return Health(values, ERROR, f"latched: {faults[0]} (until ~/reset)")
    return Health(values, OK)
