"""The ordered segments of a recorded session: which stretch of it is which condition (no ROS).

:func:`segment_session` turns what a bag holds about a session into segments, each one condition:

* **A study's bag** (trial marks on ``/bam/study/trial``, :mod:`bam_msgs_py.study_marks`): one
  segment per trial, from its first sample (``start_ns``) to its last (``end_ns``, or the
  ``abort`` mark's: the trial is flagged aborted; a trial without an end mark runs to the bag's
  end, flagged too). The mark says the VE, its parameters, the axis, the control and the settle
  interval. Samples between trials belong to no segment.
* **Any other session** (run by hand, recorded by ``ros2 bag record``, VEs swapped by hand) is
  cut wherever one of these changes, each read from what the nodes themselves publish, so no bam
  metadata is needed:

  - *which VE was publishing*: the runs of ``/bam/ve/wrench`` samples, split where the stream is
    absent for longer than :data:`MIN_VE_GAP_S` (a VE node stopped; the stretch without one is a
    segment of its own, "no VE": the controller renders free motion), and named by the VE nodes'
    own ``bam_ve_<kind>: state`` statuses (1 Hz) within the run (two VE nodes one after the other
    in one run: cut at the largest absence between them). Without VE statuses: the bag metadata's
    one ``bam_ve_*`` node, else unknown (the caller reads the kind from the force);
  - *the VE's parameters*: its node's ``/parameter_events`` changes (from the first sample after
    the change: the VE rebuilds itself between two samples);
  - *the controller's mode and enabled state*: its status' ``mode``, ``enabled`` and
    ``mode_since_ns`` (the first sample of that state; bags without it: the statuses' stamps);
  - *the controller's parameters*: its ``/parameter_events`` changes other than ``mode`` and
    ``mode_switch_after_s`` (those take effect at ``mode_since_ns``);
  - *the driver's lifecycle*: a software stop (``ros2 lifecycle set /bam_driver deactivate``)
    and the activate that resumes (not its start-up: the samples before the first activate
    belong to the first segment, with a note), from the driver's status ``lifecycle`` and
    ``lifecycle_since_ns`` (the first sample of that state); a stopped segment's control is
    ``stopped`` (the safe command was applied, whatever the controller asked).

A segment's time starts one period before its first sample (one period before the sample its
controller state took effect at, when that cut it), as a batch trial's t = 0 precedes its first
sample: :class:`bam_experiments.analysis.AnalysisWindow` analyses it from ``settle_s`` to its end.

Over 500 lines because the two segmentations (by trial marks, by changes) are one algorithm
sharing their cuts, VE runs and parameter bookkeeping; the statuses it reads are
:mod:`bam_session.node_statuses`.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_msgs_py.names import NodeNames
from bam_msgs_py.study_marks import TrialMark
from bam_session.bag_arrays import ParameterChange
from bam_session.node_statuses import (
    SINCE_KEY,
    STATUS_PERIOD_S,
    Diagnostics,
    controller_states,
    driver_states,
    ve_statuses,
)

__all__ = [
    "MIN_VE_GAP_S",
    "Evidence",
    "Segment",
    "control_label",
    "segment_session",
]

MIN_VE_GAP_S = 1.0
"""A ``/bam/ve/wrench`` absence at least this long (s) ends a VE's run: a VE node stopped (a new
one takes longer than this to be discovered and answer). Shorter ones stay inside the segment
(the VE missed samples; the analysis holds its last force for them, as the controller does)."""

_VE_PREFIX = NodeNames.virtual_env("")

MODE_PARAMETERS = ("mode", "mode_switch_after_s")
"""Controller parameters whose change takes effect at ``mode_since_ns``, not at the event."""


def control_label(mode: str | None, enabled: bool | None, driver: str | None = None) -> str:
    """What a segment was: ``stopped`` (the driver not active: the safe command), ``on`` /
    ``off`` (the controller's mode, enabled), ``disabled`` (all-zero commands whatever the
    mode), ``unknown`` (no controller state)."""
    if driver not in (None, "active"):
        return "stopped"
    if enabled is False:
        return "disabled"
    return mode if mode in ("on", "off") else "unknown"


@dataclass
class Segment:
    """Samples [start, stop) of one condition; its time runs from ``origin_ns`` (module
    docstring)."""

    start: int
    stop: int
    mode: str | None
    enabled: bool | None
    origin_ns: int
    ve_kind: str | None = None
    """The VE rendered: a kind, ``"free"`` (no VE, or the free VE), None (not known: the caller
    reads it from the force)."""
    ve_source: str = ""
    ve_node: str | None = None
    ve_params: dict[str, Any] = field(default_factory=dict)
    ve_params_source: str = ""
    starts: list[str] = field(default_factory=list)
    """Why the segment starts where it does (one phrase each)."""
    settle_s: float | None = None
    """The segment's own settle interval (a trial's), else None (the analysis' default)."""
    axis: str | None = None
    """The tested axis when the evidence says (a trial's), else None."""
    trial: dict[str, Any] | None = None
    controller_changes: dict[str, Any] = field(default_factory=dict)
    """Controller parameters changed during the session (before this segment or at its start),
    with the values in force."""
    notes: list[str] = field(default_factory=list)
    driver: str | None = None
    """The driver's lifecycle state in the segment (None: the bag does not say)."""

    @property
    def control(self) -> str:
        """:func:`control_label` of the segment."""
        return control_label(self.mode, self.enabled, self.driver)


@dataclass(frozen=True)
class Evidence:
    """What a bag says about its session, as plain data (:func:`segment_session`'s input)."""

    stamp_ns: NDArray[np.int64]
    """The aligned samples' stamps (ns), increasing."""
    period_ns: int
    diagnostics: Diagnostics = ()
    ve_present: NDArray[np.bool_] | None = None
    """Per sample: a ``/bam/ve/wrench`` sample of its stamp is in the bag (None: no VE stream)."""
    parameter_events: Sequence[ParameterChange] = ()
    marks: Sequence[tuple[int, Mapping[str, str]]] = ()
    """(header stamp, key/values) of the trial marks."""
    bag_parameters: Mapping[str, Any] = field(default_factory=dict)
    """``bam.parameters`` of the metadata (the values in force at the end), if any."""


def segment_session(ev: Evidence) -> tuple[list[Segment], str, list[str]]:
    """The ordered segments of the session (module docstring); (segments, how they were found,
    notes)."""
    marks, notes = _parse_marks(ev.marks)
    if marks:
        segs, how, more = _trial_segments(ev, marks)
        return segs, how, notes + more
    segs, how, more = _change_segments(ev)
    return segs, how, notes + more


# ------------------------------------------------------------------ study trials


def _parse_marks(raw: Sequence[tuple[int, Mapping[str, str]]]) -> tuple[list[TrialMark], list[str]]:
    """The readable marks (an end or abort mark without ``end_ns`` gets its header stamp, the
    device time of the event) and a note on the others."""
    marks, bad = [], []
    for stamp, values in raw:
        try:
            m = TrialMark.from_values(values)
        except ValueError as exc:
            bad.append(str(exc))
            continue
        if m.event != "start" and m.end_ns < 0:
            m = dataclasses.replace(m, end_ns=int(stamp))
        marks.append(m)
    notes = (
        [f"{len(bad)} trial marks could not be read and were left out (first: {bad[0]})"]
        if bad
        else []
    )
    return marks, notes


def _trial_segments(ev: Evidence, marks: list[TrialMark]) -> tuple[list[Segment], str, list[str]]:
    stamps, period = ev.stamp_ns, ev.period_ns
    starts: dict[tuple[str, str, int], TrialMark] = {}
    ends: dict[tuple[str, str, int], TrialMark] = {}
    for m in marks:
        key = (m.study, m.session, m.index)
        (starts if m.event == "start" else ends).setdefault(key, m)
    notes: list[str] = []
    orphans = [k for k in ends if k not in starts]
    if orphans:
        notes.append(f"{len(orphans)} end/abort marks without a start mark were left out")
    states = controller_states(ev.diagnostics)
    segs: list[Segment] = []
    covered = np.zeros(stamps.size, dtype=bool)
    for key, st in sorted(starts.items(), key=lambda kv: kv[1].start_ns):
        end = ends.get(key)
        end_ns = end.end_ns if end is not None and end.end_ns >= 0 else int(stamps[-1])
        a = int(np.searchsorted(stamps, st.start_ns, side="left"))
        b = int(np.searchsorted(stamps, end_ns, side="right"))
        label = f"trial {st.index} ({st.condition}, repetition {st.repetition})"
        if b <= a:
            notes.append(f"{label} has no samples in the bag")
            continue
        aborted = end is None or end.event == "abort"
        seg = Segment(
            a,
            b,
            st.control if st.control in ("on", "off") else None,
            True,
            st.start_ns - period,
            ve_kind=st.ve_kind or "free",
            ve_source="study trial mark",
            ve_node=NodeNames.virtual_env(st.ve_kind) if st.ve_kind else None,
            ve_params=dict(st.ve_params),
            ve_params_source="study trial mark",
            starts=[f"{label} starts"],
            settle_s=st.settle_s,
            axis=st.axis,
            trial={
                "study": st.study,
                "session": st.session,
                "index": st.index,
                "of": st.of,
                "condition": st.condition,
                "repetition": st.repetition,
                "control": st.control,
                "axis": st.axis,
                "ve_kind": st.ve_kind,
                "planned_duration_s": st.duration_s,
                "controller": dict(st.controller),
                "trajectory": dict(st.trajectory),
                "aborted": aborted,
                "end": "no end mark (the bag ends in the trial)" if end is None else end.event,
            },
            controller_changes=dict(st.controller),
        )
        if np.any(covered[a:b]):
            seg.notes.append("overlaps the trial before it")
        covered[a:b] = True
        inside = [s for s in states if st.start_ns <= s.stamp_ns <= end_ns]
        modes = {control_label(s.mode, s.enabled) for s in inside}
        if inside and modes != {st.control}:
            seg.notes.append(
                f"the controller reported {', '.join(sorted(modes))} during the trial, the mark "
                f"says {st.control}"
            )
        if st.ve_kind and ev.ve_present is not None:
            t = stamps[a:b][ev.ve_present[a:b]]
            longest = max(
                [*(np.diff(t) * 1e-9).tolist(), 0.0],
                default=0.0,
            )
            if t.size == 0 or longest >= MIN_VE_GAP_S:
                seg.notes.append(
                    "no VE force in the trial"
                    if t.size == 0
                    else f"the VE force was absent for {longest:.1f} s during the trial"
                )
        if aborted:
            seg.notes.append(
                "aborted: analysed as far as it ran"
                if end is not None
                else "no end mark: analysed to the bag's end"
            )
        segs.append(seg)
    outside = int(stamps.size - np.count_nonzero(covered))
    if outside:
        notes.append(f"{outside} samples between or outside the trials are in no segment")
    how = f"study trials from the trial marks ({len(segs)} trials)"
    return segs, how, notes


# ------------------------------------------------------------------ change points


@dataclass
class _Cut:
    why: list[str] = field(default_factory=list)
    controller: bool = False


def _controller_runs(
    ev: Evidence,
) -> tuple[NDArray[np.int64], list[tuple[str | None, bool | None]], NDArray[np.int64] | None, str]:
    """Per sample the controller run it belongs to, each run's (mode, enabled), the since stamp
    of each run (ns; None without ``mode_since_ns``), how."""
    stamps = ev.stamp_ns
    states = controller_states(ev.diagnostics)
    if not states:
        return (
            np.zeros(stamps.size, dtype=np.int64),
            [(None, None)],
            None,
            "no controller state in /diagnostics",
        )
    exact = [st for st in states if st.since_ns is not None]
    marks: dict[int, tuple[str, bool]] = {}
    if exact:
        for st in exact:  # by header stamp: the newest word on a since stamp wins
            marks[int(st.since_ns)] = (st.mode, st.enabled)  # type: ignore[arg-type]
        how = f"controller mode/enabled from the sample each took effect at ({SINCE_KEY})"
    else:
        for st in states:
            marks[st.stamp_ns] = (st.mode, st.enabled)
        how = "controller mode/enabled from /diagnostics (at the statuses' stamps)"
    at = np.array(sorted(marks), dtype=np.int64)
    labels = [marks[int(a)] for a in at]
    which = np.clip(np.searchsorted(at, stamps, side="right") - 1, 0, None)
    run_start = [0]
    for i in range(1, len(labels)):
        run_start.append(run_start[-1] if labels[i] == labels[i - 1] else i)
    runs = np.array(run_start, dtype=np.int64)[which]
    return runs, labels, (at if exact else None), how  # type: ignore[return-value]


def _ve_runs(ev: Evidence) -> tuple[list[tuple[int, int]], list[str]]:
    """Sample ranges [a, b) in which a VE was publishing (module docstring), in order."""
    stamps, present = ev.stamp_ns, ev.ve_present
    n = stamps.size
    if present is None:
        return [(0, n)], []
    idx = np.flatnonzero(present)
    if idx.size == 0:
        return [], []
    t = stamps[idx]
    breaks = np.flatnonzero(np.diff(t) >= MIN_VE_GAP_S * 1e9)
    firsts = [int(idx[0]), *(int(idx[b + 1]) for b in breaks)]
    lasts = [*(int(idx[b]) for b in breaks), int(idx[-1])]
    runs = [(a, b + 1) for a, b in zip(firsts, lasts, strict=True)]
    # a short stretch without f_ve at either end of the session belongs to the run next to it
    if (stamps[runs[0][0]] - stamps[0]) * 1e-9 < MIN_VE_GAP_S:
        runs[0] = (0, runs[0][1])
    if (stamps[-1] - stamps[runs[-1][1] - 1]) * 1e-9 < MIN_VE_GAP_S:
        runs[-1] = (runs[-1][0], n)
    return runs, []


def _split_by_nodes(
    ev: Evidence, a: int, b: int, statuses: list[tuple[int, str, str]]
) -> tuple[list[tuple[int, int, str | None, str | None]], list[str]]:
    """One VE run [a, b) split where its VE node changes: (a, b, node, kind) pieces, notes."""
    stamps = ev.stamp_ns
    t0, t1 = int(stamps[a]), int(stamps[b - 1])
    inside = [s for s in statuses if t0 <= s[0] <= t1]
    if not inside:
        slack = int(STATUS_PERIOD_S * 1e9)
        inside = [s for s in statuses if t0 - slack <= s[0] <= t1 + slack]
    if not inside:
        return [(a, b, None, None)], []
    order: list[str] = []
    span: dict[str, tuple[int, int]] = {}
    kinds: dict[str, str] = {}
    for st, node, kind in inside:
        if node not in span:
            order.append(node)
            span[node] = (st, st)
        span[node] = (span[node][0], st)
        kinds[node] = kind
    if len(order) == 1:
        return [(a, b, order[0], kinds[order[0]])], []
    if any(span[x][1] > span[y][0] for x, y in itertools.pairwise(order)):
        return [(a, b, None, None)], [
            f"VE nodes {', '.join(order)} published at the same time "
            f"({t0 * 1e-9:.3f}-{t1 * 1e-9:.3f} s of device time): their forces are mixed"
        ]
    pieces: list[tuple[int, int, str | None, str | None]] = []
    start = a
    for x, y in itertools.pairwise(order):
        lo = int(np.searchsorted(stamps, span[x][1], side="right"))
        hi = int(np.searchsorted(stamps, span[y][0], side="right"))
        lo, hi = max(lo, start + 1), max(min(hi, b - 1), start + 1)
        cut = hi
        present = ev.ve_present
        if present is not None and hi > lo:
            idx = np.flatnonzero(present[lo - 1 : hi + 1]) + lo - 1
            if idx.size >= 2:
                j = int(np.argmax(np.diff(stamps[idx])))
                cut = int(idx[j + 1])
        pieces.append((start, cut, x, kinds[x]))
        start = cut
    pieces.append((start, b, order[-1], kinds[order[-1]]))
    return pieces, []


def _after(stamps: NDArray[np.int64], t_ns: int) -> int:
    """The first sample stamped after ``t_ns``."""
    return int(np.searchsorted(stamps, t_ns, side="right"))


def _change_segments(ev: Evidence) -> tuple[list[Segment], str, list[str]]:
    stamps, period = ev.stamp_ns, ev.period_ns
    n = stamps.size
    notes: list[str] = []
    cuts: dict[int, _Cut] = {0: _Cut()}

    # controller state
    runs, labels, since, ctl_how = _controller_runs(ev)
    for i in (np.flatnonzero(np.diff(runs)) + 1).tolist():
        mode, enabled = labels[int(runs[i])]
        c = cuts.setdefault(i, _Cut())
        c.controller = True
        c.why.append(f"controller {control_label(mode, enabled)}")

    # the driver's lifecycle: software stops (its start-up, configure to the first activate, is
    # not one: those first samples are said in a note of the first segment)
    lifecycle = driver_states(ev.diagnostics)
    first_active = next((i for i, (_, st) in enumerate(lifecycle) if st == "active"), None)
    if first_active is not None and first_active > 0:
        lifecycle = lifecycle[first_active:]
        before = int(np.count_nonzero(stamps < lifecycle[0][0]))
        if before:
            notes.append(
                f"the first {before} samples precede the driver's activation (start-up: the "
                "safe command); counted in the first segment"
            )
        lifecycle[0] = (int(stamps[0]) if n else lifecycle[0][0], "active")
    if lifecycle:  # cut positions in order (a status stamp may lag the samples it follows)
        at = np.maximum.accumulate(np.array([a for a, _ in lifecycle], dtype=np.int64))
        lifecycle = [(int(a), st) for a, (_, st) in zip(at, lifecycle, strict=True)]
    driver_at = np.array([a for a, _ in lifecycle], dtype=np.int64)
    driver_of = (
        np.clip(np.searchsorted(driver_at, stamps, side="right") - 1, 0, None)
        if lifecycle
        else np.zeros(n, dtype=np.int64)
    )
    for i in (np.flatnonzero(np.diff(driver_of)) + 1).tolist():
        state = lifecycle[int(driver_of[i])][1]
        cuts.setdefault(i, _Cut()).why.append(
            "driver active (commands resumed)"
            if state == "active"
            else f"driver {state} (software stop: safe command)"
        )

    # VE: runs, their nodes and kinds
    statuses = ve_statuses(ev.diagnostics)
    ve_nodes_in_metadata = [k for k in ev.bag_parameters if str(k).startswith(_VE_PREFIX)]
    pieces: list[tuple[int, int, str | None, str | None]] = []
    ve_runs, more = _ve_runs(ev)
    notes += more
    for a, b in ve_runs:
        got, more = _split_by_nodes(ev, a, b, statuses)
        pieces += got
        notes += more
    ve_of = np.full(n, -1, dtype=np.int64)  # per sample: its piece, −1 no VE
    for k, (a, b, _node, _kind) in enumerate(pieces):
        ve_of[a:b] = k
    for i in (np.flatnonzero(np.diff(ve_of)) + 1).tolist():
        k = int(ve_of[i])
        c = cuts.setdefault(i, _Cut())
        if k < 0:
            c.why.append("no VE publishing (free motion)")
        else:
            node, kind = pieces[k][2], pieces[k][3]
            c.why.append(f"VE {kind or '?'} publishing" + (f" ({node})" if node else ""))
    if ve_of[0] < 0 and n:
        cuts[0].why.append("no VE publishing (free motion)")

    # parameter changes: the VE node of each piece, the controller
    events = sorted(ev.parameter_events, key=lambda e: e.stamp_ns)
    ve_changes: dict[int, list[str]] = {}
    for a, b, node, _kind in pieces:
        if node is None:
            continue
        for e in events:
            if e.node != node or not e.changed:
                continue
            i = _after(stamps, e.stamp_ns)
            if a < i < b:
                ve_changes.setdefault(i, []).extend(e.changed)
    for i, names in ve_changes.items():
        node = pieces[int(ve_of[i])][2]
        cuts.setdefault(i, _Cut()).why.append(
            f"{node} parameters changed ({', '.join(sorted(set(names)))})"
        )
    ctl_events = [
        e
        for e in events
        if e.node == NodeNames.CONTROLLER and any(name not in MODE_PARAMETERS for name in e.changed)
    ]
    for e in ctl_events:
        i = _after(stamps, e.stamp_ns)
        if 0 < i < n:
            names = sorted(x for x in e.changed if x not in MODE_PARAMETERS)
            cuts.setdefault(i, _Cut()).why.append(
                f"controller parameters changed ({', '.join(names)})"
            )

    # segments
    bounds = sorted(cuts)
    segs: list[Segment] = []
    for a, b in itertools.pairwise([*bounds, n]):
        run = int(runs[a])
        mode, enabled = labels[run]
        if since is not None and (a == 0 or cuts[a].controller):
            origin = min(int(since[run]), int(stamps[a])) - period
        else:
            origin = int(stamps[a]) - period
        seg = Segment(a, b, mode, enabled, origin, starts=list(cuts[a].why))
        if lifecycle:
            seg.driver = lifecycle[int(driver_of[a])][1]
        k = int(ve_of[a])
        if k < 0:
            seg.ve_kind, seg.ve_source = "free", "no /bam/ve/wrench samples (no VE publishing)"
        else:
            node, kind = pieces[k][2], pieces[k][3]
            if kind is not None:
                seg.ve_kind, seg.ve_node = kind, node
                seg.ve_source = f"/diagnostics ({node} status)"
            elif len(ve_nodes_in_metadata) == 1:
                node = str(ve_nodes_in_metadata[0])
                seg.ve_kind, seg.ve_node = node[len(_VE_PREFIX) :], node
                seg.ve_source = f"bag parameters ({node})"
            if seg.ve_node is not None:
                seg.ve_params, seg.ve_params_source = _params_at(
                    seg.ve_node, int(stamps[a]), events, ev.bag_parameters
                )
        seg.controller_changes = _changes_at(int(stamps[a]), ctl_events)
        segs.append(seg)
    kinds = {s.ve_kind for s in segs}
    how = (
        f"{len(segs)} segments from the session's own evidence: {ctl_how}; which VE published "
        "(/bam/ve/wrench runs, the VE nodes' statuses); parameter changes (/parameter_events"
        + ("" if ev.parameter_events else ": none in the bag")
        + ")"
    )
    if len(segs) == 1 and kinds <= {None, "free"} and ctl_how.startswith("no controller"):
        how = "no controller state in /diagnostics: one segment"
    return segs, how, notes


def _params_at(
    node: str, t_ns: int, events: Sequence[ParameterChange], bag: Mapping[str, Any]
) -> tuple[dict[str, Any], str]:
    """The parameters of ``node`` in force at ``t_ns``: the bag metadata's (the values in force
    at the end), each replaced by what ``/parameter_events`` says held at ``t_ns`` (its
    declaration, or its newest change before ``t_ns``); a value whose only events are changes
    after ``t_ns`` is not known then and left out. Without metadata: the events alone."""
    final = bag.get(node)
    out: dict[str, Any] = dict(final) if isinstance(final, dict) else {}
    known: dict[str, Any] = {}
    later: set[str] = set()
    for e in events:
        if e.node != node:
            continue
        known.update(e.new)
        if e.stamp_ns < t_ns:
            known.update(e.changed)
        else:
            later.update(e.changed)
        for name in e.deleted:
            known.pop(name, None)
    for name in later - set(known):
        out.pop(name, None)
    out.update(known)
    for name in [k for k in out if _ros_internal(k)]:
        del out[name]
    if isinstance(final, dict):
        return out, "bag parameters (values at the end) and /parameter_events (changes)"
    return out, "/parameter_events" if known else ""


def _ros_internal(name: str) -> bool:
    """Parameters every rclpy node has, not the VE's."""
    return name in ("use_sim_time", "start_type_description_service") or name.startswith(
        "qos_overrides."
    )


def _changes_at(t_ns: int, events: Sequence[ParameterChange]) -> dict[str, Any]:
    """The controller parameters changed before ``t_ns`` (or at it), with their newest values."""
    out: dict[str, Any] = {}
    for e in events:
        if e.stamp_ns < t_ns:
            out.update({k: v for k, v in e.changed.items() if k not in MODE_PARAMETERS})
    return out
