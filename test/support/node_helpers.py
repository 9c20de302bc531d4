"""Helpers of the node tests: diagnostics lookup, standard launches (real processes)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import DEFAULT_TIMEOUT, wait_for

from bam_msgs_py.names import Topics
from bam_msgs_py.qos import STATE_QOS

DRIVER_ARGS = ["--ros-args", "--params-file", "config/driver.yaml"]
CONTROLLER_ARGS = ["--ros-args", "--params-file", "config/controller.yaml"]
VE_ARGS = ["--ros-args", "--params-file", "config/ve.yaml"]


class Diagnostics:
    """Latest DiagnosticStatus values per status name, from /diagnostics."""

    def __init__(self, ros_context: Any) -> None:
        self.collector = ros_context.subscribe(DiagnosticArray, Topics.DIAGNOSTICS, STATE_QOS)

    def latest(self, name: str) -> dict[str, str] | None:
        for msg in reversed(self.collector.messages):
            for status in msg.status:
                if status.name == name:
                    values = {kv.key: kv.value for kv in status.values}
                    values["_level"] = int.from_bytes(bytes(status.level), "little")
                    values["_message"] = status.message
                    return values
        return None

    def wait(
        self,
        name: str,
        predicate: Any = lambda v: True,
        timeout: float = DEFAULT_TIMEOUT,
        also: tuple[str, ...] = (),
    ) -> dict[str, str]:
        """Wait for a status ``name`` whose values satisfy ``predicate``; return its values. A
        timeout names the latest values of ``name`` and of the statuses ``also``."""

        def check() -> dict[str, str] | None:
            v = self.latest(name)
            return v if v is not None and predicate(v) else None

        def detail() -> str:
            return "; ".join(f"status {n!r}: {self.latest(n)}" for n in (name, *also))

        return wait_for(check, timeout, 0.1, detail)
