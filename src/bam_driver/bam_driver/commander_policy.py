"""The one-commander rule of the driver (no ROS import).

Exactly one node may publish ``/bam/command``: ``expected_commander``, in the driver's own
namespace (a node of that name in another graph's namespace is a rogue too).
:class:`CommanderPolicy` is fed, at every graph check (the driver node: 20 Hz, steady clock),
the publishers of that topic
as (namespace, node name) pairs, and decides whether commands are refused:

- more than one publisher, or one from another node: a **fault** (``commander_faults``; the
  node drops the command it holds, so the safe command is applied, and logs it); commands are
  refused (``commands_refused``) until the graph has been right for ``recover_checks`` checks in
  a row (``commander_recoveries``), so a glitch of the graph cache does not let a rogue through;
- no publisher is not a fault (the command watchdog handles silence);
- a lone publisher whose node name discovery has not delivered yet
  (:data:`UNKNOWN_NODE_NAME`) is refused without a fault event: every node starts that way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

from bam_msgs_py.health import ERROR, OK, Health
from bam_msgs_py.names import Topics, namespace_of, resolve

__all__ = ["RECOVER_CHECKS", "UNKNOWN_NODE_NAME", "CommanderPolicy"]

UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"
"""What the ROS graph reports as the node name of an endpoint discovered before its node."""
RECOVER_CHECKS = 10
"""Checks in a row the graph must be right before commands are accepted again (0.5 s at 20 Hz)."""

Event = Literal["", "fault", "recovered"]


class CommanderPolicy:
    """The one-commander rule (module docstring); ``fault`` says why commands are refused
    ("" = the graph is right)."""

    def __init__(
        self, expected: str, recover_checks: int = RECOVER_CHECKS, namespace: str = "/"
    ) -> None:
        self.expected = expected
        self.namespace = namespace_of(namespace)
        self.recover_checks = int(recover_checks)
        self.fault = ""
        self.publishers: list[str] = []
        """The last check's publishers as ``namespace/name``, sorted."""
        self.counts = dict.fromkeys(
            ("commands_refused", "commander_faults", "commander_recoveries"), 0
        )
        self._identifying = False  # a lone command publisher of still unknown name
        self._good = 0

    @property
    def refusing(self) -> bool:
        """Commands are refused now (a fault, or the lone publisher is not identified yet)."""
        return bool(self.fault) or self._identifying

    def admits(self) -> bool:
        """A command arrived: False (counted in ``commands_refused``) while refusing."""
        if self.fault or self._identifying:
            self.counts["commands_refused"] += 1
            return False
        return True

    def check(self, publishers: Sequence[tuple[str, str]]) -> Event:
        """One graph check with the (namespace, node name) of every ``/bam/command`` publisher:
        ``"fault"`` when the rule has just been broken, ``"recovered"`` when commands are
        accepted again, else ``""``."""
        names = sorted(f"{ns.rstrip('/')}/{name}" for ns, name in publishers)
        self.publishers = names
        unknown = len(publishers) == 1 and publishers[0][1] == UNKNOWN_NODE_NAME
        why = ""
        if len(names) > 1:
            topic = resolve(Topics.COMMAND, self.namespace)
            why = f"{len(names)} publishers on {topic}: {', '.join(names)}"
        elif (
            names
            and not unknown
            and (
                publishers[0][1] != self.expected
                or namespace_of(publishers[0][0]) != self.namespace
            )
        ):
            why = (
                f"command publisher {names[0]} is not the expected commander "
                f"{resolve(self.expected, self.namespace)}"
            )
        if unknown and not self.fault:
            self._identifying = True  # refuse until the name is known
            self._good = 0
            return ""
        self._identifying = False
        if why:
            self._good = 0
            event: Event = "" if self.fault else "fault"
            if event:
                self.counts["commander_faults"] += 1
            self.fault = why
            return event
        if self.fault and not unknown:
            self._good += 1
            if self._good >= self.recover_checks:
                self.fault = ""
                self.counts["commander_recoveries"] += 1
                return "recovered"
        return ""

    def health(self, gate_counts: dict[str, int], commands_rejected: int) -> Health:
        """The ``<driver>: commander`` status, with the command-stamp gate's refusals
        (DriverCore.command_counts) and the commands the node could not parse."""
        values: dict[str, Any] = {
            "expected": self.expected,
            "publishers": ", ".join(self.publishers),
            "refusing": bool(self.fault),
            "reason": self.fault,
            "commander_faults": self.counts["commander_faults"],
            "commander_recoveries": self.counts["commander_recoveries"],
            "commands_refused": self.counts["commands_refused"],
            "commands_future": gate_counts["commands_future"],
            "commands_past": gate_counts["commands_past"],
            "commands_rejected": commands_rejected,
        }
        if self.fault:
            return Health(values, ERROR, f"refusing commands (safe state): {self.fault}")
        return Health(values, OK)
