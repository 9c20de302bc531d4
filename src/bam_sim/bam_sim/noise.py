"""Band-limited, seeded noise: first-order low-pass filtered white noise (Ornstein-Uhlenbeck).

Exact discretization at step Δt with cut-off f_c: ``a = exp(−2π f_c Δt)``,
``w ← a w + σ √(1 − a²) ξ``, ξ ~ N(0, 1). The stationary variance is σ² for every Δt, and the
process starts in its stationary distribution. Normals are drawn from a numpy Generator in blocks
(deterministic: the k-th sample always uses the k-th normal of the stream).
"""

from __future__ import annotations

import math

import numpy as np

from bam_control.kernel import law

__all__ = ["BLOCK", "BandLimitedNoise", "ou_coefficients", "ou_step"]

BLOCK = 4096
"""Normals drawn at once (``rng.standard_normal(BLOCK)``)."""


@law
def ou_coefficients(std: float, cutoff_hz: float, dt_s: float) -> tuple[float, float]:
    """(a, b) of the exact discretization at step ``dt_s`` (s): ``a = exp(−2π f_c Δt)``,
    ``b = σ √(1 − a²)`` (σ = ``std``, f_c = ``cutoff_hz`` Hz)."""
    a = math.exp(-2.0 * math.pi * cutoff_hz * dt_s)
    return a, std * math.sqrt(1.0 - a * a)


@law
def ou_step(a: float, b: float, w: float, xi: float) -> float:
    """One step ``w ← a w + b ξ`` of the process (ξ a standard normal)."""
    return a * w + b * xi


class BandLimitedNoise:
    """Scalar OU process with stationary std ``std`` and cut-off ``cutoff_hz`` (Hz)."""

    def __init__(self, std: float, cutoff_hz: float, rng: np.random.Generator) -> None:
        if not (std >= 0.0 and cutoff_hz > 0.0):
            raise ValueError("std must be >= 0 and cutoff_hz > 0")
        self.std = float(std)
        self.cutoff_hz = float(cutoff_hz)
        self._rng = rng
        self._buf: list[float] = []
        self._idx = 0
        self._dt = -1.0
        self._a = 0.0
        self._b = 0.0
        self.value = self.std * self.normal()

    def normal(self) -> float:
        """The stream's next standard normal (a new block of :data:`BLOCK` when one is used up)."""
        if self._idx >= len(self._buf):
            self._buf = self._rng.standard_normal(BLOCK).tolist()
            self._idx = 0
        x = self._buf[self._idx]
        self._idx += 1
        return x

    def coefficients(self, dt_s: float) -> tuple[float, float]:
        """:func:`ou_coefficients` at ``dt_s`` (s), cached for the last Δt."""
        if dt_s != self._dt:
            self._dt = dt_s
            self._a, self._b = ou_coefficients(self.std, self.cutoff_hz, dt_s)
        return self._a, self._b

    def advance(self, dt_s: float) -> float:
        """Advance by ``dt_s`` (s) and return the new value (:func:`ou_step`)."""
        a, b = self.coefficients(dt_s)
        self.value = ou_step(a, b, self.value, self.normal())
        return self.value
