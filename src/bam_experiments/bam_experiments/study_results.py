"""A study's results (``bam study``): per condition, the mean ± SD of its repetitions' metrics
(``metrics.json``, under ``bam reproduce``'s keys) and the report (``report.md``). No ROS import.

Input: :mod:`bam_experiments.bag_analysis`'s result of each bag of the run, whose segments carry
their trial marks; the study, its conditions and its run's :class:`~bam_experiments.study.
Progress` are :mod:`bam_experiments.study`'s. Values in the paper's units (§4, Tables I-II):
force errors in N·m about pitch, N along r (:data:`bam_experiments.analysis.JOINT_UNIT`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from bam_experiments.analysis import JOINT_UNIT
from bam_experiments.paper import ANALYSED_S
from bam_experiments.study import Progress, Study

__all__ = ["study_metrics", "study_report"]


def _trial_segments(results: Sequence[Mapping[str, Any]]) -> dict[int, Mapping[str, Any]]:
    """The analysed segment of each trial index over the bags (in the order run): a trial that
    ran its whole duration wins over an aborted run of it (an interrupted bag, then --resume)."""
    out: dict[int, Mapping[str, Any]] = {}
    for result in results:
        for seg in result.get("segments", []):
            trial = seg.get("trial")
            if not trial:
                continue
            i = int(trial["index"])
            if i not in out or out[i]["trial"].get("aborted") or not trial.get("aborted"):
                out[i] = seg
    return out


def _numbers(metrics: Mapping[str, Any]) -> dict[str, float]:
    return {
        k: float(v)
        for k, v in metrics.items()
        if isinstance(v, (int, float)) and not isinstance(v, bool)
    }


def study_metrics(
    study: Study, results: Sequence[Mapping[str, Any]], seed: int = 0
) -> dict[str, Any]:
    """The study's ``metrics.json``: per condition, under ``bam reproduce``'s key
    (:attr:`Condition.key`: ``viscous/pitch/off``, ...), the mean of every numeric metric over
    its repetitions that ran whole, ``n``, the sample SD of each (``sd``, None for one) and
    every repetition kept (``repetitions``: trial index, repetition, bag segment metrics);
    aborted or unanalysed trials are listed in ``excluded``. ``results``: ``bam analyze``'s
    result of each bag of the run (:func:`bam_experiments.bag_analysis.analyze_bag`)."""
    segs = _trial_segments(results)
    by_name: dict[str, list[tuple[int, Mapping[str, Any]]]] = {}
    for i, seg in sorted(segs.items()):
        by_name.setdefault(str(seg["trial"]["condition"]), []).append((i, seg))
    out: dict[str, Any] = {}
    for cond in study.conditions:
        reps, excluded = [], []
        for i, seg in by_name.get(cond.name, []):
            metrics = seg.get("metrics") or {}
            if seg["trial"].get("aborted") or not metrics:
                excluded.append(i)
                continue
            reps.append(
                {"trial": i, "repetition": int(seg["trial"]["repetition"]), **dict(metrics)}
            )
        numeric = [_numbers(r) for r in reps]
        keys = sorted(set.intersection(*(set(n) for n in numeric))) if numeric else []
        keys = [k for k in keys if k not in ("trial", "repetition")]
        mean = {k: sum(n[k] for n in numeric) / len(numeric) for k in keys}
        sd: dict[str, float | None] = {}
        for k in keys:
            if len(numeric) < 2:
                sd[k] = None
                continue
            m = mean[k]
            sd[k] = math.sqrt(sum((n[k] - m) ** 2 for n in numeric) / (len(numeric) - 1))
        out[cond.key] = {
            **mean,
            "condition": cond.name,
            "axis": cond.axis,
            "control": cond.control,
            "ve_kind": cond.ve_kind,
            "n": len(reps),
            "sd": sd,
            "repetitions": reps,
            "excluded": excluded,
        }
    out["_meta"] = {
        "study": study.name,
        "session": study.session,
        "source": study.source,
        "order": study.order,
        "order_seed": study.order_seed,
        "repetitions": study.repetitions,
        "seed": seed,
        "trials_analysed": len(segs),
    }
    return out


_REPORT_METRICS = (
    ("damping_estimate", "damping (N·s/m)", ".2f"),
    ("damping_r2", "R²", ".3f"),
    ("rms_error_joint", "RMS error ({unit})", ".2f"),
    ("itae_paper_length", "ITAE ({unit}·s², on the paper's {paper_s:g} s)", ".0f"),
    ("fc", "F̂c (N)", ".2f"),
    ("b", "B̂ (N·s/m)", ".2f"),
    ("alpha", "α (s/m)", ".2f"),
    ("sigma2", "σ² (N²)", ".2f"),
)


def _cell(entry: Mapping[str, Any], key: str, fmt: str) -> str:
    if key not in entry:
        return "–"
    sd = (entry.get("sd") or {}).get(key)
    value = format(entry[key], fmt)
    return value if sd is None else f"{value} ± {format(sd, fmt)}"


def study_report(study: Study, metrics: Mapping[str, Any], progress: Progress) -> str:
    """The study's ``report.md``: what ran, then per condition its mean ± SD over the
    repetitions (the paper's §4 and Table I/II quantities that apply), control off and on side
    by side; the paper's own numbers are in each bag's report (``bam analyze``)."""
    meta = metrics.get("_meta", {})
    lines = [
        f"# Study {study.name}" + (f", session {study.session}" if study.session else ""),
        "",
        f"{len(progress.order)} trials ({len(study.conditions)} conditions × "
        f"{study.repetitions} repetitions, {study.order} order, order seed "
        f"{study.order_seed}); done {len(progress.done)}, aborted {len(progress.aborted)}; "
        f"bags {', '.join(progress.bags)}; simulation seed {meta.get('seed', '–')}.",
        "",
        "Each value: the mean over the condition's repetitions that ran whole ± their sample SD "
        "(no SD for one repetition); each trial analysed from its settle interval to its end "
        "(the one analysed window of every tool).",
        "",
    ]
    pairs: dict[tuple[str, str], dict[str, Mapping[str, Any]]] = {}
    for cond in study.conditions:
        base = cond.key.rsplit("/", 1)[0]
        pairs.setdefault((base, cond.axis), {})[cond.control] = metrics.get(cond.key, {})
    for (base, axis), by_control in pairs.items():
        unit = JOINT_UNIT.get(axis, "N")  # the paper's unit of the axis: N·m pitch, N linear
        shown = [
            (k, label, fmt)
            for k, label, fmt in _REPORT_METRICS
            if any(k in e for e in by_control.values())
        ]
        lines += [f"## {base}", "", "| | " + " | ".join(by_control) + " |"]
        lines.append("|---|" + "---|" * len(by_control))
        lines.append("| n | " + " | ".join(str(e.get("n", 0)) for e in by_control.values()) + " |")
        for k, label, fmt in shown:
            cells = " | ".join(_cell(e, k, fmt) for e in by_control.values())
            lines.append(f"| {label.format(unit=unit, paper_s=ANALYSED_S)} | {cells} |")
        lines.append("")
    return "\n".join(lines)
