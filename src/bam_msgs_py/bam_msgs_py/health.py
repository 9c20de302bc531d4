"""What a node's ``/diagnostics`` status says, as plain values (no ROS import).

The cores build a :class:`Health` (level, message, key/value pairs); the node turns it into a
``diagnostic_msgs/DiagnosticStatus`` named ``"<node>: <component>"`` with
:func:`bam_msgs_py.diagnostics.health_status`. So every level decision of a status is reachable
by a unit test without ROS. :class:`ExecStats` keeps the execution (or latency) times such a
status reports; :class:`Log` is what a core logs to (the node passes its rclpy logger).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol

import numpy as np

__all__ = ["ERROR", "OK", "STALE", "WARN", "ExecStats", "Health", "Log"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
"""The levels of diagnostic_msgs/DiagnosticStatus (byte values), as ints."""


class Health(NamedTuple):
    """One status: ``values`` (key → value; floats are shown to 6 digits, bools as true/false),
    ``level`` (:data:`OK` .. :data:`STALE`) and ``message`` ("" = the level's name)."""

    values: Mapping[str, Any]
    level: int = OK
    message: str = ""


class Log(Protocol):
    """A logger as a core uses it (an rclpy logger has these; ``warning(...,
    throttle_duration_sec=1.0)`` says a repeated warning at most once a second)."""

    def info(self, message: str, **kwargs: Any) -> Any: ...

    def warning(self, message: str, **kwargs: Any) -> Any: ...

    def error(self, message: str, **kwargs: Any) -> Any: ...


class ExecStats:
    """Execution times (ns) of a callback in a preallocated ring; percentiles on demand (µs)."""

    def __init__(self, window: int = 4096) -> None:
        # a list, not an array: a store into a list is several times cheaper than into an int64
        # array, and record() runs every cycle on the 1 kHz paths
        self._size = int(window)
        self._buf: list[int] = [0] * self._size
        self._n = 0

    def record(self, ns: int) -> None:
        self._buf[self._n % self._size] = ns
        self._n += 1

    def snapshot(self, prefix: str = "exec") -> dict[str, float]:
        """``{prefix}_p50_us``, ``_p99_us``, ``_max_us``, ``_mean_us`` (µs) over the window."""
        n = min(self._n, self._size)
        if n == 0:
            return {
                f"{prefix}_p50_us": 0.0,
                f"{prefix}_p99_us": 0.0,
                f"{prefix}_max_us": 0.0,
                f"{prefix}_mean_us": 0.0,
            }
        v = np.array(self._buf[:n], dtype=np.int64)
        p50, p99 = np.percentile(v, (50.0, 99.0))
        return {
            f"{prefix}_p50_us": float(p50) / 1e3,
            f"{prefix}_p99_us": float(p99) / 1e3,
            f"{prefix}_max_us": float(v.max()) / 1e3,
            f"{prefix}_mean_us": float(v.mean()) / 1e3,
        }
