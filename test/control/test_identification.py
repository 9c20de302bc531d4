"""Identification of (1) (Sec. 2.2, Table I) from synthetic, quantized recordings."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from bam_control.identification import identify_friction
from bam_control.passivity import cancelled_ratio, kc_bound


@pytest.mark.parametrize("seed", [1, 2])
def test_recovers_known_parameters_within_3_sd(
    seed: int, synthetic_recording: Callable, friction_truth: dict[str, float]
) -> None:
    TRUE = friction_truth
    t, r, force = synthetic_recording(seed)
    fit = identify_friction(t, r, force, mass_kg=TRUE["mass_kg"])
    for key in ("fc", "b", "alpha"):
        est, sd = getattr(fit, key), getattr(fit, f"{key}_sd")
        assert 0.0 < sd < 0.5, f"{key}: implausible SD {sd}"
        assert abs(est - TRUE[key]) <= 3.0 * sd, f"{key}: {est} ± {sd} vs {TRUE[key]}"
    assert fit.sigma2 == pytest.approx(TRUE["sigma2"], rel=0.05)
    assert fit.kc_bound == pytest.approx(kc_bound(fit.fc, fit.sigma2))
    assert fit.cancelled_ratio == pytest.approx(cancelled_ratio(fit.fc, fit.sigma2))
    assert round(fit.kc_bound, 2) == 0.70
    assert fit.n_samples == t.size - 50  # 51-sample window: 25 dropped at each end


def test_inertia_must_be_subtracted(synthetic_recording: Callable) -> None:
    t, r, force = synthetic_recording(3)
    good = identify_friction(t, r, force, mass_kg=3.56)
    bad = identify_friction(t, r, force, mass_kg=0.0)
    assert bad.sigma2 > good.sigma2 * 1.5


def test_jittered_time_is_resampled(
    synthetic_recording: Callable, friction_truth: dict[str, float]
) -> None:
    TRUE = friction_truth
    t, r, force = synthetic_recording(4, duration_s=10.0)
    rng = np.random.default_rng(0)
    t = t + rng.uniform(-2e-4, 2e-4, t.size)  # 20 % jitter, still increasing
    fit = identify_friction(t, r, force, mass_kg=TRUE["mass_kg"])
    assert abs(fit.fc - TRUE["fc"]) < 0.5 and abs(fit.b - TRUE["b"]) < 0.5


def test_errors_are_clear(synthetic_recording: Callable) -> None:
    t, r, force = synthetic_recording(5, duration_s=1.0)
    with pytest.raises(ValueError, match="too few samples"):
        identify_friction(t[:60], r[:60], force[:60])
    t_bad = t.copy()
    t_bad[100] = t_bad[99]
    with pytest.raises(ValueError, match="strictly increasing"):
        identify_friction(t_bad, r, force)
    r_bad = r.copy()
    r_bad[10] = math.nan
    with pytest.raises(ValueError, match="r: non-finite value at sample 10"):
        identify_friction(t, r_bad, force)
    with pytest.raises(ValueError, match="differ in length"):
        identify_friction(t, r, force[:-1])
    with pytest.raises(ValueError, match="did not move"):
        identify_friction(t, np.zeros_like(r), force)
