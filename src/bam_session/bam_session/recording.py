"""The session recorder's bookkeeping without ROS: where a session ends, which parameters it
keeps, and how many cycles the driver skipped itself (no ROS import).

- :class:`SessionCut`: the session ends at a cut (wall clock). Under load the recorder can lag
  the 1 kHz streams by seconds (its reliable queues hold them), so it keeps recording what was
  sent before the cut: a stream is drained once a sample sent after the cut arrives (its DDS
  source timestamp; that sample is not the session's), or when none of it has arrived for
  ``idle_s`` since the later of its last sample and the cut (its publisher is gone), or it never
  had one. After this process itself was stalled (:class:`StallWatch`) the wait is longer: the
  samples queued for it meanwhile may have been dropped by the transport and come again only on
  the writers' reliable repair (:data:`REPAIR_S`).
- :class:`ParameterLedger`: the parameters in force of the bam nodes (:func:`recorded_node`):
  every declaration and change seen on ``/parameter_events``, then what the nodes still running
  answer at the end (the newest values win).
- :class:`DriverMissed`: the driver's missed-deadline count from its ``loop`` status (1 Hz), so
  the summary can tell cycles the driver never ran from samples lost on the way.
- :class:`PublisherPresence`: when each stream had no publisher (the graph, sampled), so a gap
  while none was there (a VE swap) is told apart from samples lost
  (:mod:`bam_session.stream_gaps`).
- :func:`recorded_through`: the recorder's progress, the newest sample stamp written on every
  live stream, which a lockstep driver paces itself on (``bam_driver.lockstep.RecorderGate``)
  and holds its first sample for (:class:`FirstProgress`: when the first progress may go out).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from bam_msgs_py.names import STREAM_TOPICS, NodeNames

__all__ = [
    "PARAMETER_NODES",
    "REPAIR_S",
    "STALL_S",
    "DriverMissed",
    "FirstProgress",
    "ParameterLedger",
    "PublisherPresence",
    "SessionCut",
    "StallWatch",
    "recorded_node",
    "recorded_through",
]

PARAMETER_NODES = (NodeNames.DRIVER, NodeNames.CONTROLLER, NodeNames.TASK)
"""Nodes whose parameters go into the bag (plus every running ``bam_ve_*`` node)."""


def recorded_node(name: str) -> bool:
    """Whether the parameters of node ``name`` (no leading slash) go into the bag."""
    return name in PARAMETER_NODES or name.startswith(NodeNames.virtual_env(""))


STALL_S = 0.5
"""A gap in the recorder's own 20 Hz progress ticks (s) from which it counts as stalled: a
process that does not read its shared-memory port for long enough has the samples queued there
dropped (Fast DDS overflows a port after its 512 descriptors, 0.1-0.5 s of the graph's streams,
and counts one unread for 1 s as unhealthy), and the reliable writers send them again."""

REPAIR_S = 4.0
"""How long (s) a stream gets to deliver what was sent before the cut after a stall: the writers
resend lost samples on their next heartbeat (Fast DDS's period: 3 s), so the 1 s of idle that
tells a stream whose publisher is gone would end the drain before the repair came (a recorder
SIGSTOPped for 2 s then stopped lost its whole 1000-sample backlog that way)."""


class StallWatch:
    """The longest time this process went without a tick (s, steady clock) lately: ticks come
    from a timer of the recorder's own executor, so a gap is the process (or its executor)
    stalled. Gaps of at least ``stall_s`` are kept for ``window_s``."""

    def __init__(self, stall_s: float = STALL_S, window_s: float = 10.0) -> None:
        self.stall_s = stall_s
        self.window_s = window_s
        self._last: float | None = None
        self._gaps: list[tuple[float, float]] = []

    def tick(self, now_s: float) -> None:
        """The timer ran at ``now_s``."""
        if self._last is not None and now_s - self._last >= self.stall_s:
            self._gaps.append((now_s, now_s - self._last))
        self._last = now_s
        self._gaps = [(t, g) for t, g in self._gaps if now_s - t <= self.window_s]

    def longest(self, now_s: float) -> float:
        """The longest gap (s) within ``window_s`` before ``now_s``, the one still open (since
        the last tick) included; 0 before the first tick or without a stall."""
        gaps = [g for t, g in self._gaps if now_s - t <= self.window_s]
        if self._last is not None:
            gaps.append(now_s - self._last)
        longest = max(gaps, default=0.0)
        return longest if longest >= self.stall_s else 0.0


class SessionCut:
    """Which message belongs to the session, and when the streams are drained (module doc).

    ``clock`` (s, steady) and ``sleep`` are injected for tests."""

    def __init__(
        self,
        streams: Iterable[str] = STREAM_TOPICS,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], object] = time.sleep,
    ) -> None:
        self.streams = tuple(streams)
        self.cut_ns: int | None = None
        """The cut on the DDS source-timestamp clock (system time, ns); None while recording."""
        self.caught_up: set[str] = set()
        self.last_arrival: dict[str, float] = {}
        """Steady time (s) of each topic's last message."""
        self._clock = clock
        self._sleep = sleep

    def arrived(self, topic: str, source_ns: int) -> bool:
        """A message of ``topic`` sent at ``source_ns`` arrived: True if it is the session's
        (write it), False if it was sent after the cut."""
        self.last_arrival[topic] = self._clock()
        cut = self.cut_ns
        if cut is not None and source_ns > cut:
            self.caught_up.add(topic)
            return False
        return True

    def pending(self, since_s: float, idle_s: float) -> list[str]:
        """The streams not drained yet, for a cut at steady time ``since_s``."""
        now = self._clock()
        seen = self.last_arrival
        return [
            t
            for t in self.streams
            if t not in self.caught_up and t in seen and now - max(seen[t], since_s) < idle_s
        ]

    def drain(
        self,
        cut_ns: int,
        timeout_s: float,
        idle_s: float,
        poll_s: float = 0.02,
        repair_s: float = 0.0,
    ) -> float:
        """Cut the session at ``cut_ns`` (system time) and wait until every stream is drained,
        at most ``timeout_s``; the seconds it took. ``repair_s`` (after a stall,
        :data:`REPAIR_S`): the idle time that tells a stream drained is at least that."""
        t0 = self._clock()
        self.cut_ns = cut_ns
        idle_s = max(idle_s, repair_s)
        while self._clock() - t0 < timeout_s and self.pending(t0, idle_s):
            self._sleep(poll_s)
        return self._clock() - t0


class FirstProgress:
    """When the recorder may say its first progress (steady s): once every stream with a
    publisher has its first sample written (:func:`recorded_through`'s ``expected``), and that
    has held for ``settle_s``. A lockstep driver holds its first sample until that progress and
    re-sends it meanwhile, so a publisher this recorder discovers a moment later (the graph's
    endpoints are announced one by one) still gets its first sample recorded."""

    def __init__(self, settle_s: float = 1.0) -> None:
        self.settle_s = settle_s
        self._since: float | None = None

    def ready(self, complete: bool, now_s: float) -> bool:
        """``complete``: every expected stream has its first sample now; whether the first
        progress may go out."""
        if not complete:
            self._since = None
            return False
        if self._since is None:
            self._since = now_s
        return now_s - self._since >= self.settle_s


def recorded_through(
    last_stamps: Mapping[str, int | None],
    last_arrival_s: Mapping[str, float],
    now_s: float,
    live_s: float = 1.0,
    expected: Iterable[str] = (),
) -> int | None:
    """The newest sample stamp (ns) up to which every live stream is written: the smallest of
    the streams' last header stamps (``last_stamps``), over the streams that had a message in the
    last ``live_s`` (``last_arrival_s``, steady s; a stream whose publisher is gone no longer
    counts). None while no stream is live, or while a stream of ``expected`` has no message yet
    (the recorder names the streams that have a publisher until its first progress: a reader
    that matched late has not written the first sample, and a lockstep driver holds that sample
    until the progress says it is written)."""
    if any(last_stamps.get(t) is None for t in expected):
        return None
    live = [
        stamp
        for topic, stamp in last_stamps.items()
        if stamp is not None and now_s - last_arrival_s.get(topic, -float("inf")) <= live_s
    ]
    return min(live) if live else None


class ParameterLedger:
    """The parameters in force of the recorded nodes (module docstring)."""

    def __init__(self) -> None:
        self._events: dict[str, dict[str, object]] = {}

    def event(
        self, node: str, changed: Iterable[tuple[str, object]], deleted: Iterable[str]
    ) -> None:
        """One ``/parameter_events`` message of ``node``: new and changed (name, value) pairs,
        deleted names."""
        values = self._events.setdefault(node.lstrip("/"), {})
        for name, value in changed:
            values[name] = value
        for name in deleted:
            values.pop(name, None)

    def from_events(self) -> dict[str, dict[str, object]]:
        """Node → {parameter: value} of the recorded nodes, as the events declared and changed
        them so far."""
        return {n: dict(v) for n, v in self._events.items() if recorded_node(n)}

    def in_force(
        self, answered: Mapping[str, Mapping[str, object]]
    ) -> dict[str, dict[str, object]]:
        """The events' values updated by what the running nodes ``answered`` now."""
        params = self.from_events()
        for name, values in answered.items():
            params.setdefault(name, {}).update(values)
        return params


class DriverMissed:
    """The cycles the driver skipped since the recording started, from its loop status."""

    STATUS = f"{NodeNames.DRIVER}: loop"

    def __init__(self) -> None:
        self._first: int | None = None

    def status(self, name: str, values: Mapping[str, Any]) -> int | None:
        """One status of ``/diagnostics``: the skipped cycles so far if it is the driver's loop
        status with a ``missed`` count, else None."""
        missed = values.get("missed", "")
        if name != self.STATUS or not str(missed).isdigit():
            return None
        count = int(missed)
        if self._first is None:
            self._first = count
        return count - self._first


class PublisherPresence:
    """When each topic had no publisher, from the publisher counts the recorder samples (every
    0.5 s) on its clock (ns: device time in lockstep, system time in real time, as the stamps).
    An interval runs from the first sample that saw none to the next that saw one."""

    END_NS = 2**63 - 1
    """The end of an interval still open when the recording stops."""

    def __init__(self) -> None:
        self._open: dict[str, int] = {}
        self._intervals: dict[str, list[tuple[int, int]]] = {}

    def seen(self, topic: str, now_ns: int, publishers: int) -> None:
        """``topic`` had ``publishers`` publishers at ``now_ns``."""
        start = self._open.get(topic)
        if publishers <= 0 and start is None:
            self._open[topic] = now_ns
        elif publishers > 0 and start is not None:
            self._intervals.setdefault(topic, []).append((start, now_ns))
            del self._open[topic]

    def absent(self) -> dict[str, list[tuple[int, int]]]:
        """Per topic, the intervals (ns) without a publisher, oldest first."""
        out = {t: list(v) for t, v in self._intervals.items()}
        for topic, start in self._open.items():
            out.setdefault(topic, []).append((start, self.END_NS))
        return out
