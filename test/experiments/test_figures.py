"""The one figures module (Figs. 2, 4, 5) and its one 95 % band, for batch traces and bags."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from bam_control.friction import friction_model
from bam_control.identification import FrictionFit
from bam_control.passivity import cancelled_ratio, confidence_half_width, kc_bound
from bam_driver.passivity_guard import GuardParams
from bam_experiments import figures
from bam_experiments.commands import reproduce
from bam_experiments.metrics import DampingFit
from bam_experiments.protocols import load_config

FIT = FrictionFit(15.81, 0.05, 7.59, 0.04, 19.72, 0.2, 5.47, 0.704, 0.54, 1000)


def test_one_band_for_the_figure_the_bound_and_the_guard() -> None:
    band = confidence_half_width(5.47)
    assert band == pytest.approx(2.0 * math.sqrt(5.47))  # the paper's 95 %: 2σ
    assert kc_bound(15.81, 5.47) == pytest.approx(1.0 - band / 15.81)
    assert round(kc_bound(15.81, 5.47), 3) == 0.704  # Table I
    assert cancelled_ratio(15.81, 5.47) == pytest.approx((15.81 - band) / (15.81 + band))
    guard = GuardParams()
    assert guard.f_low_n == pytest.approx(guard.fc_hat_n - confidence_half_width(guard.sigma2_n2))
    with pytest.raises(ValueError, match="sigma2"):
        confidence_half_width(-1.0)


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The matplotlib figures the figures module saves, kept open for inspection."""
    kept: list[Any] = []

    def keep(fig: Any, out: Path, name: str) -> Path:
        kept.append(fig)
        return out / name

    monkeypatch.setattr(figures, "_save", keep)
    return kept


def _lines(ax: Any, style: str) -> list[Any]:
    return [ln for ln in ax.get_lines() if ln.get_linestyle() == style]


def test_fig2_band_is_the_fit_plus_minus_two_sigma(drawn: list[Any], tmp_path: Path) -> None:
    v = np.linspace(-1.0, 1.0, 500)
    comp = figures.Compensator(15.81, 7.59, 19.72, 0.704, "compensator")
    panels = [
        figures.FrictionPanel("A", v, friction_model(v, 15.81, 7.59, 19.72), FIT, "d", comp),
        figures.FrictionPanel("B", v, friction_model(v, 5.0, 1.0, 19.72), FIT),
    ]
    assert figures.fig2_friction(panels, tmp_path) == tmp_path / figures.FIG2
    (fig,) = drawn
    axes = fig.get_axes()
    assert len(axes) == 2
    fit_line = next(ln for ln in _lines(axes[0], "-") if ln.get_color() == "k")
    upper, lower = _lines(axes[0], ":")
    band = upper.get_ydata() - fit_line.get_ydata()
    np.testing.assert_allclose(band, 2.0 * math.sqrt(FIT.sigma2))
    np.testing.assert_allclose(fit_line.get_ydata() - lower.get_ydata(), band)
    assert "±2 σ" in upper.get_label()
    assert len(axes[1].get_lines()) == 4  # data, fit, band ×2: no compensator given


def _field(seed: int, damping: float, free: bool) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 2.0, 0.001)
    v = 0.3 * np.sin(2 * np.pi * t)
    measured = damping * v + rng.normal(0.0, 0.5, t.size)
    return {
        "t": t,
        "velocity": v,
        "desired": damping * v,
        "measured": measured,
        "free": (v > 0.2) if free else None,
        "fit": DampingFit(damping, 0.1, 0.99, 0.0, t.size),
    }


def test_field_figures_one_line_per_series(drawn: list[Any], tmp_path: Path) -> None:
    series = [
        figures.FieldSeries("off", figures.mode_colour("off"), _field(0, 60.0, False)),
        figures.FieldSeries("on", figures.mode_colour("on"), _field(1, 44.0, True), 2.0),
    ]
    panel = figures.FieldPanel("P", "linear", series, commanded_nspm=44.0, coulomb_n=15.0)
    assert figures.fig4_force_velocity([panel], tmp_path).name == "fig4_force_velocity.png"
    assert figures.fig5_force_tracking([panel, panel], tmp_path).name == "fig5_force_tracking.png"
    fig4, fig5 = drawn
    (ax4,) = fig4.get_axes()
    labels = [ln.get_label() for ln in ax4.get_lines() if not ln.get_label().startswith("_")]
    assert labels == [
        "off: 60.0 ± 0.10 N·s/m, R² 0.99",
        "on: 44.0 ± 0.10 N·s/m, R² 0.99",
        "commanded 44 N·s/m",
    ]
    top, _ = fig5.get_axes()
    measured = [ln for ln in top.get_lines() if ln.get_label().startswith("measured")]
    assert [ln.get_color() for ln in measured] == ["tab:red", "tab:blue"]
    assert measured[1].get_xdata()[0] == pytest.approx(2.0)  # the second segment's offset
    assert sum(ln.get_linestyle() == "-" and ln.get_color() == "0.4" for ln in top.get_lines()) == 2
    assert "free-mode" not in top.get_title()  # one series knows its free mode
    assert figures.mode_colour(None) == "tab:green"
    assert figures.mode_colour("disabled") == "tab:gray"
    # the lines ±F̂c say what they are; the legend sits beside the data, not on it
    envelope = [ln.get_label() for ln in top.get_lines() if ln.get_color() == "0.4"]
    assert envelope[0] == "±F̂c = 15 N (friction envelope, Table I)"
    assert envelope[1].startswith("_")  # one entry for the pair
    legend = top.get_legend()
    x0, _ = legend.get_bbox_to_anchor().transformed(top.transAxes.inverted()).p0
    assert x0 > 1.0  # anchored right of the axes
    assert "±F̂c = 15 N (friction envelope, Table I)" in [t.get_text() for t in legend.get_texts()]


def test_fig5_is_in_joint_units(drawn: list[Any], tmp_path: Path) -> None:
    """Pitch in N·m, as the paper and every table: the joint arrays of field_metrics are drawn."""
    a = _field(0, 44.0, False)
    a.update(desired_joint=a["desired"] * 0.76, measured_joint=a["measured"] * 0.76)
    a["joint_unit"] = "N·m"
    panel = figures.FieldPanel("P", "pitch", [figures.FieldSeries("on", "tab:blue", a)])
    figures.fig5_force_tracking([panel], tmp_path)
    (ax,) = drawn[0].get_axes()
    assert ax.get_ylabel() == "torque about pitch (N·m)"
    measured = next(ln for ln in ax.get_lines() if ln.get_label().startswith("measured"))
    np.testing.assert_allclose(
        measured.get_ydata(), a["measured_joint"][: measured.get_ydata().size]
    )


def test_fig5_of_a_long_session_shows_windows(drawn: list[Any], tmp_path: Path) -> None:
    """A 12-minute session is not drawn as a solid block: each segment shows the first
    FIG5_WINDOW_S of its analysed window, in a subplot of its own when they lie far apart, and
    the title says so."""
    rng = np.random.default_rng(0)
    t = np.arange(3.0, 360.0, 0.001)
    v = 0.3 * np.sin(2 * np.pi * 0.3 * t)
    arrays = {
        "t": t,
        "velocity": v,
        "desired": 44.0 * v,
        "measured": 44.0 * v + rng.normal(0.0, 0.5, t.size),
        "free": None,
        "fit": DampingFit(44.0, 0.1, 0.99, 0.0, t.size),
    }
    series = [
        figures.FieldSeries("segment 0 (control off)", "tab:red", arrays, 0.0),
        figures.FieldSeries("segment 1 (control on)", "tab:blue", arrays, 360.0),
    ]
    figures.fig5_force_tracking([figures.FieldPanel("P", "linear", series)], tmp_path)
    left, right = drawn[0].get_axes()
    assert (
        f"first {figures.FIG5_WINDOW_S:g} s of each segment's analysed window" in left.get_title()
    )
    for ax, offset in ((left, 0.0), (right, 360.0)):
        (measured,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("measured")]
        x = measured.get_xdata()
        assert x[0] == pytest.approx(3.0 + offset)
        assert x[-1] - x[0] <= figures.FIG5_WINDOW_S
        assert x.size <= 2 * figures._FIG5_POINTS  # decimated too


def test_reproduce_draws_the_three_figures_from_its_trials(tmp_path: Path) -> None:
    cfg = load_config()
    v = np.linspace(-1.0, 1.0, 2000)
    results = {
        ("friction", "linear", c): SimpleNamespace(
            extra={"velocity": v, "friction": friction_model(v, 15.0, 7.0, 20.0), "fit": FIT}
        )
        for c in ("off", "on")
    }
    for exp in ("viscous", "coulomb"):
        for i, axis in enumerate(("pitch", "linear")):
            for c in ("off", "on"):
                results[(exp, axis, c)] = SimpleNamespace(extra=_field(i, 44.0, c == "on"))
    reproduce._figures(results, cfg, tmp_path)
    for name in (figures.FIG2, figures.FIG4, figures.FIG5):
        assert (tmp_path / name).stat().st_size > 10_000
