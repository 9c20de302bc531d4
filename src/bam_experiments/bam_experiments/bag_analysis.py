"""Analysis of a recorded session bag: its segments, each one's VE, metrics and audit; the report.

:func:`analyze_bag` reads and aligns a bag (:func:`bam_session.session_data.load_session_data`)
and :func:`analyze_session`

* cuts the session into its ordered segments (:func:`bam_experiments.segmentation.
  segment_session`: a study's trials; else wherever the VE publishing, its parameters, the
  controller's mode/enabled state or its parameters change; without any the whole bag is one
  segment);
* gives each segment its VE kind (``bam.parameters`` in the metadata: the one ``bam_ve_<kind>``
  node; else the ``kind`` value of the VE node's ``/diagnostics`` status; else from
  ``/bam/ve/wrench``: :func:`bam_experiments.session_metrics.classify_ve_force`) and tested axis;
* computes per segment the metrics of :mod:`bam_experiments.analysis` over the one analysed
  window of every tool (:class:`~bam_experiments.analysis.AnalysisWindow`: a segment's time τ
  starts one period before the sample its controller state took effect at, as a batch trial's
  t = 0 precedes its first sample by one period; the first ``settle`` seconds are dropped; the
  window runs to the segment's end; :mod:`bam_experiments.session_metrics`), the motor's work
  Σ (τ_m / Km) Δr from ``/bam/command`` and the loop timing the driver reports on
  ``/diagnostics`` (:mod:`bam_session.node_statuses`);
* audits the whole session's passivity (:func:`bam_experiments.passivity_audit.
  passivity_audit`): the energy delivered to the user against the decrease of stored energy, and
  the motor's net work against the friction dissipated (lower bound of (4)-(6) from the driver's
  ``guard.*`` estimates), with the driver guard's own tank figures from ``/diagnostics``.

:func:`write_report` writes ``report.md`` (:mod:`bam_experiments.session_report`),
``metrics.json`` and the Fig. 4 / Fig. 5 analogs (:mod:`bam_experiments.session_figures`).
No ROS import.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.jsonable import json_ready
from bam_experiments.passivity_audit import FrictionBound, motor_energy, passivity_audit
from bam_experiments.segmentation import Evidence, segment_session
from bam_experiments.session_figures import write_figures
from bam_experiments.session_metrics import (
    axis_of,
    bag_parameter,
    classify_ve_force,
    condition_summary,
    config_defaults,
    detect_axis,
    driver_params_in_force,
    segment_audit,
    segment_metrics,
    session_ve,
)
from bam_experiments.session_report import report_markdown
from bam_session.node_statuses import guard_figures, loop_timing, protection_events
from bam_session.session_data import SessionData, load_session_data

__all__ = [
    "analyze_bag",
    "analyze_session",
    "write_report",
]


def _evidence(data: SessionData) -> Evidence:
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
    session's). A study's bag adds ``conditions`` (:func:`~bam_experiments.session_metrics.
    condition_summary`). ``settle_s``, ``axis`` and ``kind`` given override what the bag says
    for every segment."""
    cfg, config_notes = config_defaults()
    settle_default = float(cfg["settle_s"] if settle_s is None else settle_s)
    segs, seg_how, seg_notes = segment_session(_evidence(data))
    session_axis, session_axis_how = (axis, "given") if axis is not None else detect_axis(data)
    km = float(bag_parameter(data.parameters, "km_m", cfg["km_m"]))
    mass = float(bag_parameter(data.parameters, "mass_kg", cfg["mass_kg"]))
    g = float(bag_parameter(data.parameters, "gravity_mps2", cfg["gravity_mps2"]))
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
            rec["passivity"] = segment_audit(data, sl, km, mass, g, bound, noise_n, lag)
        if tau.size == 0 or tau[-1] <= settle + 1.0:
            rec["skipped"] = f"shorter than settle {settle} s + 1 s"
            rec["metrics"] = {}
            results.append(rec)
            extras.append(extra)
            continue
        try:
            m, more, excluded = segment_metrics(data, sl, tau, k, a, settle, cfg, mass, g)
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
        "ve": session_ve(results, session_axis, session_axis_how),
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
        + config_notes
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
    """:func:`~bam_session.session_data.load_session_data` + :func:`analyze_session`."""
    data = load_session_data(path, progress=progress, namespace=namespace)
    return analyze_session(data, settle_s, axis, kind)


def write_report(result: dict[str, Any], extras: list[dict], out: str | Path) -> list[Path]:
    """DIR/report.md, DIR/metrics.json and the figures; the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = write_figures(result, extras, out)
    result = {**result, "figures": figs}
    (out / "metrics.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    (out / "report.md").write_text(report_markdown(result, figs), encoding="utf-8")
    return [out / "report.md", out / "metrics.json", *(out / f for f in figs)]
