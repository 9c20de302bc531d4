"""The trial length the paper's numbers imply, and the control-off rows ``bam calibrate`` fits.

The numbers themselves (Tables I-IV, section 4.2) are quoted once, in
:mod:`bam_control.paper_tables`; the batch tools (``bam reproduce``: the report beside the
paper, ``bam calibrate``, ``bam sweep``) read them through this module.

Trial length. The paper does not say how long a trial lasted, but ITAE = ∫ (t − t0)|e| dt grows as
T², and for a stationary error ITAE ≈ E|e| T²/2 with E|e| = √(2/π)·RMS for Gaussian errors. The
two control-off Coulomb trials give RMS and ITAE both: T = √(2·ITAE / (√(2/π)·RMS)) is 34.8 s for
pitch (3.93 N·m, 1900) and 34.8 s for linear (8.15 N, 3940) — the same, so we take
:data:`ANALYSED_S` = 34.8 s of analysed data per trial (after our settling interval).

ITAE beside the paper's. Trials of different lengths cannot be compared by their ITAE, so every
table with a "paper" column (``bam demo``, ``bam analyze``, ``bam reproduce``, ``bam
calibrate``) reports ours on the paper's trial length: :func:`itae_on_paper_length` scales an
ITAE measured over T seconds by (34.8 s / T)², exact for a stationary error, and 1 when T is
34.8 s (``bam reproduce``'s trials: ``protocol.*.duration_s`` = settle + 34.8 s).
"""

from __future__ import annotations

import math

from bam_control.paper_tables import COULOMB_RMS, ITAE, TABLE1, TABLE2, VISCOUS

__all__ = [
    "ANALYSED_S",
    "COULOMB_RMS",
    "ITAE",
    "OFF_TARGETS",
    "TABLE1",
    "TABLE2",
    "TOLERANCES",
    "VISCOUS",
    "analysed_seconds",
    "itae_on_paper_length",
]


def analysed_seconds() -> float:
    """The analysed length of one trial the paper's Coulomb RMS and ITAE imply (module
    docstring): the mean of the two axes' √(2·ITAE / (√(2/π)·RMS)) (s)."""
    mean_abs = math.sqrt(2.0 / math.pi)
    t = [
        math.sqrt(2.0 * ITAE[("coulomb", axis, "off")] / (mean_abs * COULOMB_RMS[(axis, "off")]))
        for axis in ("pitch", "linear")
    ]
    return sum(t) / len(t)


ANALYSED_S = round(analysed_seconds(), 1)
"""34.8 s: see the module docstring."""


def itae_on_paper_length(itae: float, analysed_s: float) -> float:
    """An ITAE (error unit · s²) integrated over ``analysed_s`` seconds, on the paper's trial
    length :data:`ANALYSED_S`: × (ANALYSED_S / analysed_s)² (module docstring). ValueError for a
    window that is not > 0 s."""
    if not analysed_s > 0.0:
        raise ValueError(f"analysed_s must be > 0 s, got {analysed_s}")
    return float(itae) * (ANALYSED_S / float(analysed_s)) ** 2


OFF_TARGETS: dict[tuple[str, str], dict[str, float]] = {
    ("viscous", "pitch"): {
        "slope": VISCOUS[("pitch", "off")][0],
        "r2": VISCOUS[("pitch", "off")][2],
        "itae": ITAE[("viscous", "pitch", "off")],
    },
    ("viscous", "linear"): {
        "slope": VISCOUS[("linear", "off")][0],
        "r2": VISCOUS[("linear", "off")][2],
        "itae": ITAE[("viscous", "linear", "off")],
    },
    ("coulomb", "pitch"): {
        "rms": COULOMB_RMS[("pitch", "off")],
        "itae": ITAE[("coulomb", "pitch", "off")],
    },
    ("coulomb", "linear"): {
        "rms": COULOMB_RMS[("linear", "off")],
        "itae": ITAE[("coulomb", "linear", "off")],
    },
    ("friction", "linear"): {"sigma2": TABLE1["sigma2"]},
}
"""The control-off rows ``bam calibrate`` fits, per (field, axis)."""

TOLERANCES: dict[str, tuple[str, float]] = {
    "slope": ("relative", 0.10),
    "rms": ("relative", 0.10),
    "r2": ("absolute", 0.05),
    "itae": ("relative", 0.25),
    "sigma2": ("relative", 0.10),
}
"""How close a calibrated control-off number must land (the calibration's acceptance): slope and
RMS ±10 %, R² ±0.05, ITAE ±25 %; Table I's σ² (the friction trial, brakes off) ±10 %."""
