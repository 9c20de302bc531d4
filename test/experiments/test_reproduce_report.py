"""bam reproduce's tables: every number of section 4.2 and Table IV beside the paper's, and the
goals judged right (synthetic metrics, no simulation)."""

from __future__ import annotations

from bam_experiments.commands.reproduce import GOALS, goal_rows, side_by_side
from bam_experiments.paper import COULOMB_RMS, ITAE, TABLE1, VISCOUS


def _metrics(scale_on: float) -> dict:
    """Metrics equal to the paper's (control off) and the paper's times ``scale_on`` (on)."""
    r: dict = {("friction", "linear", "off"): {"sigma2": TABLE1["sigma2"]}}
    for exp in ("viscous", "coulomb"):
        for axis in ("pitch", "linear"):
            for c in ("off", "on"):
                k = 1.0 if c == "off" else scale_on
                slope, se, r2 = VISCOUS[(axis, c)]
                r[(exp, axis, c)] = {
                    "damping_estimate": 44.0 if c == "on" else slope,
                    "damping_se": se,
                    "damping_r2": r2,
                    "rms_error_joint": COULOMB_RMS[(axis, c)] * k,
                    "itae_paper_length": ITAE[(exp, axis, c)] * k,
                    "free_fraction": 0.1,
                }
    return r


def test_the_paper_itself_meets_the_control_off_rows_and_the_slope_goals() -> None:
    rows = goal_rows(_metrics(1.0))
    off = [ok for g, _, ok in rows if g.startswith("off ")]
    assert len(off) == 11 and all(off)
    slopes = [ok for g, _, ok in rows if "slope within 1 %" in g]
    assert slopes == [True, True]
    # the paper's own drops: 79 %/83 % viscous ITAE, 47 %/52 % Coulomb RMS
    judged = {g: ok for g, _, ok in rows}
    assert judged["viscous pitch ITAE drop ≥ 79 %"] and judged["viscous linear ITAE drop ≥ 79 %"]
    assert not judged["Coulomb pitch RMS drop ≥ 50 %"] and judged["Coulomb linear RMS drop ≥ 50 %"]
    assert GOALS["itae_drop"] == {"viscous": 0.79, "coulomb": 0.67}


def test_worse_control_on_fails_the_drops() -> None:
    judged = {g: ok for g, _, ok in goal_rows(_metrics(3.0))}
    assert not any(ok for g, ok in judged.items() if "drop" in g)


def test_side_by_side_has_every_number() -> None:
    text = "\n".join(side_by_side(_metrics(1.0)))
    for value in (*ITAE.values(), *COULOMB_RMS.values()):
        assert f"{value}" in text
    for slope, se, r2 in VISCOUS.values():
        assert f"{slope} ± {se} (R² {r2})" in text
    assert text.count("\n") + 1 == 2 + 2 + 2 + 4 + 6 + 2
