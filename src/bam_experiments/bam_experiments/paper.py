"""The paper's numbers (Tables I, II, IV and section 4.2) and the trial length they imply.

"Interaction Control for a Brake Actuated Manipulator": every value here is quoted from it, so
``bam reproduce`` (the report beside the paper), ``bam calibrate`` (the control-off rows it fits)
and ``bam sweep`` read one copy.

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

TABLE1 = {
    "fc": 15.81,
    "fc_sd": 0.05,
    "b": 7.59,
    "b_sd": 0.04,
    "alpha": 19.72,
    "alpha_sd": 0.20,
    "sigma2": 5.47,
    "kc_bound": 0.704,
    "cancelled_ratio": 0.54,
}
"""Table I (friction without compensation) and the bound (6) with its cancelled ratio."""

TABLE2 = {
    "fc": 5.75,
    "fc_sd": 0.06,
    "b": 0.0013,
    "b_sd": 0.10,
    "alpha": 13.83,
    "alpha_sd": 0.29,
}
"""Table II (friction with compensation at Kc = 0.704)."""

VISCOUS = {
    ("pitch", "off"): (33.94, 0.085, 0.92),
    ("pitch", "on"): (45.69, 0.56, 0.98),
    ("linear", "off"): (49.33, 0.24, 0.83),
    ("linear", "on"): (44.77, 0.081, 0.98),
}
"""Section 4.2, Fig. 4: viscous 44 N·s/m, (slope N·s/m, its SE, R²) per (axis, control)."""

COULOMB_RMS = {
    ("pitch", "off"): 3.93,
    ("pitch", "on"): 2.07,
    ("linear", "off"): 8.15,
    ("linear", "on"): 3.94,
}
"""Section 4.2, Fig. 5: RMS force error of the non-linear Coulomb trials (N·m pitch, N linear)."""

ITAE = {
    ("viscous", "pitch", "on"): 456,
    ("viscous", "pitch", "off"): 2160,
    ("coulomb", "pitch", "on"): 620,
    ("coulomb", "pitch", "off"): 1900,
    ("viscous", "linear", "on"): 436,
    ("viscous", "linear", "off"): 2630,
    ("coulomb", "linear", "on"): 1180,
    ("coulomb", "linear", "off"): 3940,
}
"""Table IV: ITAE (N·m·s² pitch, N·s² linear) per (field, axis, control)."""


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
