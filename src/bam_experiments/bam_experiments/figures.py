"""The paper's Figs. 2, 4 and 5, drawn once for batch traces (``bam reproduce``) and for bags
(``bam analyze``, ``bam identify``, ``bam demo``).

The callers pass the arrays the trial metrics return (:func:`bam_experiments.analysis.
friction_metrics` and :func:`~bam_experiments.analysis.field_metrics`, the same for a batch trace
and a bag) grouped into panels; each function writes one PNG under its fixed file name
(:data:`FIG2`, :data:`FIG4`, :data:`FIG5`) and returns its path. Matplotlib is imported only when
a figure is drawn, with the headless Agg backend.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bam_control.friction import compensator, friction_model
from bam_control.passivity import CONFIDENCE_SIGMAS, confidence_half_width

if TYPE_CHECKING:
    from bam_control.identification import FrictionFit

__all__ = [
    "FIG2",
    "FIG4",
    "FIG5",
    "FIG5_WINDOW_S",
    "Compensator",
    "FieldPanel",
    "FieldSeries",
    "FrictionPanel",
    "fig2_friction",
    "fig4_force_velocity",
    "fig5_force_tracking",
    "mode_colour",
]

FIG2 = "fig2_friction.png"
"""Fig. 2 analog: friction against velocity, fit (1) with its 95 % band, the compensator (2)."""
FIG4 = "fig4_force_velocity.png"
"""Fig. 4 analog: user force against velocity in a viscous field, the damping regression."""
FIG5 = "fig5_force_tracking.png"
"""Fig. 5 analog: desired (−f_ve) and measured (A f_u) force over time, free mode shaded."""

_DPI = 120
_FIG2_POINTS = 5000  # at most this many dots per series: fast to draw, the same picture
_FIG4_POINTS = 4000
_FIG5_POINTS = 15000
_COLOURS = {"on": "tab:blue", "off": "tab:red", "disabled": "tab:gray"}


def mode_colour(mode: str | None) -> str:
    """The colour of a segment's control in every figure (:func:`bam_experiments.segmentation.
    control_label`): on blue, off red, disabled grey, unknown green."""
    return _COLOURS.get(mode or "", "tab:green")


@dataclass(frozen=True)
class Compensator:
    """The compensator (2) drawn on a Fig. 2 panel: its estimates (N, N·s/m, s/m) and gain."""

    fc_hat_n: float
    b_hat_nspm: float
    alpha_spm: float
    kc: float
    label: str


@dataclass(frozen=True)
class FrictionPanel:
    """One Fig. 2 panel: friction samples (m/s, N), their fit (1), optionally a compensator."""

    title: str
    velocity: np.ndarray
    friction: np.ndarray
    fit: FrictionFit
    data_label: str = "data"
    compensator: Compensator | None = None


@dataclass(frozen=True)
class FieldSeries:
    """One trial or segment of a VE field: the figure arrays of ``field_metrics`` (``t``,
    ``velocity``, ``desired``, ``measured``, ``free`` or None, ``fit``), a label and a colour;
    ``t_offset_s`` shifts it on Fig. 5's time axis (segments of one bag)."""

    label: str
    colour: str
    arrays: Mapping[str, Any]
    t_offset_s: float = 0.0


@dataclass(frozen=True)
class FieldPanel:
    """One panel of Fig. 4 or 5: the series of one axis. ``commanded_nspm`` draws the commanded
    damping on Fig. 4, ``coulomb_n`` the lines ±F̂c on Fig. 5."""

    title: str
    axis: str
    series: Sequence[FieldSeries]
    commanded_nspm: float | None = None
    coulomb_n: float | None = None


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: Path, name: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    path = out / name
    fig.savefig(path, dpi=_DPI, bbox_inches="tight")  # legends beside the axes are kept
    _pyplot().close(fig)
    return path


def _step(n: int, points: int) -> int:
    return max(1, n // points)


def fig2_friction(panels: Sequence[FrictionPanel], out: Path) -> Path:
    """Fig. 2: per panel the friction samples, the fit (1) with its 95 % confidence band
    F̂ ± 2σ (:func:`bam_control.passivity.confidence_half_width`, the band of (6)) and the
    compensator (2) when given; side by side, one y axis. Writes ``out/`` :data:`FIG2`."""
    plt = _pyplot()
    fig, axs = plt.subplots(
        1, len(panels), figsize=(5 * len(panels) + 1, 4.5), sharey=True, squeeze=False
    )
    for ax, p in zip(axs[0], panels, strict=True):
        v, f, fit = p.velocity, p.friction, p.fit
        k = _step(v.size, _FIG2_POINTS)
        ax.plot(v[::k], f[::k], ".", ms=1, color="0.7", label=p.data_label)
        vv = np.linspace(float(v.min()), float(v.max()), 400)
        fm = friction_model(vv, fit.fc, fit.b, fit.alpha)
        ax.plot(
            vv,
            fm,
            "k-",
            label=f"fit (1): F̂c {fit.fc:.2f} N, B̂ {fit.b:.2f} N·s/m, α {fit.alpha:.1f} s/m",
        )
        band = confidence_half_width(fit.sigma2)
        ax.plot(vv, fm + band, "k:", label=f"95 % band (±{CONFIDENCE_SIGMAS:g} σ, as in (6))")
        ax.plot(vv, fm - band, "k:")
        c = p.compensator
        if c is not None:
            ax.plot(
                vv,
                compensator(vv, c.fc_hat_n, c.b_hat_nspm, c.alpha_spm, c.kc),
                color="tab:blue",
                label=c.label,
            )
        ax.set_title(p.title)
        ax.set_xlabel("ṙ (m/s)")
        ax.legend(fontsize=7)
    axs[0][0].set_ylabel("friction (N)")
    return _save(fig, out, FIG2)


def fig4_force_velocity(panels: Sequence[FieldPanel], out: Path) -> Path:
    """Fig. 4: per panel the user force against the velocity along the axis direction, both
    Cartesian (N, m/s) on every axis, as §4.2 defines the rendered damping (N·s/m), each series'
    damping regression (estimate ± SE, R²) and the commanded damping; legends below the plots.
    Writes ``out/`` :data:`FIG4`."""
    plt = _pyplot()
    fig, axs = plt.subplots(1, len(panels), figsize=(5 * len(panels) + 1, 4.5), squeeze=False)
    for ax, p in zip(axs[0], panels, strict=True):
        for s in p.series:
            v, f, fit = s.arrays["velocity"], s.arrays["measured"], s.arrays["fit"]
            k = _step(v.size, _FIG4_POINTS)
            ax.plot(v[::k], f[::k], ".", ms=1, color=s.colour, alpha=0.4)
            vv = np.linspace(float(v.min()), float(v.max()), 10)
            ax.plot(
                vv,
                fit.estimate * vv + fit.intercept,
                color=s.colour,
                label=f"{s.label}: {fit.estimate:.1f} ± {fit.se:.2f} N·s/m, R² {fit.r2:.2f}",
            )
        if p.commanded_nspm is not None:
            lo, hi = ax.get_xlim()
            vv = np.linspace(lo, hi, 10)
            ax.plot(vv, p.commanded_nspm * vv, "k--", label=f"commanded {p.commanded_nspm:g} N·s/m")
        ax.set_title(p.title)
        ax.set_xlabel(f"velocity along the {p.axis} direction (m/s)")
        ax.set_ylabel("user force along the axis (N, Cartesian as in §4.2)")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), borderaxespad=0.0)
    return _save(fig, out, FIG4)


FIG5_WINDOW_S = 40.0
"""Fig. 5 draws at most this many seconds of each series (the start of its analysed window):
a 0.3 Hz trial is a dozen cycles, readable; a 12-minute session at full length is a solid block
of colour. The panel's title says when a series was cut."""
FIG5_SPAN_S = 120.0
"""Series whose drawn windows span more than this (s) on one time axis get a subplot each."""

_JOINT_WORD = {"yaw": "torque about yaw", "pitch": "torque about pitch", "linear": "force along r"}


def _fig5_arrays(a: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, str]:
    """(desired, measured, unit) of a series in the axis' joint unit when the arrays have it."""
    if "desired_joint" in a:
        return a["desired_joint"], a["measured_joint"], str(a.get("joint_unit", "N"))
    return a["desired"], a["measured"], "N"


def _fig5_window(s: FieldSeries) -> tuple[np.ndarray, bool]:
    """Indices of the series drawn (its first :data:`FIG5_WINDOW_S`, decimated to at most
    ``_FIG5_POINTS``) and whether it was cut."""
    t = np.asarray(s.arrays["t"], dtype=float)
    n = int(np.searchsorted(t, t[0] + FIG5_WINDOW_S, side="right")) if t.size else 0
    return np.arange(0, n, _step(n, _FIG5_POINTS)), n < t.size


def fig5_force_tracking(panels: Sequence[FieldPanel], out: Path) -> Path:
    """Fig. 5: per panel (one above the other) the desired −f_ve and the measured A f_u about or
    along the joint over time (N·m pitch and yaw, N linear: the paper's units), the free-mode
    intervals shaded where known, the lines ±F̂c (the friction envelope) when given; legends
    beside the plot, off the data. Each series is drawn over at most the first
    :data:`FIG5_WINDOW_S` of its analysed window, said in the title when it was cut; series
    whose windows lie far apart (:data:`FIG5_SPAN_S`) get a subplot each. Writes ``out/``
    :data:`FIG5`."""
    plt = _pyplot()
    drawn = [[(s, *_fig5_window(s)) for s in p.series] for p in panels]
    layout = []
    for rows in drawn:
        starts = [s.arrays["t"][i[0]] + s.t_offset_s for s, i, _ in rows if i.size]
        ends = [s.arrays["t"][i[-1]] + s.t_offset_s for s, i, _ in rows if i.size]
        apart = bool(starts) and max(ends) - min(starts) > FIG5_SPAN_S
        layout.append([[r] for r in rows] if apart else [rows])
    cols = max(len(groups) for groups in layout)
    fig, axs = plt.subplots(
        len(panels), cols, figsize=(10 + 2 * (cols - 1), 1 + 3 * len(panels)), squeeze=False
    )
    for row, (p, groups) in enumerate(zip(panels, layout, strict=True)):
        cut = any(c for _, _, c in (r for g in groups for r in g))
        unit = "N"
        for col in range(cols):
            ax = axs[row, col]
            if col >= len(groups):
                ax.set_visible(False)
                continue
            free_known = False
            for i, (s, idx, _) in enumerate(groups[col]):
                a = s.arrays
                desired, measured, unit = _fig5_arrays(a)
                t = np.asarray(a["t"])[idx] + s.t_offset_s
                ax.plot(t, desired[idx], "k:", lw=1, label="desired (−f_ve)" if i == 0 else None)
                ax.plot(t, measured[idx], color=s.colour, lw=0.8, label=f"measured, {s.label}")
                if a.get("free") is not None:
                    ax.fill_between(
                        t,
                        0,
                        1,
                        where=np.asarray(a["free"])[idx],
                        color="0.85",
                        transform=ax.get_xaxis_transform(),
                        label="free mode" if not free_known else None,
                    )
                    free_known = True
            if p.coulomb_n is not None:
                for sign in (1.0, -1.0):
                    ax.axhline(
                        sign * p.coulomb_n,
                        color="0.4",
                        lw=0.8,
                        label=f"±F̂c = {p.coulomb_n:g} {unit} (friction envelope, Table I)"
                        if sign > 0
                        else None,
                    )
            title = p.title if col == 0 else ""
            if col == 0 and not free_known:
                title += " (free-mode intervals not known)"
            if col == 0 and cut:
                title += f"\nfirst {FIG5_WINDOW_S:g} s of each segment's analysed window shown"
            ax.set_title(title, fontsize=9)
            ax.set_ylabel(f"{_JOINT_WORD.get(p.axis, 'force along ' + p.axis)} ({unit})")
            ax.set_xlabel("t (s)")
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return _save(fig, out, FIG5)
