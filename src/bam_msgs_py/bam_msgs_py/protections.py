"""Weakened protections, said loudly and recorded (no ROS import).

A safety layer switched off or a bound lifted (the driver's passivity guard disabled, Kc above
the passivity bound (6), the enable ramp off, ...) is a :class:`Weakening`: which protection,
the setting that weakened it, and what follows for the user. Each node computes its own list
from its settings (``GuardParams.weakenings()``, ``ControllerParams.weakenings()``) and

* logs each one when it starts, at ERROR or WARN, naming the protection and its consequence,
  and says when it ends (:class:`ProtectionLog`);
* publishes the status ``<node>: protections`` on ``/diagnostics`` (:func:`protections_health`):
  WARN or ERROR for as long as one lasts, OK with ``weakened 0`` otherwise. Every bag records
  ``/diagnostics``, so the session's own recording says when each protection was weakened;
  the passivity audit of ``bam analyze`` reports it
  (:func:`bam_session.node_statuses.protection_events`).

The status keys: ``weakened`` (how many), and per weakening ``weakened_<i>`` (its text) — the
contract the bag analysis reads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from bam_msgs_py.health import ERROR, OK, WARN, Health, Log

__all__ = ["COMPONENT", "ProtectionLog", "Weakening", "protections_health"]

COMPONENT = "protections"
"""The status name's component: ``<node>: protections``."""


@dataclass(frozen=True)
class Weakening:
    """One weakened protection: ``protection`` (what it is, e.g. "passivity guard"),
    ``setting`` (what weakened it, e.g. "guard.enabled = false"), ``consequence`` (what follows
    for the user) and ``level`` (:data:`~bam_msgs_py.health.WARN` or
    :data:`~bam_msgs_py.health.ERROR`)."""

    protection: str
    setting: str
    consequence: str
    level: int = WARN

    def text(self) -> str:
        """One line: ``<protection> weakened (<setting>): <consequence>``."""
        return f"{self.protection} weakened ({self.setting}): {self.consequence}"


def protections_health(weakenings: Sequence[Weakening]) -> Health:
    """The ``<node>: protections`` status: the worst level of the weakenings (OK when there is
    none), ``weakened`` and ``weakened_<i>``."""
    values: dict[str, Any] = {"weakened": len(weakenings)}
    for i, w in enumerate(weakenings):
        values[f"weakened_{i}"] = w.text()
    if not weakenings:
        return Health(values, OK, "all protections in force")
    level = ERROR if any(w.level >= ERROR for w in weakenings) else WARN
    return Health(values, level, "weakened: " + "; ".join(w.protection for w in weakenings))


class ProtectionLog:
    """Logs each weakening once when it starts (ERROR or WARN) and once when it ends (INFO).

    ``update(weakenings)`` after every change of the settings; returns True when the set
    changed (the node then publishes its status at once)."""

    def __init__(self, log: Log) -> None:
        self._log = log
        self._active: dict[str, Weakening] = {}

    @property
    def active(self) -> list[Weakening]:
        """The weakenings in force, in the order they were reported."""
        return list(self._active.values())

    def update(self, weakenings: Sequence[Weakening]) -> bool:
        now = {w.text(): w for w in weakenings}
        for key, w in now.items():
            if key not in self._active:
                if w.level >= ERROR:
                    self._log.error(w.text())
                else:
                    self._log.warning(w.text())
        for key, w in self._active.items():
            if key not in now:
                self._log.info(f"{w.protection} back in force (no longer {w.setting})")
        changed = list(now) != list(self._active)
        self._active = now
        return changed
