"""Gaps in the 1 kHz streams and why each missing sample is missing (no ROS import).

Every stream message carries the stamp of the driver cycle it belongs to (``/bam/joint_states``
and ``/bam/wrench`` from the driver; ``/bam/ve/wrench`` and ``/bam/command`` answer a joint-state
sample with its stamp), so a stream's gaps are where stamps are missing. One definition for the
recorder's summary (:class:`bam_session.session_bag.StreamCheck`) and for the bag analysis
(:mod:`bam_session.session_data`).

**Counting** (:class:`GapCounter`, :func:`find_gaps`). In real time the driver stamps each sample
with its clock's *now*, not with the deadline (``bam_msgs_py.rt_loop``: a cycle may start up to
about a period late without missing one), so an interval between two stamps is a whole number of
periods plus the difference of two wake-up delays. Rounding each interval on its own counts a
late sample as a gap (1.6 periods → 1 missing) and never gives it back (the next interval, 0.4
periods, cannot count −1). The counter carries the phase of the newest sample instead: an
interval within :data:`CLEAN` of one period is one period (the phase follows it, pulled back
towards the grid with :data:`DECAY` per sample, which absorbs a slow drift of the stamping
clock); any other interval is rounded *with* the phase, and a negative count (a late sample
followed by one on time) takes back the gap the late one opened. Lockstep stamps sit exactly on
the grid: every gap is exact.

**Causes** (:data:`CAUSES`, :func:`classify`), in this order:

- ``lost``: published but not in the bag, lost in transport or recording. The recorder knows it
  exactly: a jump in a publisher's publication sequence numbers (:class:`SequenceLanes`; DDS
  numbers every message a writer sends). A bag alone knows it for the driver's two streams: the
  driver publishes a joint state and a wrench for every cycle it runs, so a sample one of them has
  inside the other's gap was published (:func:`lost_from_twin`).
- ``driver_skipped``: the driver never ran that cycle (a missed deadline): nothing was published,
  and the answers to it (f_ve, command) are missing too. Every other gap in the driver's streams.
- ``planned``: the stream had no publisher: no VE node during a VE swap, no controller. Known from
  the publishers the recorder saw in the graph, a new publisher starting right after the gap
  (its sequence numbers start again), or, in a bag, the nodes' own statuses.
- ``not_answered``: the VE or the controller was there but did not answer those samples (its
  inputs are best effort, depth 1: it took a newer sample, or was stale) and nothing was seen lost.

A controller that is disabled still answers every sample (all-zero commands): no gap.
Only ``lost`` makes a recording incomplete.
"""

from __future__ import annotations

import bisect
from array import array
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from bam_msgs_py.names import Topics

__all__ = [
    "ANSWER_STREAMS",
    "CAUSES",
    "CLEAN",
    "DECAY",
    "DRIVER_STREAMS",
    "Gap",
    "GapCounter",
    "SequenceLanes",
    "StreamGaps",
    "classify",
    "find_gaps",
    "lost_from_twin",
]

CAUSES = ("lost", "driver_skipped", "planned", "not_answered")
"""Why samples are missing (module docstring); only ``lost`` makes a recording incomplete."""

DRIVER_STREAMS = (Topics.JOINT_STATES, Topics.WRENCH)
"""Published by the driver, one message each per cycle it runs."""
ANSWER_STREAMS = (Topics.VE_WRENCH, Topics.COMMAND)
"""Published in answer to a joint-state sample, with its stamp."""

CLEAN = 0.25
"""An interval within this many periods of one period is one period (a wake-up delay)."""
DECAY = 0.99
"""Per clean interval the carried phase is pulled back towards the grid by this factor (a time
constant of 100 samples): a stamping clock drifting 50 ppm against the loop's leaves the phase at
0.005 periods, never near the half period that would turn into a false gap."""
_TAKE_BACK = 16
"""A negative count takes back from the newest gap if it opened at most this many samples ago
(the phase that makes a count negative comes from a late sample just before)."""
_HISTORY = 3000
"""Clean intervals older than this no longer move the phase (DECAY**3000 ≈ 1e-13)."""


@dataclass
class Gap:
    """Samples missing between two received stamps (ns) of one stream."""

    after_ns: int
    """Stamp of the last sample before the gap."""
    before_ns: int
    """Stamp of the first sample after it."""
    missing: int
    causes: dict[str, int] = field(default_factory=dict)
    """How many of ``missing`` for each cause (:func:`classify`)."""

    def as_dict(self, t0_ns: int | None = None) -> dict[str, object]:
        """JSON-ready; with ``t0_ns`` also the gap's start in s after it."""
        out: dict[str, object] = {
            "after_ns": self.after_ns,
            "before_ns": self.before_ns,
            "missing": self.missing,
            "causes": dict(self.causes),
        }
        if t0_ns is not None:
            out["at_s"] = (self.after_ns - t0_ns) * 1e-9
        return out


class GapCounter:
    """The gaps of one stream, fed its stamps in arrival order (module docstring, "Counting").

    ``add`` takes a stamp newer than the newest, ``fill`` a reordered one (older: it fills the
    gap that holds it). The gaps are kept compactly (three int64 arrays)."""

    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, got {period_ns}")
        self.period_ns = int(period_ns)
        self.missing = 0
        self.last_ns: int | None = None
        self._phase = 0.0
        self._since_gap = 0  # samples since the newest gap opened
        self._after = array("q")
        self._before = array("q")
        self._count = array("q")

    def add(self, stamp_ns: int) -> int:
        """A stamp newer than the newest: the samples now missing before it (≥ 0; a late
        sample followed by one on time gives back the gap the late one opened, returning 0)."""
        last = self.last_ns
        self.last_ns = stamp_ns
        if last is None:
            return 0
        d = (stamp_ns - last) / self.period_ns
        self._since_gap += 1
        if abs(d - 1.0) < CLEAN:
            self._phase = DECAY * (self._phase + d - 1.0)
            return 0
        x = d + self._phase
        n = max(0, round(x))
        self._phase = x - n
        m = n - 1
        if m > 0:
            self._after.append(last)
            self._before.append(stamp_ns)
            self._count.append(m)
            self.missing += m
            self._since_gap = 0
            return m
        if m < 0 and self._count and self._since_gap <= _TAKE_BACK:
            # a sample of the newest gap's end was late, and this one is on time: the phase
            # carried from it says the gap was one period shorter
            back = min(-m, self._count[-1])
            self._count[-1] -= back
            self.missing -= back
            if self._count[-1] == 0:
                for a in (self._after, self._before, self._count):
                    a.pop()
                self._since_gap = _TAKE_BACK + 1  # an older gap is not taken back from
        return 0

    def fill(self, stamp_ns: int) -> bool:
        """A reordered sample (older than the newest) arrived: one fewer missing in the gap that
        holds it; True if one did."""
        i = bisect.bisect_left(self._before, stamp_ns)
        if i < len(self._before) and self._after[i] < stamp_ns < self._before[i]:
            self._count[i] -= 1
            self.missing -= 1
            return True
        return False

    def gaps(self) -> list[Gap]:
        """The gaps, oldest first."""
        return [
            Gap(a, b, n)
            for a, b, n in zip(self._after, self._before, self._count, strict=True)
            if n > 0
        ]


def find_gaps(stamps_ns: NDArray[np.int64] | Sequence[int], period_ns: int) -> list[Gap]:
    """The gaps of sorted, unique ``stamps_ns`` (ns): :class:`GapCounter`'s, vectorized over the
    runs of clean intervals (the same rules, so the same gaps)."""
    s = np.asarray(stamps_ns, dtype=np.int64)
    counter = GapCounter(period_ns)
    if s.size < 2:
        return []
    d = np.diff(s) / float(period_ns)
    irregular = np.flatnonzero(np.abs(d - 1.0) >= CLEAN)
    pos = 0
    for i in (*irregular.tolist(), d.size):
        run = i - pos
        if run:  # clean intervals pos .. i−1: the phase as GapCounter.add leaves it after them
            use = min(run, _HISTORY)
            e = d[i - use : i] - 1.0
            w = DECAY ** np.arange(use, 0, -1, dtype=float)
            counter._phase = float(DECAY**run * counter._phase + np.dot(w, e))
            counter._since_gap += run
        if i == d.size:
            break
        counter.last_ns = int(s[i])
        counter.add(int(s[i + 1]))
        pos = i + 1
    return counter.gaps()


class SequenceLanes:
    """Which publisher a message came from, and what it lost, by the publication sequence numbers
    DDS gives every message of a writer (1, 2, 3, ...; rclpy's message info
    ``publication_sequence_number``). The recorder gets no writer id with a message, so writers
    are told apart by their numbers: a message continues the lane whose last number is just below
    its own (the one closest below it); a number that no lane is below, or more than
    :data:`MAX_JUMP` above every lane, starts a new lane (a new publisher: a VE swapped in, a
    second commander, a node restarted). A jump within a lane is that many messages lost."""

    MAX_JUMP = 100_000
    """A larger jump is a new writer, not a loss (100 s of a 1 kHz stream)."""
    MAX_LANES = 8

    def __init__(self) -> None:
        self._last: dict[int, int] = {}  # lane id → its last number
        self._used: dict[int, int] = {}  # lane id → when it last got a message
        self._clock = 0
        self.lane = -1
        """The lane (a stable id: 0, 1, ... in order of appearance) of the last message."""
        self.lost = 0
        self.lost_at: list[tuple[int, int]] = []
        """(stamp of the message after the jump (ns), messages lost before it)."""
        self.starts: list[int] = []
        """Stamps (ns) of the first message of every writer after the first."""
        self.writers = 0

    def add(self, seq: int, stamp_ns: int) -> int:
        """A message numbered ``seq`` stamped ``stamp_ns``: the messages of its writer lost
        just before it (its lane: :attr:`lane`)."""
        self._clock += 1
        lane = self.lane
        if lane >= 0 and self._last.get(lane) == seq - 1:  # the same writer, nothing lost
            self._last[lane] = seq
            self._used[lane] = self._clock
            return 0
        best, best_last = -1, -1
        for lane, last in self._last.items():
            if best_last < last < seq:
                best, best_last = lane, last
        if best < 0 or seq - best_last > self.MAX_JUMP:
            if self.writers:
                self.starts.append(stamp_ns)
            self.lane = self.writers
            self.writers += 1
            self._last[self.lane] = seq
            self._used[self.lane] = self._clock
            if len(self._last) > self.MAX_LANES:  # forget the lane unused the longest
                old = min(self._used, key=self._used.__getitem__)
                del self._last[old], self._used[old]
            return 0
        self.lane = best
        self._used[best] = self._clock
        jump = seq - best_last - 1
        self._last[best] = seq
        if jump:
            self.lost += jump
            self.lost_at.append((stamp_ns, jump))
        return jump


@dataclass
class StreamGaps:
    """One stream's gaps and the evidence :func:`classify` weighs."""

    gaps: list[Gap]
    lost_at: Sequence[tuple[int, int]] = ()
    """(stamp (ns) of the first sample after a loss, samples lost): a publisher's sequence jump
    (recorder) or :func:`lost_from_twin` (bag)."""
    absent: Sequence[tuple[int, int]] = ()
    """Intervals (ns) in which the stream had no publisher."""
    starts: Sequence[int] = ()
    """Stamps (ns) where a new publisher's first sample arrived."""
    lost_elsewhere: int = 0
    """Lost samples :func:`classify` found no stamp gap for (a foreign publisher's, or a loss
    that a re-sent or duplicate sample hides)."""

    def totals(self) -> dict[str, int]:
        """Missing samples per cause, and ``missing`` in all."""
        out = {"missing": sum(g.missing for g in self.gaps)}
        for c in CAUSES:
            out[c] = sum(g.causes.get(c, 0) for g in self.gaps)
        out["lost"] += self.lost_elsewhere
        return out


def _overlaps(intervals: Iterable[tuple[int, int]], a: int, b: int) -> bool:
    return any(t0 < b and t1 > a for t0, t1 in intervals)


def classify(streams: Mapping[str, StreamGaps]) -> None:
    """Fill every gap's ``causes`` (module docstring, "Causes"): the driver's streams first,
    then the answers, whose gaps over cycles the driver skipped are ``driver_skipped`` too."""
    for topic, sg in streams.items():
        before = [g.before_ns for g in sg.gaps]
        sg.lost_elsewhere = 0
        for g in sg.gaps:
            g.causes = {}
        for stamp, n in sg.lost_at:
            i = bisect.bisect_left(before, stamp)
            if i < len(before) and before[i] == stamp:
                g = sg.gaps[i]
                take = min(n, g.missing - g.causes.get("lost", 0))
                g.causes["lost"] = g.causes.get("lost", 0) + take
                sg.lost_elsewhere += n - take
            else:
                sg.lost_elsewhere += n
        if topic in DRIVER_STREAMS:
            for g in sg.gaps:
                rest = g.missing - g.causes.get("lost", 0)
                if rest:
                    g.causes["driver_skipped"] = rest
    js = streams.get(Topics.JOINT_STATES)
    js_after = [g.after_ns for g in js.gaps] if js else []
    for topic, sg in streams.items():
        if topic in DRIVER_STREAMS:
            continue
        starts = set(sg.starts)
        for g in sg.gaps:
            rest = g.missing - g.causes.get("lost", 0)
            if rest and js is not None:
                skipped = 0
                i = bisect.bisect_left(js_after, g.after_ns)
                while i < len(js.gaps) and js.gaps[i].before_ns <= g.before_ns:
                    skipped += js.gaps[i].causes.get("driver_skipped", 0)
                    i += 1
                skipped = min(skipped, rest)
                if skipped:
                    g.causes["driver_skipped"] = skipped
                    rest -= skipped
            if rest:
                planned = g.before_ns in starts or _overlaps(sg.absent, g.after_ns, g.before_ns)
                g.causes["planned" if planned else "not_answered"] = rest


def lost_from_twin(gaps: Sequence[Gap], twin_stamps_ns: NDArray[np.int64]) -> list[tuple[int, int]]:
    """The samples of a driver stream's ``gaps`` that its twin stream (the other one the driver
    publishes every cycle) holds: the cycle ran, so they were published and lost
    (``lost_at`` of :class:`StreamGaps`). ``twin_stamps_ns`` sorted."""
    out = []
    for g in gaps:
        lo = int(np.searchsorted(twin_stamps_ns, g.after_ns, side="right"))
        hi = int(np.searchsorted(twin_stamps_ns, g.before_ns, side="left"))
        if hi > lo:
            out.append((g.before_ns, min(hi - lo, g.missing)))
    return out
