"""Passivity bound on the friction-compensation gain Kc (paper Sec. 2.3, eq. 6) — no ROS import.

With the true friction modelled as F_tot = F̂c sign(ṙ) + B̂ ṙ + w, w ~ N(0, σ²) (4), the compensator
(2) stays dissipative (5) while |F_c + w| ≥ F̂c − 2σ (95 % interval) exceeds Kc·|F̂| ≤ Kc·F̂c, giving

    Kc ≤ 1 − 2σ / F̂c                                   (6)

and the proportion of friction that is guaranteed to be cancelled, (F̂c − 2σ) / (F̂c + 2σ).
Table I's F̂c and σ² (:data:`bam_control.paper_tables.TABLE1`) give the bound 0.7042 (the
paper's 0.704) and the proportion 0.5433 (the paper's 0.54).
"""

from __future__ import annotations

import math

__all__ = [
    "CONFIDENCE_SIGMAS",
    "KC_BOUND_TOL",
    "cancelled_ratio",
    "confidence_half_width",
    "kc_bound",
]

CONFIDENCE_SIGMAS = 2.0
"""Half-width of the 95 % confidence interval of the friction, in σ. The paper takes 2σ (Sec. 2.3:
"limited by the 95 percent confidence interval then |F_c + w| ≥ F̂c − 2σ"), and its Fig. 2 draws
the "95 % confidence bounds" of the same fit; one value serves both, so the band a figure shows is
the band (6) is derived from (the normal quantile 1.96 differs by 2 %)."""


KC_BOUND_TOL = 5e-4
"""Kc may exceed the computed bound (6) by this much: the paper quotes the bound to 3 decimals
(0.704 for an exact 0.70416), so a rounded published value is within it (the controller's check
and the weakened-protection reports of controller and guard all use this)."""


def confidence_half_width(sigma2_n2: float) -> float:
    """2σ (N): half-width of the friction's 95 % confidence interval, F̂ ± 2σ (Fig. 2; (6)).

    ``sigma2_n2``: residual variance σ² (N²) of F_tot − F̂_tot (Table I)."""
    if not (math.isfinite(sigma2_n2) and sigma2_n2 >= 0.0):
        raise ValueError(f"sigma2 must be a finite residual variance >= 0 N², got {sigma2_n2}")
    return CONFIDENCE_SIGMAS * math.sqrt(sigma2_n2)


def _half_width(fc_hat_n: float, sigma2_n2: float) -> float:
    if not (math.isfinite(fc_hat_n) and fc_hat_n > 0.0):
        raise ValueError(
            f"fc_hat_n must be a finite Coulomb friction estimate > 0 N, got {fc_hat_n}"
        )
    return confidence_half_width(sigma2_n2)


def kc_bound(fc_hat_n: float, sigma2_n2: float) -> float:
    """Largest passive compensation gain, eq. (6): Kc_max = 1 − 2σ/F̂c (dimensionless).

    ``fc_hat_n``: Coulomb estimate F̂c (N); ``sigma2_n2``: residual variance σ² (N²) of
    F_tot − F̂_tot. The bound is ≤ 1; it is ≤ 0 (no passive gain exists) when 2σ ≥ F̂c."""
    return 1.0 - _half_width(fc_hat_n, sigma2_n2) / fc_hat_n


def cancelled_ratio(fc_hat_n: float, sigma2_n2: float) -> float:
    """Proportion of friction cancelled under the bound, Sec. 2.3 after (6):
    (F̂c − 2σ)/(F̂c + 2σ) (dimensionless; negative when 2σ > F̂c)."""
    band = _half_width(fc_hat_n, sigma2_n2)
    return (fc_hat_n - band) / (fc_hat_n + band)
