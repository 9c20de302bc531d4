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
from collections.abc import Callable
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
from bam_msgs_py.names import ACTUATOR_NAMES, JOINT_NAMES, Topics
from bam_msgs_py.protections import COMPONENT as PROTECTIONS
from bam_session.bag_arrays import BagArrays, Stream, custom_json, load_bag, stream_or_none
from bam_session.session_bag import BagError

if TYPE_CHECKING:
    from bam_driver.driver_core import DriverParams

__all__ = [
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


def _align(base: NDArray[np.int64], s: Stream, period_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices into ``s`` for each base stamp and a validity mask (exact stamp, else ZOH)."""
    order = np.argsort(s.stamp_ns, kind="stable")
    st = s.stamp_ns[order]
    i = np.searchsorted(st, base, side="right") - 1
    valid = i >= 0
    ic = np.clip(i, 0, None)
    exact = valid & (st[ic] == base)
    if np.count_nonzero(exact) >= 0.9 * base.size:
        return order[ic], exact
    return order[ic], valid & (base - st[ic] <= 2 * period_ns)


def load_session_data(
    path: str | Path, need_wrench: bool = True, progress: Callable[[float], None] | None = None
) -> SessionData:
    """Read and align a bag; BagError (one sentence) for anything that is not a bam session."""
    required = (Topics.JOINT_STATES, Topics.WRENCH) if need_wrench else (Topics.JOINT_STATES,)
    bag: BagArrays = load_bag(path, required=required, progress=progress)
    js = bag.streams[Topics.JOINT_STATES]
    if (
        js.names[:3] != JOINT_NAMES
        or js.fields["position"].shape[1] != 3
        or js.fields["velocity"].shape[1] != 3
    ):
        raise BagError(
            f"{path}: {Topics.JOINT_STATES} is not a bam joint state (names "
            f"{list(js.names)}, {js.fields['position'].shape[1]} positions, "
            f"{js.fields['velocity'].shape[1]} velocities; expected "
            f"{list(JOINT_NAMES)} with 3 each)"
        )
    stamps, first = np.unique(js.stamp_ns, return_index=True)
    if stamps.size < 3:
        raise BagError(f"{path}: only {stamps.size} joint-state samples")
    period = int(np.median(np.diff(stamps)))
    if period <= 0:
        raise BagError(f"{path}: joint-state stamps do not advance")
    q = js.fields["position"][first]
    qd = js.fields["velocity"][first]
    keep = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qd), axis=1)
    cols: dict[str, FloatArray | None] = {}
    for topic, fname, width in (
        (Topics.WRENCH, "force", 3),
        (Topics.VE_WRENCH, "force", 3),
        (Topics.COMMAND, "effort", len(ACTUATOR_NAMES)),
    ):
        s = stream_or_none(bag, topic)
        if s is None or s.fields.get(fname) is None or s.fields[fname].shape[1] != width:
            if topic == Topics.WRENCH and need_wrench:
                raise BagError(f"{path}: {topic} has no usable force samples")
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
        vals[~ok] = 0.0 if topic != Topics.VE_WRENCH else np.nan
        cols[topic] = vals
    if np.count_nonzero(keep) < 3:
        raise BagError(f"{path}: joint states and F/T readings do not line up (no common stamps)")
    dropped = int(js.stamp_ns.size - np.count_nonzero(keep))
    notes = []
    if dropped:
        notes.append(
            f"{dropped} joint-state samples without a matching F/T sample or with a "
            "repeated stamp were left out"
        )
    f_ve = cols[Topics.VE_WRENCH]
    if f_ve is not None:
        f_ve = f_ve[keep]
        bad = ~np.all(np.isfinite(f_ve), axis=1)
        if np.any(bad):
            notes.append(f"{int(np.count_nonzero(bad))} samples without a VE force (taken as 0)")
            f_ve[bad] = 0.0
    params = custom_json(bag, "bam.parameters")
    wrench, command = cols.get(Topics.WRENCH), cols.get(Topics.COMMAND)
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
        recording=dict(custom_json(bag, "bam.recording")),
        counts=bag.counts,
        dropped=dropped,
        notes=notes,
    )


# ------------------------------------------------------------------ detection


def _param(params: dict[str, Any], name: str, default: Any) -> Any:
    """A parameter from the controller's (then the driver's) stored parameters."""
    for node in ("bam_controller", "bam_driver"):
        values = params.get(node)
        if isinstance(values, dict) and name in values:
            return values[name]
    return default


def detect_ve(data: SessionData) -> tuple[str, str, dict[str, Any]]:
    """(kind, how it was found, the VE node's parameters)."""
    nodes = [n for n in data.parameters if isinstance(n, str) and n.startswith("bam_ve_")]
    if len(nodes) == 1:
        kind = nodes[0][len("bam_ve_") :]
        p = data.parameters[nodes[0]]
        return kind, f"bag parameters ({nodes[0]})", p if isinstance(p, dict) else {}
    kinds = {
        v["kind"]
        for _st, statuses in data.diagnostics
        for name, v in statuses.items()
        if name.startswith("bam_ve_") and "kind" in v
    }
    if len(kinds) == 1:
        return kinds.pop(), "/diagnostics (VE node status)", {}
    f = data.f_ve
    if f is None or not np.any(np.abs(f) > 1e-9):
        return "free", "no VE force in /bam/ve/wrench", {}
    pd = base_velocity(data.q, data.qd)
    x, y = pd.ravel(), f.ravel()
    denom = float(np.dot(x, x))
    if denom > 0.0:
        b = -float(np.dot(x, y)) / denom
        resid = y + b * x
        r2 = 1.0 - float(np.dot(resid, resid)) / max(float(np.dot(y, y)), 1e-300)
        if b > 0.0 and r2 > 0.99:
            return "viscous", f"/bam/ve/wrench linear in velocity (R² {r2:.3f})", {}
    return "coulomb", "/bam/ve/wrench not linear in velocity", {}


def detect_axis(data: SessionData) -> tuple[str, str]:
    """(axis, how): along the VE force if any, else the axis with the most motion."""
    if data.f_ve is not None and np.any(np.abs(data.f_ve) > 1e-9):
        rms = {
            a: float(
                np.sqrt(np.mean(np.einsum("ij,ij->i", data.f_ve, axis_directions(data.q, a)) ** 2))
            )
            for a in AXES
        }
        return max(rms, key=rms.get), "direction of the VE force"  # type: ignore[arg-type]
    pd = base_velocity(data.q, data.qd)
    rms = {
        a: float(np.sqrt(np.mean(np.einsum("ij,ij->i", pd, axis_directions(data.q, a)) ** 2)))
        for a in AXES
    }
    return max(rms, key=rms.get), "axis with the most motion"  # type: ignore[arg-type]


# ------------------------------------------------------------------ segments


SINCE_KEY = "mode_since_ns"
"""The controller status' value: the stamp (ns) of the first sample stepped in its ``mode`` and
``enabled`` state (:meth:`bam_control.command_stage.CommandStage.health`)."""


@dataclass(frozen=True)
class ControllerState:
    """One controller status: its header stamp (ns), mode, enabled, and the sample stamp from
    which that state held (ns; None in bags of controllers that do not say)."""

    stamp_ns: int
    mode: str
    enabled: bool
    since_ns: int | None


def _controller_states(
    diags: list[tuple[int, dict[str, dict[str, str]]]],
) -> list[ControllerState]:
    """The statuses with a ``mode`` value (controller first), by header stamp."""
    out = []
    for stamp, statuses in diags:
        cands = [(name, v) for name, v in statuses.items() if "mode" in v]
        if not cands:
            continue
        cands.sort(key=lambda nv: "controller" not in nv[0])
        values = cands[0][1]
        enabled = values.get("enabled", "true").strip().lower() not in ("false", "0", "no", "off")
        try:
            since: int | None = int(values[SINCE_KEY])
        except (KeyError, ValueError):
            since = None
        out.append(ControllerState(stamp, values["mode"].strip().lower(), enabled, since))
    out.sort(key=lambda x: x.stamp_ns)
    return out


def control_label(mode: str | None, enabled: bool | None) -> str:
    """What a segment was: ``on`` / ``off`` (the controller's mode, enabled), ``disabled``
    (all-zero commands whatever the mode), ``unknown`` (no controller state)."""
    if enabled is False:
        return "disabled"
    return mode if mode in ("on", "off") else "unknown"


@dataclass
class Segment:
    """Samples [start, stop) of one controller state; its time runs from ``origin_ns`` (one
    period before the stamp its state took effect at: :class:`~bam_experiments.analysis.
    AnalysisWindow`)."""

    start: int
    stop: int
    mode: str | None
    enabled: bool | None
    origin_ns: int

    @property
    def control(self) -> str:
        """:func:`control_label` of the segment."""
        return control_label(self.mode, self.enabled)


def segments(data: SessionData) -> tuple[list[Segment], str]:
    """Split by controller state; (segments, how).

    A controller that says from which sample stamp its state holds (``mode_since_ns``) splits
    the session exactly there, and each segment starts one period before that sample, whatever
    the recorder kept and whenever the status was published. Older bags split at the statuses'
    header stamps, each segment starting one period before its first sample."""
    states = _controller_states(data.diagnostics)
    n = data.stamp_ns.size
    period = data.period_ns
    first = int(data.stamp_ns[0]) - period
    if not states:
        return [
            Segment(0, n, None, None, first)
        ], "no controller state in /diagnostics: one segment"
    exact = [st for st in states if st.since_ns is not None]
    marks: dict[int, tuple[str, bool]] = {}
    if exact:
        for st in exact:  # by header stamp: the newest word on a since stamp wins
            marks[int(st.since_ns)] = (st.mode, st.enabled)  # type: ignore[arg-type]
        how = (
            "controller mode/enabled from /diagnostics, each from the sample it took effect "
            f"at ({SINCE_KEY})"
        )
    else:
        for st in states:
            marks[st.stamp_ns] = (st.mode, st.enabled)
        how = "controller mode/enabled from /diagnostics (at the statuses' stamps)"
    at = np.array(sorted(marks), dtype=np.int64)
    labels = [marks[int(a)] for a in at]
    which = np.clip(np.searchsorted(at, data.stamp_ns, side="right") - 1, 0, None)
    # consecutive marks with the same state are one segment (from the first of them)
    run_start = [0]
    for i in range(1, len(labels)):
        run_start.append(run_start[-1] if labels[i] == labels[i - 1] else i)
    runs = np.array(run_start)[which]
    cuts = np.flatnonzero(np.diff(runs)) + 1
    segs = []
    for a, b in itertools.pairwise([0, *cuts.tolist(), n]):
        mark = int(runs[a])
        mode, enabled = labels[mark]
        if exact:
            origin = min(int(at[mark]), int(data.stamp_ns[a])) - period
        else:
            origin = int(data.stamp_ns[a]) - period
        segs.append(Segment(a, b, mode, enabled, origin))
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


def analyze_session(
    data: SessionData,
    settle_s: float | None = None,
    axis: str | None = None,
    kind: str | None = None,
) -> tuple[dict[str, Any], list[dict]]:
    """Metrics of an aligned session: (JSON-ready result, per-segment arrays for figures).

    Every segment is analysed over the one window of every tool
    (:class:`~bam_experiments.analysis.AnalysisWindow`): from ``settle_s`` after its start to
    its end."""
    cfg = _config_defaults()
    settle = float(cfg["settle_s"] if settle_s is None else settle_s)
    found_kind, kind_how, ve_params = detect_ve(data)
    if kind is not None:
        found_kind, kind_how = kind, "given"
    found_axis, axis_how = detect_axis(data)
    if axis is not None:
        found_axis, axis_how = axis, "given"
    segs, seg_how = segments(data)
    km = float(_param(data.parameters, "km_m", cfg["km_m"]))
    mass = float(_param(data.parameters, "mass_kg", cfg["mass_kg"]))
    g = float(_param(data.parameters, "gravity_mps2", cfg["gravity_mps2"]))
    period_s = data.period_ns * 1e-9
    window = AnalysisWindow(settle)
    session_origin = int(data.stamp_ns[0]) - data.period_ns
    results, extras = [], []
    for seg in segs:
        stop = seg.stop
        sl = slice(seg.start, stop)
        tau = ((data.stamp_ns[sl] - seg.origin_ns) * 1e-9).astype(np.float64)
        rec: dict[str, Any] = {
            "mode": seg.mode,
            "enabled": seg.enabled,
            "control": seg.control,
            "t_start_s": float((seg.origin_ns - session_origin) * 1e-9),
            "duration_s": float(tau[-1]) if tau.size else 0.0,
            "n_samples": int(stop - seg.start),
        }
        extra: dict[str, Any] = {"mode": seg.mode, "enabled": seg.enabled, "control": seg.control}
        if data.command is not None:
            rec["motor_energy"] = motor_energy(data.q[sl, 2], data.command[sl, 3], km)
            rec["motor_energy"]["km_m"] = km
        if tau.size == 0 or tau[-1] <= settle + 1.0:
            rec["skipped"] = f"shorter than settle {settle} s + 1 s"
            results.append(rec)
            extras.append(extra)
            continue
        try:
            if found_kind == "free" or data.f_ve is None:
                if found_axis == "linear":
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
                else:
                    w = window.mask(tau)
                    e_dir = axis_directions(data.q[sl][w], found_axis)
                    v = np.einsum("ij,ij->i", base_velocity(data.q[sl][w], data.qd[sl][w]), e_dir)
                    f = np.einsum("ij,ij->i", sensor_to_base(data.q[sl][w], data.f_u[sl][w]), e_dir)
                    res = free_motion_residual(v, f, cfg["speed_bins"])
                    m = {
                        "residual_edges": cfg["speed_bins"],
                        "residual_pos": res.positive.tolist(),
                        "residual_neg": res.negative.tolist(),
                    }
            else:
                m, ex = field_metrics(
                    tau, data.q[sl], data.qd[sl], data.f_u[sl], data.f_ve[sl], found_axis, settle
                )
                extra["field"] = ex
        except ValueError as exc:
            rec["skipped"] = " ".join(str(exc).split())
            m = {}
        rec["metrics"] = m
        results.append(rec)
        extras.append(extra)
    guard = guard_figures(data.diagnostics)
    dp, dp_source = driver_params_in_force(data.parameters)
    audit = passivity_audit(
        (data.stamp_ns - data.stamp_ns[0] + data.period_ns) * 1e-9,
        data.q,
        data.qd,
        data.f_u,
        None if data.command is None else data.command[:, 3],
        km,
        mass,
        g,
        FrictionBound.from_guard(dp.guard, f"driver guard estimates, {dp_source}"),
        float(cfg["ft_noise_std_n"]),
        guard,
        velocity_lag_samples=(dp.velocity_window - 1) // 2,
    )
    audit["motor_source"] = "commanded torque (/bam/command), before the driver's guard"
    result = {
        "bag": data.path,
        "ve": {
            "kind": found_kind,
            "kind_source": kind_how,
            "parameters": ve_params,
            "axis": found_axis,
            "axis_source": axis_how,
        },
        "settle_s": settle,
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
        "counts": data.counts,
        "notes": list(data.notes)
        + ([] if data.command is not None else ["no /bam/command: motor energy not computed"]),
    }
    return json_ready(result), extras


def analyze_bag(
    path: str | Path,
    settle_s: float | None = None,
    axis: str | None = None,
    kind: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> tuple[dict[str, Any], list[dict]]:
    """:func:`load_session_data` + :func:`analyze_session`."""
    data = load_session_data(path, progress=progress)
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


def metrics_table(result: dict[str, Any]) -> list[str]:
    """The §4 metrics of every VE segment beside the paper's (markdown lines; none for a
    session without a VE field): the damping regression (N·s/m, Cartesian along the axis, as
    §4.2), RMS error and ITAE in the axis' joint unit (N·m pitch and yaw, N linear: the paper's),
    ITAE on the paper's trial length (:func:`bam_experiments.paper.itae_on_paper_length`), and
    the paper's own numbers for the segment's field, axis and control. ``bam demo`` prints these
    lines and ``bam analyze``'s report holds them: one table of the same bag, the same digits."""
    ve = result["ve"]
    kind, axis = ve["kind"], ve["axis"]
    segs = result["segments"]
    if kind in ("free",) or not any(
        "rms_error_joint" in (s.get("metrics") or {}) or "skipped" in s for s in segs
    ):
        return []
    unit = JOINT_UNIT.get(axis, "N")
    damping = (ve.get("parameters") or {}).get("damping_ns_per_m")
    commanded = (
        f" ({damping[JOINT_INDEX[axis]]:g} N·s/m commanded)"
        if kind == "viscous" and isinstance(damping, list) and len(damping) == len(JOINT_INDEX)
        else ""
    )
    lines = [
        f"{kind.capitalize()} field{commanded}, {axis} axis; each segment from "
        f"{result['settle_s']:g} s after its start to its end:",
        "",
        f"| # | control | analysed (s) | damping (N·s/m) ± SE | R² | RMS error ({unit}) | "
        f"ITAE ({unit}·s², on {ANALYSED_S:g} s) | paper |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, s in enumerate(segs):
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
    lines += [
        "",
        f"ITAE on the paper's trial length: ours × ({ANALYSED_S:g} s / analysed)² (ITAE grows "
        f"as T²; the {ANALYSED_S:g} s its Coulomb RMS and ITAE imply, bam_experiments.paper).",
    ]
    return lines


def report_markdown(result: dict[str, Any], figures: list[str]) -> str:
    """The human report of :func:`analyze_session`'s result."""
    ve = result["ve"]
    lines = [
        f"# bam analyze — {result['bag']}",
        "",
        f"{result['samples']} samples over {result['duration_s']:.2f} s (period "
        f"{1e3 * result['period_s']:.3f} ms). VE **{ve['kind']}** ({ve['kind_source']}), "
        f"axis **{ve['axis']}** ({ve['axis_source']}). {result['segmentation']}; first "
        f"{result['settle_s']} s of every segment discarded.",
        "",
    ]
    rec = result.get("recording") or {}
    if rec:
        lines += [
            f"Recording: {'complete' if rec.get('complete') else 'INCOMPLETE'} "
            f"(recorder's stream check).",
            "",
        ]
    lines += [
        "## Segments",
        "",
        "| # | control | mode | enabled | start (s) | duration (s) | samples "
        "| motor energy net / injected (J) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, s in enumerate(result["segments"]):
        en = s.get("motor_energy") or {}
        lines.append(
            f"| {i} | {s.get('control', '–')} | {_fmt(s['mode'])} | {_fmt(s['enabled'])} | "
            f"{s['t_start_s']:.3f} | {s['duration_s']:.3f} | {s['n_samples']} | "
            f"{_fmt(en.get('net_J'))} / {_fmt(en.get('injected_J'))} |"
        )
    table = metrics_table(result)
    if table:
        lines += ["", "## §4 metrics beside the paper", "", *table]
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
    return lines


def _list(xs: list) -> str:
    return "[" + ", ".join("–" if x is None else f"{x:.2f}" for x in xs) + "]"


def _control_text(control: str) -> str:
    """A segment's control in a legend: "control on", "control off", "disabled", "unknown"."""
    return f"control {control}" if control in ("on", "off") else control


def write_figures(result: dict[str, Any], extras: list[dict], out: Path) -> list[str]:
    """Figs. 4 and 5 of the session's VE segments (:mod:`bam_experiments.figures`), one series
    per segment; none without a VE field. Returns the file names."""
    fields = [(i, e["field"]) for i, e in enumerate(extras) if "field" in e]
    if not fields:
        return []
    axis, kind = result["ve"]["axis"], result["ve"]["kind"]
    series = [
        FieldSeries(
            f"segment {i} ({_control_text(extras[i]['control'])})",
            mode_colour(extras[i]["control"]),
            ex,
            result["segments"][i]["t_start_s"],
        )
        for i, ex in fields
    ]
    damping = (result["ve"].get("parameters") or {}).get("damping_ns_per_m")
    commanded = (
        float(damping[JOINT_INDEX[axis]])
        if isinstance(damping, list) and len(damping) == len(JOINT_INDEX)
        else None
    )
    fig4 = fig4_force_velocity(
        [FieldPanel(f"Fig. 4 analog: {kind} VE, {axis} axis", axis, series, commanded)], out
    )
    what = "force along r" if axis == "linear" else f"torque about {axis}"
    fig5 = fig5_force_tracking(
        [FieldPanel(f"Fig. 5 analog: desired (−f_ve) vs measured (A f_u), {what}", axis, series)],
        out,
    )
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
            problems.append(f"a VE force on {Topics.VE_WRENCH} (up to {peak:.3g} N)")
    states = _controller_states(data.diagnostics)
    on = sum(1 for st in states if st.mode == "on" and st.enabled)
    if on:
        problems.append(f"the controller in mode on ({on} of {len(states)} statuses)")
    if data.command is None:
        unverified.append(f"no {Topics.COMMAND}: brakes and motor not seen")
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
