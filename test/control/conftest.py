"""Fixtures of the bam_control tests: synthetic linear-axis friction recordings (seeded)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bam_control.friction import friction_model

TRUE = {"fc": 15.81, "b": 7.59, "alpha": 19.72, "sigma2": 5.47}
MASS_KG = 3.56
ENCODER_STEP_M = 2.7e-5  # 2000 counts per turn on an 8.5 mm pulley


def recording(
    seed: int, duration_s: float = 20.0, rate_hz: float = 1000.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, quantized r m, user force N): back-and-forth motion at mixed speeds, force from
    m r̈ + (1) + N(0, σ²)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    parts = [(0.15, 0.4, 0.3), (0.08, 1.1, 1.0), (0.04, 2.0, 2.0)]  # amplitude m, Hz, phase
    r = 0.6 + sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in parts)
    rd = sum(a * 2 * np.pi * f * np.cos(2 * np.pi * f * t + p) for a, f, p in parts)
    rdd = sum(-a * (2 * np.pi * f) ** 2 * np.sin(2 * np.pi * f * t + p) for a, f, p in parts)
    force = (
        MASS_KG * rdd
        + friction_model(rd, TRUE["fc"], TRUE["b"], TRUE["alpha"])
        + rng.normal(0.0, np.sqrt(TRUE["sigma2"]), t.size)
    )
    r_q = np.round(r / ENCODER_STEP_M) * ENCODER_STEP_M
    return t, r_q, force


Recording = Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]


@pytest.fixture
def synthetic_recording() -> Recording:
    """``recording(seed, duration_s=20.0, rate_hz=1000.0)`` -> (t, r, force)."""
    return recording


@pytest.fixture
def friction_truth() -> dict[str, float]:
    """The parameters the synthetic recordings were made with (Table I), plus ``mass_kg``."""
    return {**TRUE, "mass_kg": MASS_KG}
