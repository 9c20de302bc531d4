"""The figures of a recorded session: Figs. 4 and 5 of its VE segments, Fig. 2 of a friction trial.

Drawn by :mod:`bam_experiments.figures` (the same figures as ``bam reproduce``'s) from the arrays
:func:`bam_experiments.bag_analysis.analyze_session` and
:func:`bam_experiments.friction_trial.identify_bag` return. No ROS import.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bam_experiments.analysis import JOINT_INDEX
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
from bam_experiments.session_metrics import segment_groups

__all__ = ["friction_figure", "write_figures"]


def _control_text(control: str) -> str:
    """A segment's control in a legend: "control on", "control off", "disabled", "unknown"."""
    return f"control {control}" if control in ("on", "off") else control


def write_figures(result: dict[str, Any], extras: list[dict], out: Path) -> list[str]:
    """Figs. 4 and 5 of the session's VE segments (:mod:`bam_experiments.figures`): one panel
    per VE kind and axis, one series per segment; none without a VE field. Returns the file
    names."""
    segs = result["segments"]
    panels4, panels5 = [], []
    for kind, axis, idx in segment_groups(result):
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


def friction_figure(metrics: dict[str, Any], extra: dict[str, Any], out: Path) -> Path:
    """Fig. 2 analog of :func:`bam_experiments.friction_trial.identify_bag`'s result: the
    friction data, the fit (1) with its 95 % band and the compensator (2) at Kc = the bound
    (6)."""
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
