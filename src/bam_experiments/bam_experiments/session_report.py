"""The Markdown report of a recorded session's analysis, and the lines ``bam demo`` prints.

From :func:`bam_experiments.bag_analysis.analyze_session`'s result: the §4 metrics beside the
paper's (:func:`metrics_table`, Table IV and §4.2), a study's conditions
(:func:`conditions_table`), what each stream misses and why (:func:`streams_lines`), the
passivity audit (:func:`passivity_lines`, :func:`passivity_markdown`: (4)-(6) and the driver's
tank) and the whole report (:func:`report_markdown`). Plain text, no ROS import.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from bam_experiments.analysis import JOINT_INDEX, JOINT_UNIT
from bam_experiments.paper import ANALYSED_S, COULOMB_RMS, ITAE, VISCOUS
from bam_experiments.segmentation import control_label
from bam_experiments.session_metrics import CONDITION_METRICS, segment_groups
from bam_session.session_bag import CAUSE_TEXT
from bam_session.stream_gaps import CAUSES

__all__ = [
    "conditions_table",
    "metrics_table",
    "passivity_lines",
    "passivity_markdown",
    "report_markdown",
    "streams_lines",
]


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
    session without a VE field), one table per VE kind and axis, segments numbered as in the
    session: the damping regression (N·s/m, Cartesian along the axis, as §4.2), RMS error and
    ITAE in the axis' joint unit (N·m pitch and yaw, N linear: the paper's), ITAE on the
    paper's trial length (:func:`bam_experiments.paper.itae_on_paper_length`), and the paper's
    own numbers for the segment's field, axis and control. ``bam demo`` prints these lines and
    ``bam analyze``'s report holds them: one table of the same bag, the same digits."""
    segs = result["segments"]
    lines: list[str] = []
    for kind, axis, idx in segment_groups(result):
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
    (:func:`~bam_experiments.session_metrics.condition_summary`); none for a session without
    trials."""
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
    """What each stream misses and why (:func:`bam_session.session_data.stream_losses`), one
    line each, and where the published samples were lost."""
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
    """The human report of :func:`bam_experiments.bag_analysis.analyze_session`'s result."""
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
    (:func:`bam_experiments.analysis.passivity_audit`): the verdict at the user's port; the
    motor's net work beyond the gravity hold against the friction dissipated; the protections
    weakened during the session (:func:`bam_session.node_statuses.protection_events`; none when
    the bag has no protections status); the driver tank's state and what its clamps cost."""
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
