"""A session bag read and aligned: the 1 kHz samples of every stream on the joint-state stamps.

:func:`load_session_data` reads a bag (ours or ``ros2 bag record``'s) with
:func:`bam_session.bag_arrays.load_bag` and aligns the 1 kHz streams on the joint-state header
stamps (every stream message carries the stamp of the driver cycle it belongs to; bags without
matching stamps are aligned to the latest earlier sample): :class:`SessionData`. Of
``/bam/command`` only the controller's answers are kept (:func:`controller_commands`); every
stream's missing samples get their cause (:func:`stream_losses`, :mod:`bam_session.stream_gaps`);
a VE force missing for a sample is held as the controller holds it (:data:`VE_HOLD_S`). Bad bags
raise :class:`~bam_session.session_bag.BagError` (one sentence). No ROS import.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_msgs_py.names import ACTUATOR_NAMES, JOINT_NAMES, NodeNames, Topics, resolve
from bam_session.bag_arrays import (
    BagArrays,
    ParameterChange,
    Stream,
    custom_json,
    load_bag,
    stream_or_none,
)
from bam_session.node_statuses import STATUS_PERIOD_S, ve_statuses
from bam_session.session_bag import BagError
from bam_session.stream_gaps import StreamGaps, classify, find_gaps, lost_from_twin

__all__ = [
    "VE_HOLD_S",
    "SessionData",
    "controller_commands",
    "load_session_data",
    "stream_losses",
    "stream_period_ns",
]

FloatArray = NDArray[np.float64]


@dataclass
class SessionData:
    """The aligned 1 kHz samples of a bag (one row per joint-state stamp present everywhere)."""

    path: str
    stamp_ns: NDArray[np.int64]
    period_ns: int
    q: FloatArray
    qd: FloatArray
    f_u: FloatArray
    f_ve: FloatArray | None
    command: FloatArray | None
    diagnostics: list[tuple[int, dict[str, dict[str, str]]]]
    parameters: dict[str, Any]
    recording: dict[str, Any]
    counts: dict[str, int]
    dropped: int = 0
    """Joint-state samples without a matching F/T sample (or duplicated stamps), left out."""
    notes: list[str] = field(default_factory=list)
    ve_present: NDArray[np.bool_] | None = None
    """Per sample: the bag has the VE's force of its stamp (else ``f_ve`` holds the VE's last
    force up to :data:`VE_HOLD_S`, as the controller does, or is 0)."""
    ve_held: NDArray[np.bool_] | None = None
    """Per sample: ``f_ve`` is the VE's (its own or held); False: no VE force (0)."""
    study_marks: list[tuple[int, dict[str, str]]] = field(default_factory=list)
    parameter_events: list[ParameterChange] = field(default_factory=list)
    streams: dict[str, Any] = field(default_factory=dict)
    """Per stream: received, missing and why (:func:`stream_losses`), left out."""
    namespace: str = "/"
    """The graph's namespace in the bag (the topics' names in messages: :meth:`topic`)."""

    def topic(self, name: str) -> str:
        """A contract topic as the bag names it (``/bam/command``; ``/left/bam/command``)."""
        return resolve(name, self.namespace)


VE_HOLD_S = 0.05
"""A VE force older than this is absent: the controller's ``ve_timeout_s`` (config)."""


def _align(base: NDArray[np.int64], s: Stream, period_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices into ``s`` for each base stamp and a validity mask: the sample of the same stamp
    when the stream is stamped like the base (at least 90 % of its messages carry a base stamp:
    every bam stream, however many samples it misses), else the latest earlier one within two
    periods (ZOH: a foreign stamping)."""
    order = np.argsort(s.stamp_ns, kind="stable")
    st = s.stamp_ns[order]
    i = np.searchsorted(st, base, side="right") - 1
    valid = i >= 0
    ic = np.clip(i, 0, None)
    exact = valid & (st[ic] == base)
    if np.count_nonzero(np.isin(st, base)) >= 0.9 * st.size:
        return order[ic], exact
    return order[ic], valid & (base - st[ic] <= 2 * period_ns)


def _subset(s: Stream, keep: NDArray[np.bool_]) -> Stream:
    """The messages ``keep`` of a stream."""
    return Stream(
        s.topic,
        s.msgtype,
        s.stamp_ns[keep],
        s.recv_ns[keep],
        {k: v[keep] for k, v in s.fields.items()},
        s.names,
        s.frame_id,
        None,
    )


def controller_commands(cmd: Stream, js_stamps: NDArray[np.int64]) -> tuple[Stream, dict[str, int]]:
    """The controller's answers among ``/bam/command``'s messages: one command of the bam shape
    per joint-state stamp (the controller answers every sample it steps with its stamp; the
    first received wins). The rest is left out and counted: ``shape`` (other names or lengths:
    a foreign publisher's), ``unanswered`` (stamped like no joint-state sample), ``second`` (a
    second answer to a sample). A second publisher on the topic never takes the stream away."""
    valid = np.ones(cmd.stamp_ns.size, dtype=bool) if cmd.valid is None else cmd.valid.copy()
    left = {"shape": cmd.invalid}
    js_sorted = np.sort(js_stamps)
    pos = np.clip(np.searchsorted(js_sorted, cmd.stamp_ns), 0, max(js_sorted.size - 1, 0))
    answers = valid & (js_sorted[pos] == cmd.stamp_ns) if js_sorted.size else valid & False
    left["unanswered"] = int(np.count_nonzero(valid & ~answers))
    order = np.argsort(cmd.recv_ns, kind="stable")
    first = np.zeros(cmd.stamp_ns.size, dtype=bool)
    cand = order[answers[order]]
    _u, at = np.unique(cmd.stamp_ns[cand], return_index=True)
    first[cand[at]] = True
    left["second"] = int(np.count_nonzero(answers & ~first))
    return _subset(cmd, first), left


def _left_out_note(topic: str, left: Mapping[str, int], namespace: str = "/") -> str | None:
    """One sentence on what the analysis left out of a stream."""
    parts = []
    if left.get("shape"):
        parts.append(f"{left['shape']} of another shape (names, lengths: not a bam message)")
    if left.get("unanswered"):
        parts.append(f"{left['unanswered']} stamped like no sample of the driver")
    if left.get("second"):
        parts.append(f"{left['second']} second answers to a sample")
    if left.get("undecodable"):
        parts.append(f"{left['undecodable']} that could not be deserialized")
    if not parts:
        return None
    total = sum(int(v) for v in left.values())
    who = (
        " (another publisher's: the controller's answers were kept)"
        if topic == Topics.COMMAND and (left.get("unanswered") or left.get("second"))
        else ""
    )
    return f"left out {total} {resolve(topic, namespace)} messages{who}: " + ", ".join(parts)


def stream_losses(
    stamps: Mapping[str, NDArray[np.int64]],
    period_ns: int,
    diagnostics: list[tuple[int, dict[str, dict[str, str]]]],
    recording: Mapping[str, Any],
) -> dict[str, dict[str, Any]]:
    """Every stream's missing samples and why (:mod:`bam_session.stream_gaps`), from the bag
    alone: ``stamps`` the kept messages' sorted unique stamps per stream. Lost: the recorder's
    publication-sequence evidence (``bam.recording``'s ``lost_at``) when the bag has it, else,
    for the driver's streams, what the twin stream holds inside a gap. No publisher (planned):
    the recorder's view (``absent``), else the nodes' statuses (:func:`_absent_from_statuses`).
    Per stream: ``received``, ``missing`` and one count per cause, ``largest_gaps``."""
    rec_streams = recording.get("streams") if isinstance(recording, Mapping) else None
    rec_streams = rec_streams if isinstance(rec_streams, Mapping) else {}
    evidence: dict[str, StreamGaps] = {}
    absent_diag = _absent_from_statuses(diagnostics)
    for topic, st in stamps.items():
        gaps = find_gaps(st, period_ns)
        got = rec_streams.get(topic)
        rec: Mapping[str, Any] = got if isinstance(got, Mapping) else {}
        lost_at = [
            (int(x[0]), int(x[1]))
            for x in (rec.get("lost_at") or [])
            if isinstance(x, list | tuple) and len(x) == 2
        ]
        absent = [
            (int(x[0]), int(x[1]))
            for x in (rec.get("absent") or [])
            if isinstance(x, list | tuple) and len(x) == 2
        ] + absent_diag.get(topic, [])
        evidence[topic] = StreamGaps(gaps, lost_at, absent)
    if not rec_streams.get(Topics.JOINT_STATES, {}).get("lost_at") and not recording.get(
        "sequence_numbers"
    ):
        js, wr = stamps.get(Topics.JOINT_STATES), stamps.get(Topics.WRENCH)
        if js is not None and wr is not None:
            evidence[Topics.JOINT_STATES].lost_at = lost_from_twin(
                evidence[Topics.JOINT_STATES].gaps, wr
            )
            evidence[Topics.WRENCH].lost_at = lost_from_twin(evidence[Topics.WRENCH].gaps, js)
    classify(evidence)
    t0 = int(stamps[Topics.JOINT_STATES][0]) if Topics.JOINT_STATES in stamps else 0
    out: dict[str, dict[str, Any]] = {}
    for topic, sg in evidence.items():
        biggest = sorted(sg.gaps, key=lambda g: -g.missing)[:10]
        out[topic] = {
            "received": int(stamps[topic].size),
            **sg.totals(),
            "largest_gaps": [g.as_dict(t0) for g in sorted(biggest, key=lambda g: g.after_ns)],
        }
    return out


def _absent_from_statuses(
    diagnostics: list[tuple[int, dict[str, dict[str, str]]]],
) -> dict[str, list[tuple[int, int]]]:
    """When the bag's statuses say a stream had no publisher: for ``/bam/ve/wrench`` the
    controller's ``ve_publishers`` 0, a stretch of more than 1.5 s without any VE node status
    (they report every second), and a VE node giving way to another (a swap); for
    ``/bam/command``, a stretch of more than 1.5 s without a controller status."""
    ve: list[tuple[int, int]] = []
    ctl: list[int] = []
    for stamp, statuses in diagnostics:
        for name, values in statuses.items():
            if name == f"{NodeNames.CONTROLLER}: state":
                ctl.append(stamp)
                if values.get("ve_publishers") == "0":
                    ve.append((stamp - 1, stamp + 1))
    sts = ve_statuses(diagnostics)
    for (ta, na, _ka), (tb, nb, _kb) in itertools.pairwise(sts):
        if nb != na or (tb - ta) > 1.5 * STATUS_PERIOD_S * 1e9:
            ve.append((ta, tb))
    cmd = [(a, b) for a, b in itertools.pairwise(ctl) if (b - a) > 1.5 * STATUS_PERIOD_S * 1e9]
    return {Topics.VE_WRENCH: ve, Topics.COMMAND: cmd}


def stream_period_ns(
    stamps: NDArray[np.int64], diagnostics: list[tuple[int, dict[str, dict[str, str]]]]
) -> int:
    """The driver's period (ns): its loop status' ``period_target_us`` when the bag has one, else
    the typical interval between the joint-state stamps that are not gaps (the median of those
    under 1.5 × the 10th percentile: a driver that skipped many cycles makes the plain median
    a multiple of its period)."""
    for _stamp, statuses in diagnostics:
        values = statuses.get(f"{NodeNames.DRIVER}: loop") or {}
        try:
            target = float(values["period_target_us"])
        except (KeyError, ValueError):
            continue
        if math.isfinite(target) and target > 0.0:
            return round(target * 1e3)
    d = np.diff(stamps)
    d = d[d > 0]
    if d.size == 0:
        return 0
    low = float(np.percentile(d, 10))
    return int(np.median(d[d <= 1.5 * low]))


def load_session_data(
    path: str | Path,
    need_wrench: bool = True,
    progress: Callable[[float], None] | None = None,
    namespace: str | None = None,
) -> SessionData:
    """Read and align a bag (the graph of ``namespace``; None: the one it holds); BagError (one
    sentence) for anything that is not a bam session.

    Messages of the wrong shape are left out and counted; of ``/bam/command`` only the
    controller's answers are kept (:func:`controller_commands`)."""
    required = (Topics.JOINT_STATES, Topics.WRENCH) if need_wrench else (Topics.JOINT_STATES,)
    bag: BagArrays = load_bag(path, required=required, progress=progress, namespace=namespace)
    js = bag.streams[Topics.JOINT_STATES]
    if js.valid is not None and not np.any(js.valid):
        raise BagError(
            f"{path}: {resolve(Topics.JOINT_STATES, bag.namespace)} is not a bam joint state "
            "(no message has the names "
            f"{list(JOINT_NAMES)} with 3 positions and 3 velocities)"
        )
    left: dict[str, dict[str, int]] = {}
    if js.invalid or js.undecodable:
        left[Topics.JOINT_STATES] = {"shape": js.invalid, "undecodable": js.undecodable}
        js = _subset(js, js.valid)  # type: ignore[arg-type]
    stamps, first = np.unique(js.stamp_ns, return_index=True)
    if stamps.size < 3:
        raise BagError(f"{path}: only {stamps.size} joint-state samples")
    period = stream_period_ns(stamps, bag.diagnostics)
    if period <= 0:
        raise BagError(f"{path}: joint-state stamps do not advance")
    q = js.fields["position"][first]
    qd = js.fields["velocity"][first]
    keep = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qd), axis=1)
    cols: dict[str, FloatArray | None] = {}
    kept_stamps: dict[str, NDArray[np.int64]] = {Topics.JOINT_STATES: stamps}
    ve_ok: NDArray[np.bool_] | None = None
    for topic, fname, width in (
        (Topics.WRENCH, "force", 3),
        (Topics.VE_WRENCH, "force", 3),
        (Topics.COMMAND, "effort", len(ACTUATOR_NAMES)),
    ):
        s = stream_or_none(bag, topic)
        if s is not None and s.invalid:
            left.setdefault(topic, {})["shape"] = s.invalid
        if s is not None and s.undecodable:
            left.setdefault(topic, {})["undecodable"] = s.undecodable
        if s is not None and topic == Topics.COMMAND:
            driver = stamps
            wr = bag.streams.get(Topics.WRENCH)
            if wr is not None and wr.stamp_ns.size:
                driver = np.union1d(stamps, wr.stamp_ns)
            s, extra = controller_commands(s, driver)
            for k, v in extra.items():
                if v and k != "shape":
                    left.setdefault(topic, {})[k] = v
        elif s is not None and s.valid is not None:
            s = _subset(s, s.valid)
        if s is None or s.fields.get(fname) is None or s.fields[fname].shape[1] != width:
            if topic == Topics.WRENCH and need_wrench:
                raise BagError(
                    f"{path}: {resolve(topic, bag.namespace)} has no usable force samples"
                )
            cols[topic] = None
            continue
        if s.stamp_ns.size:
            kept_stamps[topic] = np.unique(s.stamp_ns)
        if not s.stamp_ns.size:
            cols[topic] = None
            continue
        idx, ok = _align(stamps, s, period)
        vals = s.fields[fname][idx]
        ok &= np.all(np.isfinite(vals), axis=1)
        if topic == Topics.WRENCH:
            keep &= ok
        elif not np.any(ok):
            cols[topic] = None
            continue
        if topic == Topics.VE_WRENCH:
            ve_ok = ok.copy()
        vals[~ok] = 0.0 if topic != Topics.VE_WRENCH else np.nan
        cols[topic] = vals
    for topic, n_bad in bag.undecodable.items():
        left.setdefault(topic, {})["undecodable"] = n_bad
    if np.count_nonzero(keep) < 3:
        raise BagError(f"{path}: joint states and F/T readings do not line up (no common stamps)")
    dropped = int(js.stamp_ns.size - np.count_nonzero(keep))
    notes = []
    if dropped:
        notes.append(
            f"{dropped} joint-state samples without a matching F/T sample or with a "
            "repeated stamp were left out"
        )
    for topic, counts in left.items():
        note = _left_out_note(topic, counts, bag.namespace)
        if note:
            notes.append(note)
    f_ve = cols[Topics.VE_WRENCH]
    ve_present = ve_held = None
    if f_ve is not None and ve_ok is not None:
        f_ve, ve_present = f_ve[keep], ve_ok[keep]
        ve_held = _hold_ve(f_ve, ve_present, stamps[keep], VE_HOLD_S)
        held = int(np.count_nonzero(ve_held & ~ve_present))
        none = int(np.count_nonzero(~ve_held))
        if held:
            notes.append(
                f"{held} samples without their VE force: the VE's last force held (at most "
                f"{1e3 * VE_HOLD_S:g} ms, as the controller does)"
            )
        if none and np.any(ve_present):
            notes.append(f"{none} samples without a VE force (taken as 0; free motion)")
    params = custom_json(bag, "bam.parameters")
    recording = dict(custom_json(bag, "bam.recording"))
    wrench, command = cols.get(Topics.WRENCH), cols.get(Topics.COMMAND)
    streams = stream_losses(kept_stamps, period, bag.diagnostics, recording)
    for topic, counts in left.items():
        if topic in streams:
            streams[topic]["left_out"] = dict(counts)
    return SessionData(
        path=str(path),
        stamp_ns=stamps[keep],
        period_ns=period,
        q=q[keep],
        qd=qd[keep],
        f_u=np.zeros((int(np.count_nonzero(keep)), 3)) if wrench is None else wrench[keep],
        f_ve=f_ve,
        command=None if command is None else command[keep],
        diagnostics=bag.diagnostics,
        parameters=dict(params),
        recording=recording,
        namespace=bag.namespace,
        counts=bag.counts,
        dropped=dropped,
        notes=notes,
        ve_present=ve_present,
        ve_held=ve_held,
        study_marks=list(bag.study_marks),
        parameter_events=list(bag.parameter_events),
        streams=streams,
    )


def _hold_ve(
    f_ve: FloatArray, present: NDArray[np.bool_], stamps: NDArray[np.int64], hold_s: float
) -> NDArray[np.bool_]:
    """Fill ``f_ve``'s rows without a VE force (in place) with the VE's last one when it is at
    most ``hold_s`` old, else 0; which rows have a VE force now."""
    idx = np.flatnonzero(present)
    held = present.copy()
    if idx.size == 0:
        f_ve[:] = 0.0
        return held
    last = np.searchsorted(idx, np.arange(present.size), side="right") - 1
    ok = last >= 0
    src = idx[np.clip(last, 0, None)]
    young = ok & ((stamps - stamps[src]) <= round(hold_s * 1e9))
    fill = ~present & young
    f_ve[fill] = f_ve[src[fill]]
    held |= fill
    f_ve[~held] = 0.0
    return held
