"""What the nodes' ``/diagnostics`` statuses in a session bag say (no ROS import).

The readers of the statuses the bag analysis and the segmentation need, each over the bag's
``(header stamp ns, {status name: {key: value}})`` list (:func:`bam_session.bag_arrays.load_bag`):
the controller's mode and enabled state (:func:`controller_states`), the driver's lifecycle
states (:func:`driver_states`), which VE node reported when (:func:`ve_statuses`), the loop
statistics (:func:`loop_timing`), the driver's passivity guard and energy tank
(:func:`guard_figures`) and the protections a node weakened (:func:`protection_events`,
:mod:`bam_msgs_py.protections`). The contract: docs/ARCHITECTURE.md, "/diagnostics contract read
by the bag analysis".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from bam_msgs_py.names import NodeNames
from bam_msgs_py.protections import COMPONENT as PROTECTIONS

__all__ = [
    "SINCE_KEY",
    "STATUS_PERIOD_S",
    "ControllerState",
    "Diagnostics",
    "controller_states",
    "driver_states",
    "guard_figures",
    "loop_timing",
    "protection_events",
    "ve_statuses",
]

STATUS_PERIOD_S = 1.0
"""The nodes publish their statuses at 1 Hz."""

SINCE_KEY = "mode_since_ns"
"""The controller status' value: the stamp (ns) of the first sample stepped in its ``mode`` and
``enabled`` state (:meth:`bam_control.command_stage.CommandStage.health`)."""

_VE_PREFIX = NodeNames.virtual_env("")
_STATE = ": state"

Diagnostics = Sequence[tuple[int, Mapping[str, Mapping[str, str]]]]


@dataclass(frozen=True)
class ControllerState:
    """One controller status: its header stamp (ns), mode, enabled, and the sample stamp from
    which that state held (ns; None in bags of controllers that do not say)."""

    stamp_ns: int
    mode: str
    enabled: bool
    since_ns: int | None


def controller_states(diags: Diagnostics) -> list[ControllerState]:
    """The statuses with a ``mode`` value (controller first), by header stamp."""
    out = []
    for stamp, statuses in diags:
        cands = [(name, v) for name, v in statuses.items() if "mode" in v]
        if not cands:
            continue
        cands.sort(key=lambda nv: "controller" not in nv[0])
        values = cands[0][1]
        enabled = values.get("enabled", "true").strip().lower() not in ("false", "0", "no", "off")
        try:
            since: int | None = int(values[SINCE_KEY])
        except (KeyError, ValueError):
            since = None
        out.append(ControllerState(stamp, values["mode"].strip().lower(), enabled, since))
    out.sort(key=lambda x: x.stamp_ns)
    return out


def driver_states(diags: Diagnostics) -> list[tuple[int, str]]:
    """(first sample stamp ns, lifecycle state) of each commanding state the driver's status
    reports (``<driver>: state``'s ``lifecycle`` and ``lifecycle_since_ns``; a status without
    the since stamp counts from its own stamp), in the order the statuses were published (a
    since stamp is a sample's, a status stamp the node clock's: they are not ordered against
    each other), consecutive repeats dropped, the stamps made non-decreasing."""
    kept: list[tuple[int, str, bool]] = []
    for stamp, statuses in sorted(diags, key=lambda d: d[0]):
        values = statuses.get(f"{NodeNames.DRIVER}{_STATE}")
        if not values or "lifecycle" not in values:
            continue
        state = values["lifecycle"].strip().lower()
        try:
            since = int(values.get("lifecycle_since_ns", "0"))
        except ValueError:
            since = 0
        exact = since > 0
        if kept and kept[-1][1] == state:
            if exact and not kept[-1][2]:  # the status at the transition did not know it yet
                before = kept[-2][0] if len(kept) > 1 and kept[-2][2] else since
                kept[-1] = (max(since, before), state, True)
            continue
        at = since if exact else int(stamp)
        if kept and kept[-1][2]:  # after an exact since: never before it
            at = max(at, kept[-1][0])
        kept.append((at, state, exact))
    return [(at, state) for at, state, _ in kept]


def ve_statuses(diags: Diagnostics) -> list[tuple[int, str, str]]:
    """(stamp ns, node, kind) of every VE node status (``bam_ve_<kind>: state``), by stamp."""
    out = []
    for stamp, statuses in diags:
        for name, values in statuses.items():
            if name.startswith(_VE_PREFIX) and name.endswith(_STATE):
                node = name[: -len(_STATE)]
                out.append((stamp, node, str(values.get("kind") or node[len(_VE_PREFIX) :])))
    out.sort(key=lambda x: x[0])
    return out


def loop_timing(diags: list[tuple[int, dict[str, dict[str, str]]]]) -> dict[str, Any]:
    """Per status with loop statistics (``period_p50_us``...): last values and worst p99/max."""
    out: dict[str, dict[str, Any]] = {}
    for _stamp, statuses in diags:
        for name, values in statuses.items():
            if not any(k.startswith(("period_", "jitter_", "exec_")) for k in values):
                continue
            rec = out.setdefault(name, {"reports": 0, "last": {}, "worst": {}})
            rec["reports"] += 1
            for k, v in values.items():
                try:
                    x = float(v)
                except ValueError:
                    rec["last"][k] = v
                    continue
                if not math.isfinite(x):
                    continue
                rec["last"][k] = x
                if k.endswith(("_p99_us", "_max_us", "missed_rate")):
                    rec["worst"][k] = max(x, rec["worst"].get(k, -math.inf))
    return out


_GUARD_KEYS = (
    "guard_clamped",
    "tank_limited",
    "tank_level_j",
    "tank_min_j",
    "tank_initial_j",
    "tank_max_j",
    "motor_work_j",
    "injected_j",
    "credited_j",
    "net_motor_j",
    "withheld_j",
    "guard_cycles",
    "enabled",
)


def guard_figures(diags: list[tuple[int, dict[str, dict[str, str]]]]) -> dict[str, Any] | None:
    """The driver's passivity guard / energy tank as its last ``<driver>: guard`` status said
    (cumulative over the driver's life), with the lowest tank level (``tank_min_level_j``): the
    guard's own over every cycle (``tank_min_j``), else the lowest its statuses showed; and
    whether the guard was disabled in any of them (``enabled`` False); None without one."""
    last: dict[str, Any] | None = None
    low = math.inf
    reports = 0
    disabled = False
    for _stamp, statuses in diags:
        for name, values in statuses.items():
            if not name.endswith(": guard") or "guard_clamped" not in values:
                continue
            reports += 1
            rec: dict[str, Any] = {"status": name}
            for k in _GUARD_KEYS:
                v = values.get(k)
                if v is None:
                    continue
                try:
                    rec[k] = (
                        int(v)
                        if k in ("guard_clamped", "tank_limited", "guard_cycles")
                        else float(v)
                    )
                except ValueError:
                    rec[k] = v.strip().lower() in ("true", "1")
            lvl = rec.get("tank_level_j")
            if isinstance(lvl, float) and math.isfinite(lvl):
                low = min(low, lvl)
            disabled = disabled or rec.get("enabled") is False
            last = rec
    if last is None:
        return None
    last["reports"] = reports
    own = last.get("tank_min_j")
    last["tank_min_level_j"] = (
        own if isinstance(own, float) else (low if math.isfinite(low) else None)
    )
    if disabled:
        last["enabled"] = False
    return last


def protection_events(
    diags: list[tuple[int, dict[str, dict[str, str]]]],
) -> list[dict[str, Any]] | None:
    """The weakened protections the session's own ``<node>: protections`` statuses reported
    (:mod:`bam_msgs_py.protections`), one entry per node and weakening, in the order first seen:
    ``node``, ``text``, ``reports`` (how many of that node's statuses carried it), ``of`` (that
    node's statuses), ``first_ns`` / ``last_ns`` (the statuses' stamps). Empty when every
    protection was in force; None when the bag has no such status (a recording older than it)."""
    suffix = f": {PROTECTIONS}"
    totals: dict[str, int] = {}
    found: dict[tuple[str, str], dict[str, Any]] = {}
    for stamp, statuses in diags:
        for name, values in statuses.items():
            if not name.endswith(suffix):
                continue
            node = name[: -len(suffix)]
            totals[node] = totals.get(node, 0) + 1
            for key, text in values.items():
                if not key.startswith("weakened_"):
                    continue
                rec = found.setdefault(
                    (node, text), {"node": node, "text": text, "reports": 0, "first_ns": stamp}
                )
                rec["reports"] += 1
                rec["last_ns"] = stamp
    if not totals:
        return None
    out = list(found.values())
    for rec in out:
        rec["of"] = totals[rec["node"]]
    return out
