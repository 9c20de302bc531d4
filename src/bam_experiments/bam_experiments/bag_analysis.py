"""Analysis of a recorded session bag: VE kind and axis, controller segments, §4 metrics, report.

:func:`analyze_bag` reads a bag (ours or ``ros2 bag record``'s) with
:func:`bam_session.bag_arrays.load_bag`, aligns the 1 kHz streams on the joint-state header
stamps (every stream message carries the stamp of the driver cycle it belongs to; bags without
matching stamps are aligned to the latest earlier sample), and

* detects the VE kind (``bam.parameters`` in the metadata: the one ``bam_ve_<kind>`` node; else
  the ``kind`` value of the VE node's ``/diagnostics`` status; else from ``/bam/ve/wrench``:
  none or zero → free, linear in velocity → viscous, else coulomb) and the tested axis (the
  axis the VE force points along; with no VE force the axis with the most motion);
* splits the session by controller state: ``/diagnostics`` statuses carrying a ``mode`` value
  (and ``enabled``) change segment where they change; without such statuses the whole bag is one
  segment;
* computes per segment the metrics of :mod:`bam_experiments.analysis` over the one analysed
  window of every tool (:class:`~bam_experiments.analysis.AnalysisWindow`: a segment's time τ
  starts one period before the sample its controller state took effect at, as a batch trial's
  t = 0 precedes its first sample by one period; the first ``settle`` seconds are dropped; the
  window runs to the segment's end), and prints them beside the paper's
  (:func:`metrics_table`: the lines ``bam demo`` prints too),
  the motor's work Σ (τ_m / Km) Δr from ``/bam/command`` and the loop timing the driver reports
  on ``/diagnostics``;
* audits the whole session's passivity (:func:`bam_experiments.analysis.passivity_audit`): the
  energy delivered to the user against the decrease of stored energy, and the motor's net work
  against the friction dissipated (lower bound of (4)-(6) from the driver's ``guard.*``
  estimates), with the driver guard's own tank figures from ``/diagnostics``.

:func:`write_report` writes ``report.md``, ``metrics.json`` and the Fig. 4 / Fig. 5 analogs.
No ROS import.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bam_experiments.analysis import (
    AXES,
    JOINT_INDEX,
    JOINT_UNIT,
    AnalysisWindow,
    FrictionBound,
    axis_directions,
    base_velocity,
    field_metrics,
    friction_metrics,
    ft_noise_n,
    motor_energy,
    passivity_audit,
    sensor_to_base,
)
from bam_experiments.figures import (
    Compensator,
    FieldPanel,
    FieldSeries,
    FrictionPanel,
    fig2_friction,
    fig4_force_velocity,
    fig5_force_tracking,
    mode_colour,
)
from bam_experiments.jsonable import json_ready
from bam_experiments.metrics import free_motion_residual
from bam_experiments.paper import ANALYSED_S, COULOMB_RMS, ITAE, VISCOUS
from bam_experiments.segmentation import (
    STATUS_PERIOD_S,
    ControllerState,
    Evidence,
    Segment,
    control_label,
    controller_states,
    segment_session,
    ve_statuses,
)
from bam_msgs_py.names import ACTUATOR_NAMES, JOINT_NAMES, NodeNames, Topics, resolve
from bam_msgs_py.protections import COMPONENT as PROTECTIONS
from bam_session.bag_arrays import (
    BagArrays,
    ParameterChange,
    Stream,
    custom_json,
    load_bag,
    stream_or_none,
)
from bam_session.session_bag import CAUSE_TEXT, BagError
from bam_session.stream_gaps import CAUSES, StreamGaps, classify, find_gaps, lost_from_twin

if TYPE_CHECKING:
    from bam_driver.driver_core import DriverParams

__all__ = [
    "ControllerState",
    "Segment",
    "SessionData",
    "analyze_bag",
    "control_label",
    "load_session_data",
    "metrics_table",
    "write_report",
]

FloatArray = NDArray[np.float64]
VE_KINDS = ("viscous", "coulomb", "wall", "free")
DEFAULTS = {
    "settle_s": 3.0,
    "mass_kg": 3.56,
    "gravity_mps2": 9.81,
    "km_m": 0.002125,
    "speed_bins": [0.05, 0.1, 0.2, 0.4, 0.8],
    "ft_noise_std_n": 0.1016,
}
"""Fallbacks when neither the bag nor config/ says otherwise (config/sim.yaml, controller.yaml;
``ft_noise_std_n``: ft_noise_n(0.1 N noise, 1/16 N resolution))."""


def _config_defaults() -> dict[str, Any]:
    """settle_s, speed_bins and the F/T reading error from config/sim.yaml, mass/g/Km from
    config/controller.yaml."""
    out = dict(DEFAULTS)
    try:
        from bam_control.params import ControllerParams
        from bam_msgs_py.settings import load_yaml
        from bam_sim.params import default_sim_yaml, load_sim_params

        sensors = load_sim_params(default_sim_yaml()).plant.sensors
        out["ft_noise_std_n"] = ft_noise_n(
            sensors.ft_force_noise_std_N, sensors.ft_force_resolution_N
        )
        prot = load_yaml(default_sim_yaml()).get("protocol", {})
        out["settle_s"] = float(prot.get("settle_s", out["settle_s"]))
        out["speed_bins"] = [
            float(x) for x in prot.get("friction", {}).get("speed_bins", out["speed_bins"])
        ]
        cp = ControllerParams.default_file()
        out.update(mass_kg=cp.mass_kg, gravity_mps2=cp.gravity_mps2, km_m=cp.km_m)
    except Exception:
        pass
    return out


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


# ------------------------------------------------------------------ detection


def _param(params: dict[str, Any], name: str, default: Any) -> Any:
    """A parameter from the controller's (then the driver's) stored parameters."""
    for node in ("bam_controller", "bam_driver"):
        values = params.get(node)
        if isinstance(values, dict) and name in values:
            return values[name]
    return default


def classify_ve_force(q: FloatArray, qd: FloatArray, f_ve: FloatArray | None) -> tuple[str, str]:
    """(kind, how) from the VE force alone: none or zero → free, linear in velocity (R² > 0.99)
    → viscous, else coulomb."""
    if f_ve is None or not np.any(np.abs(f_ve) > 1e-9):
        return "free", "no VE force in /bam/ve/wrench"
    pd = base_velocity(q, qd)
    x, y = pd.ravel(), f_ve.ravel()
    denom = float(np.dot(x, x))
    if denom > 0.0:
        b = -float(np.dot(x, y)) / denom
        resid = y + b * x
        r2 = 1.0 - float(np.dot(resid, resid)) / max(float(np.dot(y, y)), 1e-300)
        if b > 0.0 and r2 > 0.99:
            return "viscous", f"/bam/ve/wrench linear in velocity (R² {r2:.3f})"
    return "coulomb", "/bam/ve/wrench not linear in velocity"


def axis_of(q: FloatArray, qd: FloatArray, f_ve: FloatArray | None) -> tuple[str, str]:
    """(axis, how): along the VE force if any, else the axis with the most motion."""
    if f_ve is not None and np.any(np.abs(f_ve) > 1e-9):
        rms = {
            a: float(np.sqrt(np.mean(np.einsum("ij,ij->i", f_ve, axis_directions(q, a)) ** 2)))
            for a in AXES
        }
        return max(rms, key=rms.get), "direction of the VE force"  # type: ignore[arg-type]
    pd = base_velocity(q, qd)
    rms = {
        a: float(np.sqrt(np.mean(np.einsum("ij,ij->i", pd, axis_directions(q, a)) ** 2)))
        for a in AXES
    }
    return max(rms, key=rms.get), "axis with the most motion"  # type: ignore[arg-type]


def detect_axis(data: SessionData) -> tuple[str, str]:
    """(axis, how) of the whole session (:func:`axis_of`)."""
    return axis_of(data.q, data.qd, data.f_ve)


# ------------------------------------------------------------------ segments


def evidence(data: SessionData) -> Evidence:
    """What :func:`bam_experiments.segmentation.segment_session` reads of a session."""
    return Evidence(
        data.stamp_ns,
        data.period_ns,
        data.diagnostics,
        data.ve_present,
        data.parameter_events,
        data.study_marks,
        data.parameters,
    )


def segments(data: SessionData) -> tuple[list[Segment], str]:
    """The session's ordered segments and how they were found
    (:func:`bam_experiments.segmentation.segment_session`: trials of a study; else wherever
    the VE publishing, its parameters, the controller's mode/enabled state or its parameters
    change)."""
    segs, how, _notes = segment_session(evidence(data))
    return segs, how


# ------------------------------------------------------------------ loop timing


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


# ------------------------------------------------------------------ passivity guard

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


# ------------------------------------------------------------------ analysis

_GUARD_ESTIMATES = ("fc_hat_n", "b_hat_nspm", "alpha_spm", "sigma2_n2")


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


def driver_params_in_force(params: dict[str, Any]) -> tuple[DriverParams, str]:
    """config/driver.yaml's DriverParams with the bag's values (``bam.parameters``, node
    ``bam_driver``) of what the audit needs: ``velocity_window`` (the velocity estimate's lag)
    and the friction estimates ``guard.fc_hat_n``, ``b_hat_nspm``, ``alpha_spm``, ``sigma2_n2``
    (the audit's friction bound: the driver's, not the controller's, since the audit judges the
    controller's commands; :meth:`FrictionBound.from_guard`). Returns (params, where from)."""
    from bam_driver.driver_core import load_driver_params
    from bam_msgs_py.settings import SettingsError, merge

    dp, source = load_driver_params(), "config/driver.yaml"
    values = params.get("bam_driver")
    if not isinstance(values, dict):
        return dp, source
    changes: dict[str, Any] = {}
    if "velocity_window" in values:
        changes["velocity_window"] = values["velocity_window"]
    guard = {k: values[f"guard.{k}"] for k in _GUARD_ESTIMATES if f"guard.{k}" in values}
    if guard:
        changes["guard"] = guard
    if not changes:
        return dp, source
    try:
        return merge(dp, changes), "bag parameters (bam_driver)"
    except (SettingsError, TypeError, ValueError):
        return dp, source + " (the bag's bam_driver values were unusable)"


def _segment_metrics(
    data: SessionData,
    sl: slice,
    tau: FloatArray,
    kind: str,
    axis: str,
    settle: float,
    cfg: dict[str, Any],
    mass: float,
    g: float,
) -> tuple[dict[str, Any], dict[str, Any], int]:
    """The §4 / §2.2 metrics of one segment (ValueError when it cannot be analysed), the
    arrays for figures, and how many samples were left out for want of a VE force."""
    extra: dict[str, Any] = {}
    if kind == "free" or data.f_ve is None:
        if axis == "linear":
            m, ex = friction_metrics(
                tau,
                data.q[sl, 2],
                data.f_u[sl, 0],
                data.q[sl, 1],
                settle,
                mass,
                g,
                cfg["speed_bins"],
            )
            extra["friction"] = ex
            return m, extra, 0
        w = AnalysisWindow(settle).mask(tau)
        e_dir = axis_directions(data.q[sl][w], axis)
        v = np.einsum("ij,ij->i", base_velocity(data.q[sl][w], data.qd[sl][w]), e_dir)
        f = np.einsum("ij,ij->i", sensor_to_base(data.q[sl][w], data.f_u[sl][w]), e_dir)
        res = free_motion_residual(v, f, cfg["speed_bins"])
        m = {
            "residual_edges": cfg["speed_bins"],
            "residual_pos": res.positive.tolist(),
            "residual_neg": res.negative.tolist(),
        }
        return m, extra, 0
    has = np.ones(tau.size, dtype=bool) if data.ve_held is None else data.ve_held[sl]
    m, ex = field_metrics(
        tau[has],
        data.q[sl][has],
        data.qd[sl][has],
        data.f_u[sl][has],
        data.f_ve[sl][has],
        axis,
        settle,
    )
    extra["field"] = ex
    return m, extra, int(tau.size - np.count_nonzero(has))


TANK_NOTE = (
    "driver tank: whole session only (the guard's figures are cumulative over the driver's run)"
)


def _segment_audit(
    data: SessionData,
    sl: slice,
    km: float,
    mass: float,
    g: float,
    bound: FrictionBound,
    noise_n: float,
    lag: int,
) -> dict[str, Any]:
    """:func:`passivity_audit` of one segment's samples: the port and the motor; the tank stays
    whole-session (:data:`TANK_NOTE`)."""
    stamps = data.stamp_ns[sl]
    audit = passivity_audit(
        (stamps - stamps[0] + data.period_ns) * 1e-9,
        data.q[sl],
        data.qd[sl],
        data.f_u[sl],
        None if data.command is None else data.command[sl, 3],
        km,
        mass,
        g,
        bound,
        noise_n,
        None,
        velocity_lag_samples=lag,
    )
    audit["notes"] = [n for n in audit["notes"] if "driver guard status" not in n] + [TANK_NOTE]
    return audit


def _session_ve(results: list[dict[str, Any]], axis: str, axis_how: str) -> dict[str, Any]:
    """The session's VE: the one kind of its VE segments, ``free`` without any, ``mixed``
    (each segment has its own) with several."""
    fields = [(i, r["ve"]) for i, r in enumerate(results) if r["ve"]["kind"] != "free"]
    kinds = list(dict.fromkeys(v["kind"] for _i, v in fields))
    if len(kinds) == 1:
        first = fields[0][1]
        sources = {v["kind_source"] for _i, v in fields}
        source = first["kind_source"] if len(sources) == 1 else "; ".join(sorted(sources))
        kind, params = kinds[0], first["parameters"]
    elif not kinds:
        kind = "free"
        source = results[0]["ve"]["kind_source"] if results else "no samples"
        params = {}
    else:
        kind, params = "mixed", {}
        source = "per segment: " + ", ".join(
            f"{k} ({', '.join(str(i) for i, v in fields if v['kind'] == k)})" for k in kinds
        )
    return {
        "kind": kind,
        "kind_source": source,
        "parameters": params,
        "axis": axis,
        "axis_source": axis_how,
    }


CONDITION_METRICS = ("damping_estimate", "damping_r2", "rms_error_joint", "itae_paper_length")
"""What :func:`condition_summary` averages over a condition's repetitions."""


def condition_summary(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A study's conditions, control on and off side by side: per condition (its name without
    the control, VE, axis) and control, the mean ± SD (sample SD, n − 1; None for one
    repetition) over the repetitions of :data:`CONDITION_METRICS`, and which segments (trials)
    they are; aborted or unanalysed trials are listed, not averaged."""
    groups: dict[tuple[str, str, str], dict[str, Any]] = {}
    for i, r in enumerate(results):
        t = r.get("trial")
        if not t:
            continue
        control = str(t.get("control"))
        parts = [p for p in str(t.get("condition")).split("/") if p != control]
        name = "/".join(parts) or str(t.get("condition"))
        key = (name, r["ve"]["kind"], r["ve"]["axis"])
        grp = groups.setdefault(
            key,
            {"condition": name, "ve_kind": key[1], "axis": key[2], "controls": {}},
        )
        slot = grp["controls"].setdefault(control, {"trials": [], "excluded": [], "conditions": []})
        if str(t.get("condition")) not in slot["conditions"]:
            slot["conditions"].append(str(t.get("condition")))
        usable = not t.get("aborted") and "skipped" not in r and r.get("metrics")
        slot["trials" if usable else "excluded"].append(i)
    out = []
    for grp in groups.values():
        for slot in grp["controls"].values():
            for name in CONDITION_METRICS:
                xs = [
                    float(results[i]["metrics"][name])
                    for i in slot["trials"]
                    if isinstance(results[i]["metrics"].get(name), int | float)
                    and math.isfinite(float(results[i]["metrics"][name]))
                ]
                slot[name] = {
                    "n": len(xs),
                    "mean": float(np.mean(xs)) if xs else None,
                    "sd": float(np.std(xs, ddof=1)) if len(xs) > 1 else None,
                }
        grp.update({c: grp["controls"][c] for c in ("off", "on") if c in grp["controls"]})
        out.append(grp)
    return out


def analyze_session(
    data: SessionData,
    settle_s: float | None = None,
    axis: str | None = None,
    kind: str | None = None,
) -> tuple[dict[str, Any], list[dict]]:
    """Metrics of an aligned session: (JSON-ready result, per-segment arrays for figures).

    The session is cut into its ordered segments (:func:`bam_experiments.segmentation.
    segment_session`); each segment gets its own VE (kind, how it was known, parameters, axis),
    its metrics over the one window of every tool (:class:`~bam_experiments.analysis.
    AnalysisWindow`: from its settle interval, a trial's own or ``settle_s``, to its end), its
    motor energy and its passivity audit (port and motor; the driver tank's line is the whole
    session's). A study's bag adds ``conditions`` (:func:`condition_summary`). ``settle_s``,
    ``axis`` and ``kind`` given override what the bag says for every segment."""
    cfg = _config_defaults()
    settle_default = float(cfg["settle_s"] if settle_s is None else settle_s)
    segs, seg_how, seg_notes = segment_session(evidence(data))
    session_axis, session_axis_how = (axis, "given") if axis is not None else detect_axis(data)
    km = float(_param(data.parameters, "km_m", cfg["km_m"]))
    mass = float(_param(data.parameters, "mass_kg", cfg["mass_kg"]))
    g = float(_param(data.parameters, "gravity_mps2", cfg["gravity_mps2"]))
    dp, dp_source = driver_params_in_force(data.parameters)
    bound = FrictionBound.from_guard(dp.guard, f"driver guard estimates, {dp_source}")
    noise_n = float(cfg["ft_noise_std_n"])
    lag = (dp.velocity_window - 1) // 2
    period_s = data.period_ns * 1e-9
    session_origin = int(data.stamp_ns[0]) - data.period_ns
    results, extras = [], []
    for seg in segs:
        sl = slice(seg.start, seg.stop)
        tau = ((data.stamp_ns[sl] - seg.origin_ns) * 1e-9).astype(np.float64)
        settle = settle_default if settle_s is not None or seg.settle_s is None else seg.settle_s
        f_seg = None if data.f_ve is None else data.f_ve[sl]
        if kind is not None:
            k, k_how = kind, "given"
        elif seg.ve_kind is not None:
            k, k_how = seg.ve_kind, seg.ve_source
        else:
            k, k_how = classify_ve_force(data.q[sl], data.qd[sl], f_seg)
        if axis is not None:
            a, a_how = axis, "given"
        elif seg.axis is not None:
            a, a_how = seg.axis, "study trial mark"
        elif k != "free" and f_seg is not None and np.any(np.abs(f_seg) > 1e-9):
            a, a_how = axis_of(data.q[sl], data.qd[sl], f_seg)
        else:
            a, a_how = session_axis, f"{session_axis_how} (whole session)"
        rec: dict[str, Any] = {
            "mode": seg.mode,
            "enabled": seg.enabled,
            "control": seg.control,
            "t_start_s": float((seg.origin_ns - session_origin) * 1e-9),
            "duration_s": float(tau[-1]) if tau.size else 0.0,
            "n_samples": int(seg.stop - seg.start),
            "settle_s": settle,
            "ve": {
                "kind": k,
                "kind_source": k_how,
                "node": seg.ve_node,
                "parameters": seg.ve_params,
                "parameters_source": seg.ve_params_source,
                "axis": a,
                "axis_source": a_how,
            },
            "starts": seg.starts,
        }
        if seg.trial is not None:
            rec["trial"] = seg.trial
        if seg.controller_changes:
            rec["controller_changes"] = seg.controller_changes
        if seg.notes:
            rec["notes"] = list(seg.notes)
        extra: dict[str, Any] = {
            "mode": seg.mode,
            "enabled": seg.enabled,
            "control": seg.control,
            "kind": k,
            "axis": a,
        }
        if seg.driver is not None:
            rec["driver"] = seg.driver
        if data.command is not None and seg.control == "stopped":
            rec.setdefault("notes", []).append(
                "driver stopped (software stop): the safe command was applied, not /bam/command"
            )
        elif data.command is not None:
            rec["motor_energy"] = motor_energy(data.q[sl, 2], data.command[sl, 3], km)
            rec["motor_energy"]["km_m"] = km
        if tau.size >= 2:
            rec["passivity"] = _segment_audit(data, sl, km, mass, g, bound, noise_n, lag)
        if tau.size == 0 or tau[-1] <= settle + 1.0:
            rec["skipped"] = f"shorter than settle {settle} s + 1 s"
            rec["metrics"] = {}
            results.append(rec)
            extras.append(extra)
            continue
        try:
            m, more, excluded = _segment_metrics(data, sl, tau, k, a, settle, cfg, mass, g)
            extra.update(more)
            if excluded:
                rec["excluded_no_ve"] = excluded
        except ValueError as exc:
            rec["skipped"] = " ".join(str(exc).split())
            m = {}
        rec["metrics"] = m
        results.append(rec)
        extras.append(extra)
    guard = guard_figures(data.diagnostics)
    audit = passivity_audit(
        (data.stamp_ns - data.stamp_ns[0] + data.period_ns) * 1e-9,
        data.q,
        data.qd,
        data.f_u,
        None if data.command is None else data.command[:, 3],
        km,
        mass,
        g,
        bound,
        noise_n,
        guard,
        velocity_lag_samples=lag,
    )
    audit["motor_source"] = "commanded torque (/bam/command), before the driver's guard"
    streams = data.streams
    lost = sum(int(s.get("lost", 0)) for s in streams.values())
    result = {
        "bag": data.path,
        "ve": _session_ve(results, session_axis, session_axis_how),
        "settle_s": settle_default,
        "period_s": period_s,
        "samples": int(data.stamp_ns.size),
        "duration_s": float((data.stamp_ns[-1] - data.stamp_ns[0]) * 1e-9 + period_s),
        "segmentation": seg_how,
        "segments": results,
        "loop_timing": loop_timing(data.diagnostics),
        "passivity": audit,
        "protections": protection_events(data.diagnostics),
        "guard": guard,
        "recording": data.recording,
        "streams": streams,
        "complete": lost == 0,
        "counts": data.counts,
        "notes": list(data.notes)
        + seg_notes
        + ([] if data.command is not None else ["no /bam/command: motor energy not computed"]),
    }
    if any("trial" in r for r in results):
        result["conditions"] = condition_summary(results)
    return json_ready(result), extras


def analyze_bag(
    path: str | Path,
    settle_s: float | None = None,
    axis: str | None = None,
    kind: str | None = None,
    progress: Callable[[float], None] | None = None,
    namespace: str | None = None,
) -> tuple[dict[str, Any], list[dict]]:
    """:func:`load_session_data` + :func:`analyze_session`."""
    data = load_session_data(path, progress=progress, namespace=namespace)
    return analyze_session(data, settle_s, axis, kind)


# ------------------------------------------------------------------ report


def _fmt(x: Any, spec: str = ".4g") -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def _paper_cell(kind: str, axis: str, control: str) -> str:
    """The paper's numbers for a segment of ``kind`` on ``axis`` with ``control`` (§4.2, Table
    IV), or "—" where it has none."""
    if control not in ("on", "off") or kind not in ("viscous", "coulomb"):
        return "—"
    itae = ITAE.get((kind, axis, control))
    if itae is None:
        return "—"
    if kind == "viscous":
        slope, se, r2 = VISCOUS[(axis, control)]
        return f"{slope} ± {se} (R² {r2}); ITAE {itae:.0f}"
    return f"RMS {COULOMB_RMS[(axis, control)]}; ITAE {itae:.0f}"


def _groups(result: dict[str, Any]) -> list[tuple[str, str, list[int]]]:
    """The segments by (VE kind, axis), in order of first appearance: (kind, axis, indices)."""
    out: dict[tuple[str, str], list[int]] = {}
    for i, s in enumerate(result["segments"]):
        ve = s.get("ve") or result["ve"]
        out.setdefault((ve["kind"], ve["axis"]), []).append(i)
    return [(k, a, idx) for (k, a), idx in out.items()]


def metrics_table(result: dict[str, Any]) -> list[str]:
    """The §4 metrics of every VE segment beside the paper's (markdown lines; none for a
    session without a VE field), one table per VE kind and axis, segments numbered as in the
    session: the damping regression (N·s/m, Cartesian along the axis, as §4.2), RMS error and
    ITAE in the axis' joint unit (N·m pitch and yaw, N linear: the paper's), ITAE on the
    paper's trial length (:func:`bam_experiments.paper.itae_on_paper_length`), and the paper's
    own numbers for the segment's field, axis and control. ``bam demo`` prints these lines and
    ``bam analyze``'s report holds them: one table of the same bag, the same digits."""
    segs = result["segments"]
    lines: list[str] = []
    for kind, axis, idx in _groups(result):
        if kind == "free" or not any(
            "rms_error_joint" in (segs[i].get("metrics") or {}) or "skipped" in segs[i] for i in idx
        ):
            continue
        unit = JOINT_UNIT.get(axis, "N")
        ve = segs[idx[0]].get("ve") or result["ve"]
        damping = (ve.get("parameters") or {}).get("damping_ns_per_m")
        commanded = (
            f" ({damping[JOINT_INDEX[axis]]:g} N·s/m commanded)"
            if kind == "viscous" and isinstance(damping, list) and len(damping) == len(JOINT_INDEX)
            else ""
        )
        settles = {segs[i].get("settle_s", result["settle_s"]) for i in idx}
        settle = f"{settles.pop():g} s" if len(settles) == 1 else "its settle interval"
        if lines:
            lines.append("")
        lines += [
            f"{kind.capitalize()} field{commanded}, {axis} axis; each segment from "
            f"{settle} after its start to its end:",
            "",
            f"| # | control | analysed (s) | damping (N·s/m) ± SE | R² | RMS error ({unit}) | "
            f"ITAE ({unit}·s², on {ANALYSED_S:g} s) | paper |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for i in idx:
            s = segs[i]
            m = s.get("metrics") or {}
            control = s.get("control") or control_label(s.get("mode"), s.get("enabled"))
            paper = _paper_cell(kind, axis, control)
            if "rms_error_joint" not in m:
                why = s.get("skipped", "no field metrics")
                lines.append(f"| {i} | {control} | | {why} | | | | {paper} |")
                continue
            viscous = kind == "viscous"  # the regression of §4.2 means a damping only there
            fit = f"{m['damping_estimate']:.2f} ± {m['damping_se']:.2f}" if viscous else "–"
            r2 = f"{m['damping_r2']:.3f}" if viscous else "–"
            lines.append(
                f"| {i} | {control} | {m['analysed_s']:.1f} | {fit} | {r2} | "
                f"{m['rms_error_joint']:.2f} | {m['itae_paper_length']:.0f} | {paper} |"
            )
    if lines:
        lines += [
            "",
            f"ITAE on the paper's trial length: ours × ({ANALYSED_S:g} s / analysed)² (ITAE "
            f"grows as T²; the {ANALYSED_S:g} s its Coulomb RMS and ITAE imply, "
            "bam_experiments.paper).",
        ]
    return lines


def _mean_sd(cell: Mapping[str, Any] | None, spec: str) -> str:
    if not cell or cell.get("mean") is None:
        return "–"
    sd = cell.get("sd")
    return (
        f"{cell['mean']:{spec}} ± {sd:{spec}} (n {cell['n']})"
        if sd is not None
        else f"{cell['mean']:{spec}} (n {cell['n']})"
    )


def conditions_table(result: dict[str, Any]) -> list[str]:
    """A study's conditions, control off and on side by side: mean ± SD over the repetitions
    (:func:`condition_summary`); none for a session without trials."""
    conds = result.get("conditions") or []
    if not conds:
        return []
    lines = [
        "| condition | VE, axis | metric | off: mean ± SD (n) | on: mean ± SD (n) |",
        "|---|---|---|---|---|",
    ]
    names = {
        "damping_estimate": ("damping (N·s/m)", ".2f"),
        "damping_r2": ("R²", ".3f"),
        "rms_error_joint": ("RMS error", ".2f"),
        "itae_paper_length": (f"ITAE (on {ANALYSED_S:g} s)", ".0f"),
    }
    for c in conds:
        for key in CONDITION_METRICS:
            if key.startswith("damping") and c["ve_kind"] != "viscous":
                continue
            label, spec = names[key]
            if key == "rms_error_joint":
                label += f" ({JOINT_UNIT.get(c['axis'], 'N')})"
            lines.append(
                f"| {c['condition']} | {c['ve_kind']}, {c['axis']} | {label} | "
                f"{_mean_sd((c.get('off') or {}).get(key), spec)} | "
                f"{_mean_sd((c.get('on') or {}).get(key), spec)} |"
            )
    excluded = [
        (c["condition"], ctl, slot["excluded"])
        for c in conds
        for ctl, slot in c["controls"].items()
        if slot["excluded"]
    ]
    for name, ctl, idx in excluded:
        lines.append(
            f"\nNot averaged ({name}, control {ctl}): segments {', '.join(map(str, idx))} "
            "(aborted or not analysed)."
        )
    return lines


def streams_lines(result: dict[str, Any]) -> list[str]:
    """What each stream misses and why (:func:`stream_losses`), one line each, and where the
    published samples were lost."""
    streams = result.get("streams") or {}
    if not streams:
        return []
    lost = sum(int(s.get("lost", 0)) for s in streams.values())
    rec = result.get("recording") or {}
    head = (
        "Streams: complete: nothing published is missing from the bag"
        if lost == 0
        else f"Streams: INCOMPLETE: {lost} published samples are not in the bag"
    )
    if "complete" in rec:
        head += f" (recorder: {'complete' if rec['complete'] else 'INCOMPLETE'})"
    lines = [head + "."]
    for topic, s in streams.items():
        why = ", ".join(f"{s[c]} {CAUSE_TEXT[c]}" for c in CAUSES if s.get(c))
        where = [
            f"{g['at_s']:.3f} s ({g['missing']})"
            for g in s.get("largest_gaps") or []
            if (g.get("causes") or {}).get("lost")
        ]
        lines.append(
            f"- {topic}: {s['received']} kept, {s['missing']} missing"
            + (f" ({why})" if why else "")
            + (f"; lost at {', '.join(where)}" if where else "")
        )
    return lines


def _verdict(a: Mapping[str, Any] | None) -> str:
    """A segment's audit in a cell: the port's verdict / the motor line's."""
    if not a or a.get("port") is None:
        return "–"
    motor = a.get("motor")
    m = "–" if motor is None else ("within" if motor["passive"] else "EXCEEDED")
    return f"{a['verdict']} / {m}"


def report_markdown(result: dict[str, Any], figures: list[str]) -> str:
    """The human report of :func:`analyze_session`'s result."""
    ve = result["ve"]
    lines = [
        f"# bam analyze — {result['bag']}",
        "",
        f"{result['samples']} samples over {result['duration_s']:.2f} s (period "
        f"{1e3 * result['period_s']:.3f} ms). VE **{ve['kind']}** ({ve['kind_source']}), "
        f"axis **{ve['axis']}** ({ve['axis_source']}). {result['segmentation']}; the first "
        f"{result['settle_s']} s of every segment discarded (a trial: its own settle interval).",
        "",
    ]
    streams = streams_lines(result)
    if streams:
        lines += [*streams, ""]
    lines += [
        "## Segments",
        "",
        "| # | control | VE | mode | enabled | start (s) | duration (s) | samples "
        "| motor energy net / injected (J) | passivity: port / motor | starts |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, s in enumerate(result["segments"]):
        en = s.get("motor_energy") or {}
        sve = s.get("ve") or ve
        lines.append(
            f"| {i} | {s.get('control', '–')} | {sve['kind']} | {_fmt(s['mode'])} | "
            f"{_fmt(s['enabled'])} | {s['t_start_s']:.3f} | {s['duration_s']:.3f} | "
            f"{s['n_samples']} | {_fmt(en.get('net_J'))} / {_fmt(en.get('injected_J'))} | "
            f"{_verdict(s.get('passivity'))} | {'; '.join(s.get('starts') or []) or '–'} |"
        )
    for i, s in enumerate(result["segments"]):
        sve = s.get("ve") or ve
        extra = [f"VE {sve['kind']} ({sve['kind_source']})"]
        if sve.get("parameters"):
            extra.append(f"parameters {json.dumps(sve['parameters'], sort_keys=True)}")
        extra.append(f"axis {sve['axis']} ({sve['axis_source']})")
        if s.get("trial"):
            t = s["trial"]
            extra.append(
                f"trial {t['index']} of {t['of']}: {t['condition']}, repetition "
                f"{t['repetition']}" + (" (ABORTED)" if t.get("aborted") else "")
            )
        if s.get("controller_changes"):
            changes = json.dumps(s["controller_changes"], sort_keys=True)
            extra.append(f"controller parameters changed: {changes}")
        if s.get("excluded_no_ve"):
            extra.append(f"{s['excluded_no_ve']} samples without a VE force not analysed")
        extra += list(s.get("notes") or [])
        lines.append(f"\nSegment {i}: " + "; ".join(extra) + ".")
    table = metrics_table(result)
    if table:
        lines += ["", "## §4 metrics beside the paper", "", *table]
    conds = conditions_table(result)
    if conds:
        lines += ["", "## Conditions (mean ± SD over the repetitions)", "", *conds]
    for i, s in enumerate(result["segments"]):
        m = s.get("metrics") or {}
        if "skipped" in s:
            lines.append(f"\nSegment {i}: not analysed ({s['skipped']}).")
        if "fc" in m:
            lines.append(
                f"\nSegment {i} friction (1): F̂c {m['fc']:.2f} ± {m['fc_sd']:.2f} N, "
                f"B̂ {m['b']:.2f} ± {m['b_sd']:.2f} N·s/m, α {m['alpha']:.1f} ± "
                f"{m['alpha_sd']:.1f} s/m, σ² {m['sigma2']:.2f} N², Kc bound "
                f"{m['kc_bound']:.3f}."
            )
        if "residual_pos" in m:
            lines.append(
                f"\nSegment {i} free-motion residual (mean |force|, N) per speed bin "
                f"{m['residual_edges']} m/s: + {_list(m['residual_pos'])}, − "
                f"{_list(m['residual_neg'])}."
            )
    lines += ["", *passivity_markdown(result), "", "## Loop timing (/diagnostics)", ""]
    timing = result.get("loop_timing") or {}
    if not timing:
        lines.append("No loop statistics in /diagnostics.")
    for name, t in timing.items():
        last = t["last"]
        lines.append(
            f"- {name} ({t['reports']} reports): period p50/p99 {_fmt(last.get('period_p50_us'))}"
            f"/{_fmt(last.get('period_p99_us'))} µs, jitter p50/p99 "
            f"{_fmt(last.get('jitter_p50_us'))}/{_fmt(last.get('jitter_p99_us'))} µs, exec "
            f"p50/p99 {_fmt(last.get('exec_p50_us'))}/{_fmt(last.get('exec_p99_us'))} µs, "
            f"missed {_fmt(last.get('missed'))} of {_fmt(last.get('cycles'))} cycles "
            f"(worst p99 jitter {_fmt(t['worst'].get('jitter_p99_us'))} µs)"
        )
    if result.get("notes"):
        lines += ["", "## Notes", ""] + [f"- {n}" for n in result["notes"]]
    if figures:
        lines += ["", "Figures: " + ", ".join(figures) + "."]
    return "\n".join(lines) + "\n"


def passivity_lines(result: dict[str, Any]) -> list[str]:
    """The audit's lines (report and ``bam demo``), each about one thing
    (:func:`passivity_audit`): the verdict at the user's port; the motor's net work beyond the
    gravity hold against the friction dissipated; the protections weakened during the session
    (:func:`protection_events`; none when the bag has no protections status); the driver tank's
    state and what its clamps cost."""
    a = result.get("passivity") or {}
    port = a.get("port")
    if not a or port is None:
        return ["Passivity at the user's port: not audited (no samples)."]
    if a.get("passive"):
        head = (
            f"Passivity at the user's port: PASSIVE (energy delivered to the user "
            f"{port['energy_to_user_J']:.3f} J, decrease of stored energy "
            f"{port['stored_decrease_J']:.3f} J, tolerance {port['tolerance_J']:.3f} J)"
        )
    else:
        head = "Passivity at the user's port: FLAGGED: " + "; ".join(a.get("flags") or [])
    lines = [head + "."]
    m = a.get("motor")
    if m is None:
        lines.append("Motor: not audited (no /bam/command stream).")
    else:
        fb = m["friction_bound"]
        lines.append(
            f"Motor: {'within the friction it cancels' if m['passive'] else 'EXCEEDED'}: net "
            f"work {m['judged_net_J']:.3f} J beyond the gravity hold against "
            f"{m['friction_dissipated_low_J']:.3f} J of friction dissipated (lower bound "
            f"(4)-(6): F̂c − 2σ = {fb['fc_low_n']:.2f} N, B̂ = {fb['b_nspm']:.2f} N·s/m along "
            f"the measured ṙ; {fb['source']})."
        )
    weakened = result.get("protections")
    if weakened:
        lines.append(
            "Protections WEAKENED during the session (the nodes' own /diagnostics): "
            + "; ".join(
                f"{w['node']}: {w['text']} (in {w['reports']} of its {w['of']} reports)"
                for w in weakened
            )
            + "."
        )
    elif weakened is not None:
        lines.append("Protections: all in force (every node's protections status).")
    tk = a.get("tank")
    if tk is not None:
        clamped = tk.get("clamped")
        withheld = tk.get("withheld_J")
        lowest = tk.get("lowest_J")
        cost = f"{clamped} commands clamped, {tk.get('tank_limited')} of them by the tank" + (
            f", {withheld:.3f} J of compensation withheld" if isinstance(withheld, float) else ""
        )
        state = (
            f"lowest {lowest:.3f} J, end {tk['level_J']:.3f} J of {tk['capacity_J']:.3f} J"
            if isinstance(lowest, float) and isinstance(tk.get("level_J"), float)
            else f"capacity {tk['capacity_J']:.3f} J"
        )
        word = "" if tk["ok"] else "FINDING: " + "; ".join(tk["findings"]) + ". "
        lines.append(
            f"Driver tank (applied command, whole driver run): {word}{state}; {cost}; net "
            f"{tk['net_motor_J']:.3f} J beyond the hold against {tk['credited_J']:.3f} J "
            "credited."
        )
    return lines


def passivity_markdown(result: dict[str, Any]) -> list[str]:
    """The report's passivity audit section (lines)."""
    a = result.get("passivity") or {}
    lines = ["## Passivity audit", ""]
    if not a:
        return [*lines, "Not computed."]
    verdict, *others = passivity_lines(result)
    lines += [f"**{verdict}**", ""]
    for line in others:
        lines += [line, ""]
    port = a.get("port") or {}
    tt = port.get("tolerance_terms") or {}
    m = a.get("motor") or {}
    lines += [
        "| figure | J |",
        "|---|---|",
        f"| hand's work on the grip Σ ½(Q_k + Q_k+1)·Δq (Q = Jᵀ A f_u) | "
        f"{_fmt(port.get('hand_work_J'))} |",
        f"| energy delivered to the user E_user = −hand work | "
        f"{_fmt(port.get('energy_to_user_J'))} |",
        f"| stored-energy change ΔE: kinetic ½ m Δ(ṙ²), + potential ΔV = Σ m g sin φ Δr when "
        f"the carriage ended lower | {_fmt(port.get('stored_change_J'))} (kinetic "
        f"{_fmt(port.get('kinetic_change_J'))}, ΔV {_fmt(port.get('potential_change_J'))}, "
        f"gravity {port.get('gravity', '–')}) |",
        f"| E_user − (−ΔE), must be ≤ the tolerance | {_fmt(port.get('excess_J'))} |",
        f"| port tolerance: floor + F/T noise + integration | {_fmt(port.get('tolerance_J'))} "
        f"({_fmt(tt.get('floor_J'))} + {_fmt(tt.get('ft_noise_J'))} + "
        f"{_fmt(tt.get('integration_J'))}) |",
        f"| motor work Σ (τ/Km) Δr: net / injected | {_fmt(m.get('net_J'))} / "
        f"{_fmt(m.get('injected_J'))} |",
        f"| motor work beyond the gravity hold it provides Σ e(τ/Km, m g sin φ) Δr: net / "
        f"injected | "
        f"{_fmt(m.get('nonconservative_net_J'))} / "
        f"{_fmt(m.get('nonconservative_injected_J'))} |",
        f"| friction dissipated, lower bound (4)-(6) Σ F_low(ṙ) Δr | "
        f"{_fmt(m.get('friction_dissipated_low_J'))} |",
    ]
    lines.append("")
    if a.get("notes"):
        lines.append("Notes: " + "; ".join(a["notes"]) + ".")
    segs = [(i, s.get("passivity")) for i, s in enumerate(result.get("segments") or [])]
    segs = [(i, x) for i, x in segs if x and x.get("port")]
    if len(segs) > 1:
        lines += [
            "",
            "Per segment (its own samples: the port and the motor; the driver tank's figures "
            "are cumulative, so its line is the whole session's):",
            "",
            "| # | port | E_user − (−ΔE) / tolerance (J) | motor | net beyond the hold / "
            "friction dissipated (J) |",
            "|---|---|---|---|---|",
        ]
        for i, x in segs:
            port, motor = x["port"], x.get("motor")
            lines.append(
                f"| {i} | {x['verdict']} | {port['excess_J']:.3f} / {port['tolerance_J']:.3f} | "
                + (
                    "– | – |"
                    if motor is None
                    else f"{'within' if motor['passive'] else 'EXCEEDED'} | "
                    f"{motor['judged_net_J']:.3f} / {motor['friction_dissipated_low_J']:.3f} |"
                )
            )
    return lines


def _list(xs: list) -> str:
    return "[" + ", ".join("–" if x is None else f"{x:.2f}" for x in xs) + "]"


def _control_text(control: str) -> str:
    """A segment's control in a legend: "control on", "control off", "disabled", "unknown"."""
    return f"control {control}" if control in ("on", "off") else control


def write_figures(result: dict[str, Any], extras: list[dict], out: Path) -> list[str]:
    """Figs. 4 and 5 of the session's VE segments (:mod:`bam_experiments.figures`): one panel
    per VE kind and axis, one series per segment; none without a VE field. Returns the file
    names."""
    segs = result["segments"]
    panels4, panels5 = [], []
    for kind, axis, idx in _groups(result):
        fields = [(i, extras[i]["field"]) for i in idx if i < len(extras) and "field" in extras[i]]
        if not fields:
            continue
        series = [
            FieldSeries(
                f"segment {i} ({_control_text(extras[i]['control'])})",
                mode_colour(extras[i]["control"]),
                ex,
                segs[i]["t_start_s"],
            )
            for i, ex in fields
        ]
        ve = segs[fields[0][0]].get("ve") or result["ve"]
        damping = (ve.get("parameters") or {}).get("damping_ns_per_m")
        commanded = (
            float(damping[JOINT_INDEX[axis]])
            if kind == "viscous" and isinstance(damping, list) and len(damping) == len(JOINT_INDEX)
            else None
        )
        what = "force along r" if axis == "linear" else f"torque about {axis}"
        panels4.append(
            FieldPanel(f"Fig. 4 analog: {kind} VE, {axis} axis", axis, series, commanded)
        )
        panels5.append(
            FieldPanel(
                f"Fig. 5 analog: {kind} VE, desired (−f_ve) vs measured (A f_u), {what}",
                axis,
                series,
            )
        )
    if not panels4:
        return []
    fig4 = fig4_force_velocity(panels4, out)
    fig5 = fig5_force_tracking(panels5, out)
    return [fig4.name, fig5.name]


def write_report(result: dict[str, Any], extras: list[dict], out: str | Path) -> list[Path]:
    """DIR/report.md, DIR/metrics.json and the figures; the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = write_figures(result, extras, out)
    result = {**result, "figures": figs}
    (out / "metrics.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    (out / "report.md").write_text(report_markdown(result, figs), encoding="utf-8")
    return [out / "report.md", out / "metrics.json", *(out / f for f in figs)]


# ------------------------------------------------------------------ identification


@dataclass(frozen=True)
class FrictionTrialCheck:
    """Whether a session is a friction trial of Sec. 2.2 / Table I (:func:`friction_trial_check`):
    ``problems`` say why not (each one sentence), ``unverified`` what the bag cannot show."""

    problems: tuple[str, ...]
    unverified: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems


FRICTION_TRIAL_LIMITS = {
    "ve_max_n": 0.01,
    "brake_max_nm": 1e-3,
    "motor_max_nm": 1e-4,
    "min_bins": 3,
    "min_bin_samples": 200,
}
"""What :func:`friction_trial_check` allows: |f_ve| ≤ 0.01 N (no VE), brake shaft torques ≤ 1 mN·m
and motor ≤ 0.1 mN·m commanded (off), and speeds in at least 3 of the speed bins
(``protocol.friction.speed_bins``) with ≥ 200 samples each (a range of speeds for (1))."""


def friction_trial_check(
    data: SessionData, settle_s: float, speed_bins: list[float]
) -> FrictionTrialCheck:
    """Is the session (after ``settle_s``) a friction trial: brakes and motor commanded off, no VE
    force, the controller never in mode on (enabled), and the carriage moved at a range of
    speeds (|ṙ| over ``speed_bins``, m/s)? The limits: :data:`FRICTION_TRIAL_LIMITS`."""
    lim = FRICTION_TRIAL_LIMITS
    t = (data.stamp_ns - data.stamp_ns[0]) * 1e-9  # as identify_bag's fit
    kept = AnalysisWindow(settle_s).mask(t)
    problems: list[str] = []
    unverified: list[str] = []
    if data.f_ve is not None and np.any(kept):
        peak = float(np.max(np.abs(data.f_ve[kept])))
        if peak > lim["ve_max_n"]:
            problems.append(f"a VE force on {data.topic(Topics.VE_WRENCH)} (up to {peak:.3g} N)")
    states = controller_states(data.diagnostics)
    on = sum(1 for st in states if st.mode == "on" and st.enabled)
    if on:
        problems.append(f"the controller in mode on ({on} of {len(states)} statuses)")
    if data.command is None:
        unverified.append(f"no {data.topic(Topics.COMMAND)}: brakes and motor not seen")
        if not states:
            unverified.append("no controller state in /diagnostics: its mode not seen")
    elif np.any(kept):
        brakes = float(np.max(np.abs(data.command[kept, :3])))
        motor = float(np.max(np.abs(data.command[kept, 3])))
        if brakes > lim["brake_max_nm"]:
            problems.append(f"brakes commanded (up to {brakes:.3g} N·m)")
        if motor > lim["motor_max_nm"]:
            problems.append(f"the motor commanded (up to {motor:.3g} N·m)")
    speed = np.abs(data.qd[kept, 2])
    edges = [float(x) for x in speed_bins]
    counts = np.histogram(speed, bins=edges)[0] if speed.size else np.zeros(len(edges) - 1)
    filled = int(np.count_nonzero(counts >= lim["min_bin_samples"]))
    if filled < lim["min_bins"]:
        problems.append(
            f"too narrow a range of speeds: {filled} of the speed bins {edges} m/s hold "
            f"{lim['min_bin_samples']} samples or more (at least {lim['min_bins']} needed)"
        )
    return FrictionTrialCheck(tuple(problems), tuple(unverified))


def identify_bag(
    path: str | Path,
    mass_kg: float | None = None,
    settle_s: float = 0.0,
    progress: Callable[[float], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Friction identification (1) from the linear axis of a bag (Sec. 2.2, Table I).

    t from the joint-state header stamps, r the encoder position, force the tared F/T x (the
    user's force along +e_r), φ the mean pitch; the mass is ``mass_kg`` or the bag's controller
    parameter (else config). Samples before ``settle_s`` are dropped. Returns (metrics: the
    FrictionFit fields, residuals, φ, mass, and ``friction_trial``: :func:`friction_trial_check`'s
    problems and what it could not verify; arrays for Fig. 2). The caller decides what a session
    that is not a friction trial means (``bam identify`` refuses it)."""
    data = load_session_data(path, progress=progress)
    cfg = _config_defaults()
    check = friction_trial_check(data, settle_s, cfg["speed_bins"])
    mass = float(
        mass_kg if mass_kg is not None else _param(data.parameters, "mass_kg", cfg["mass_kg"])
    )
    g = float(_param(data.parameters, "gravity_mps2", cfg["gravity_mps2"]))
    t = (data.stamp_ns - data.stamp_ns[0]) * 1e-9
    metrics, extra = friction_metrics(
        t, data.q[:, 2], data.f_u[:, 0], data.q[:, 1], settle_s, mass, g, cfg["speed_bins"]
    )
    metrics.update(
        mass_kg=mass,
        gravity_mps2=g,
        bag=str(path),
        kc_in_force=_param(data.parameters, "kc", None),
        friction_trial={"problems": list(check.problems), "unverified": list(check.unverified)},
    )
    return json_ready(metrics), extra


def friction_figure(metrics: dict[str, Any], extra: dict[str, Any], out: Path) -> Path:
    """Fig. 2 analog of :func:`identify_bag`'s result: the friction data, the fit (1) with its
    95 % band and the compensator (2) at Kc = the bound (6)."""
    fit = extra["fit"]
    return fig2_friction(
        [
            FrictionPanel(
                "Fig. 2 analog: linear-axis friction",
                extra["velocity"],
                extra["friction"],
                fit,
                "data (F/T x − m r̈ − m g sin φ)",
                Compensator(
                    fit.fc,
                    fit.b,
                    fit.alpha,
                    fit.kc_bound,
                    f"compensator (2), Kc = bound {fit.kc_bound:.3f}",
                ),
            )
        ],
        out,
    )
