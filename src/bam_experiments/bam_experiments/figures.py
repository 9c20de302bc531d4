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
_COLOURS = {"on": "tab:blue", "off": "tab:red"}


def mode_colour(mode: str | None) -> str:
    """The colour of a controller mode in every figure: on blue, off red, unknown green."""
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
    fig.savefig(path, dpi=_DPI)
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
    """Fig. 4: per panel the user force against the velocity along the axis, each series' damping
    regression (estimate ± SE, R²) and the commanded damping. Writes ``out/`` :data:`FIG4`."""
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
        ax.set_ylabel("user force along the axis (N)")
        ax.legend(fontsize=7)
    return _save(fig, out, FIG4)


def fig5_force_tracking(panels: Sequence[FieldPanel], out: Path) -> Path:
    """Fig. 5: per panel (one above the other) the desired force −f_ve and the measured A f_u
    along the axis over time, the free-mode intervals shaded where known, ±F̂c when given.
    Writes ``out/`` :data:`FIG5`."""
    plt = _pyplot()
    fig, axs = plt.subplots(len(panels), 1, figsize=(10, 1 + 3 * len(panels)), squeeze=False)
    for ax, p in zip(axs[:, 0], panels, strict=True):
        free_known = False
        for i, s in enumerate(p.series):
            a = s.arrays
            k = _step(a["t"].size, _FIG5_POINTS)
            t = a["t"][::k] + s.t_offset_s
            ax.plot(t, a["desired"][::k], "k:", lw=1, label="desired (−f_ve)" if i == 0 else None)
            ax.plot(t, a["measured"][::k], color=s.colour, lw=0.8, label=f"measured, {s.label}")
            if a.get("free") is not None:
                ax.fill_between(
                    t,
                    0,
                    1,
                    where=a["free"][::k],
                    color="0.85",
                    transform=ax.get_xaxis_transform(),
                    label="free mode" if not free_known else None,
                )
                free_known = True
        if p.coulomb_n is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * p.coulomb_n, color="0.4", lw=0.8)
        ax.set_title(p.title + ("" if free_known else " (free-mode intervals not known)"))
        ax.set_ylabel(f"force along {p.axis} (N)")
        ax.legend(fontsize=7, loc="upper right")
    axs[-1, 0].set_xlabel("t (s)")
    return _save(fig, out, FIG5)
