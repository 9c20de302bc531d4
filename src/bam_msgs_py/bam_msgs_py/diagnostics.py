"""diagnostic_msgs/DiagnosticStatus builders and a 1 Hz ``/diagnostics`` publisher for bam nodes.

Building a status (:func:`loop_status`, :func:`dict_status`, :func:`health_status` from a core's
plain :class:`~bam_msgs_py.health.Health`) needs only ``diagnostic_msgs``; the
publisher (:class:`DiagnosticsPublisher`) needs an rclpy node. Levels come from thresholds where
larger is worse (:func:`level_for`); a status takes the worst level of its checks. Every status has
``hardware_id = "bam"`` and a name ``"<node>: <component>"`` by convention.

Usage in a node::

    self._diag = DiagnosticsPublisher(self)                       # publishes every 1 s
    self._diag.add(lambda: loop_status(f"{status_label(self)}: loop", self._loop.stats()))
    self._diag.add(lambda: dict_status(f"{status_label(self)}: state", {"mode": self._mode}))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from bam_msgs_py import health
from bam_msgs_py.names import Topics, node_label
from bam_msgs_py.rt_loop import LoopStats

if TYPE_CHECKING:  # pragma: no cover
    from rclpy.node import Node

HARDWARE_ID = "bam"
OK: bytes = DiagnosticStatus.OK
WARN: bytes = DiagnosticStatus.WARN
ERROR: bytes = DiagnosticStatus.ERROR
STALE: bytes = DiagnosticStatus.STALE
_LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
_RANK = {OK: 0, WARN: 1, ERROR: 2, STALE: 3}

StatusSource = Callable[[], DiagnosticStatus | Iterable[DiagnosticStatus] | None]


def level_name(level: bytes) -> str:
    """``b'\\x01'`` → ``"WARN"``."""
    return _LEVEL_NAMES.get(bytes(level), "UNKNOWN")


def worst(levels: Iterable[bytes]) -> bytes:
    """The most severe of the given levels (OK for none)."""
    result = OK
    for lvl in levels:
        if _RANK.get(bytes(lvl), 2) > _RANK[result]:
            result = bytes(lvl)
    return result


def level_for(value: float, warn: float | None = None, error: float | None = None) -> bytes:
    """OK below ``warn``, WARN from ``warn``, ERROR from ``error`` (larger is worse; None = off).

    A non-finite value is an ERROR.
    """
    if not math.isfinite(value):
        return ERROR
    if error is not None and value >= error:
        return ERROR
    if warn is not None and value >= warn:
        return WARN
    return OK


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, bytes):
        return level_name(value)
    return str(value)


def dict_status(
    name: str,
    values: Mapping[str, Any],
    level: bytes = OK,
    message: str = "",
    hardware_id: str = HARDWARE_ID,
) -> DiagnosticStatus:
    """A DiagnosticStatus carrying ``values`` as key/value strings (floats to 6 digits).

    ``message`` defaults to the level's name.
    """
    status = DiagnosticStatus()
    status.level = bytes(level)
    status.name = name
    status.message = message or level_name(level)
    status.hardware_id = hardware_id
    status.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    return status


def health_status(name: str, h: health.Health, hardware_id: str = HARDWARE_ID) -> DiagnosticStatus:
    """The DiagnosticStatus ``name`` of a core's :class:`~bam_msgs_py.health.Health`."""
    return dict_status(name, h.values, bytes((h.level,)), h.message, hardware_id)


def checked_status(
    name: str,
    values: Mapping[str, Any],
    checks: Mapping[str, tuple[float | None, float | None]],
    hardware_id: str = HARDWARE_ID,
) -> DiagnosticStatus:
    """A status whose level is the worst of ``level_for(values[key], warn, error)`` over ``checks``.

    The message names the checks that are not OK, e.g. ``"WARN: missed_rate=0.002 (>= 0.001)"``.
    """
    levels: list[bytes] = []
    problems: list[str] = []
    for key, (warn, error) in checks.items():
        value = float(values[key])
        lvl = level_for(value, warn, error)
        levels.append(lvl)
        if lvl != OK:
            limit = error if lvl == ERROR and error is not None else warn
            problems.append(
                f"{key}={value:.6g} (>= {limit:.6g})" if limit is not None else f"{key}={value}"
            )
    level = worst(levels)
    message = level_name(level) + (": " + ", ".join(problems) if problems else "")
    return dict_status(name, values, level, message, hardware_id)


def loop_status(
    name: str,
    stats: LoopStats,
    *,
    warn_missed_rate: float | None = 0.001,
    error_missed_rate: float | None = 0.01,
    warn_jitter_p99_s: float | None = None,
    error_jitter_p99_s: float | None = None,
    warn_exec_p99_s: float | None = None,
    error_exec_p99_s: float | None = None,
    hardware_id: str = HARDWARE_ID,
) -> DiagnosticStatus:
    """Status of an :class:`~bam_msgs_py.rt_loop.RtLoop` from :meth:`RtLoop.stats`.

    The level is checked on the rolling-window missed-deadline rate (default WARN ≥ 0.1 %,
    ERROR ≥ 1 %) and optionally on the p99 jitter and p99 execution time (s). A loop that is not
    running is an ERROR. Times are reported in µs.
    """
    us = 1e6
    values: dict[str, Any] = {
        "running": stats.running,
        "realtime_sched_fifo": stats.realtime,
        "period_target_us": stats.period_s * us,
        "cycles": stats.cycles,
        "missed": stats.missed,
        "overruns": stats.overruns,
        "window_cycles": stats.window_cycles,
        "window_missed": stats.window_missed,
        "missed_rate": stats.missed_rate,
        "period_p50_us": stats.period.p50 * us,
        "period_p99_us": stats.period.p99 * us,
        "period_max_us": stats.period.max * us,
        "jitter_p50_us": stats.jitter.p50 * us,
        "jitter_p99_us": stats.jitter.p99 * us,
        "jitter_max_us": stats.jitter.max * us,
        "exec_p50_us": stats.exec.p50 * us,
        "exec_p99_us": stats.exec.p99 * us,
        "exec_max_us": stats.exec.max * us,
    }
    checks: dict[str, tuple[float | None, float | None]] = {
        "missed_rate": (warn_missed_rate, error_missed_rate),
    }
    if warn_jitter_p99_s is not None or error_jitter_p99_s is not None:
        checks["jitter_p99_us"] = (
            None if warn_jitter_p99_s is None else warn_jitter_p99_s * us,
            None if error_jitter_p99_s is None else error_jitter_p99_s * us,
        )
    if warn_exec_p99_s is not None or error_exec_p99_s is not None:
        checks["exec_p99_us"] = (
            None if warn_exec_p99_s is None else warn_exec_p99_s * us,
            None if error_exec_p99_s is None else error_exec_p99_s * us,
        )
    status = checked_status(name, values, checks, hardware_id)
    if not stats.running:
        status.level = ERROR
        status.message = "ERROR: loop not running" + (
            "" if status.message.startswith("OK") else "; " + status.message
        )
    return status


def status_label(node: Node) -> str:
    """The node part of its status names (``bam_driver``; ``left/bam_driver`` in namespace
    ``/left``): ``/diagnostics`` is global, so each status names its node's namespace
    (:func:`bam_msgs_py.names.node_label`)."""
    return node_label(node.get_namespace(), node.get_name())


class DiagnosticsPublisher:
    """Publishes one DiagnosticArray on ``/diagnostics`` every ``period_s`` from registered sources.

    A source is a callable returning a DiagnosticStatus, an iterable of them, or None. A source
    that raises becomes an ERROR status named after it, so a broken source is visible, not fatal.
    The timer runs in the node's default callback group on the node's executor.
    """

    def __init__(self, node: Node, period_s: float = 1.0, qos: Any = None) -> None:
        from bam_msgs_py.qos import STATE_QOS

        self._node = node
        self._sources: list[tuple[str, StatusSource]] = []
        self._msg = DiagnosticArray()
        self._pub = node.create_publisher(
            DiagnosticArray, Topics.DIAGNOSTICS, qos if qos is not None else STATE_QOS
        )
        self._timer = node.create_timer(period_s, self.publish_now)

    def add(self, source: StatusSource, name: str | None = None) -> None:
        """Register a status source (``name`` labels its error status if it raises)."""
        label = name or getattr(source, "__qualname__", repr(source))
        self._sources.append((label, source))

    def collect(self) -> list[DiagnosticStatus]:
        """Call every source once; the statuses they return, in registration order."""
        out: list[DiagnosticStatus] = []
        for label, source in self._sources:
            try:
                result = source()
            except Exception as exc:  # a broken source is reported, never fatal
                out.append(
                    dict_status(
                        f"{status_label(self._node)}: {label}",
                        {"error": repr(exc)},
                        ERROR,
                        f"ERROR: status source failed: {exc}",
                    )
                )
                continue
            if result is None:
                continue
            if isinstance(result, DiagnosticStatus):
                out.append(result)
            else:
                out.extend(result)
        return out

    def publish_now(self) -> DiagnosticArray:
        """Collect and publish one DiagnosticArray now (also what the timer calls)."""
        msg = self._msg
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = self.collect()
        self._pub.publish(msg)
        return msg

    def destroy(self) -> None:
        """Remove the timer and the publisher from the node."""
        self._node.destroy_timer(self._timer)
        self._node.destroy_publisher(self._pub)
