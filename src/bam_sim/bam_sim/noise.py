"""Band-limited, seeded noise: first-order low-pass filtered white noise (Ornstein-Uhlenbeck).

Exact discretization at step Δt with cut-off f_c: ``a = exp(−2π f_c Δt)``,
``w ← a w + σ √(1 − a²) ξ``, ξ ~ N(0, 1). The stationary variance is σ² for every Δt, and the
process starts in its stationary distribution. Normals are drawn from a numpy Generator in blocks
(deterministic: the k-th sample always uses the k-th normal of the stream).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BandLimitedNoise"]

_BLOCK = 4096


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
        self.value = self.std * self._normal()

    def _normal(self) -> float:
        if self._idx >= len(self._buf):
            self._buf = self._rng.standard_normal(_BLOCK).tolist()
            self._idx = 0
        x = self._buf[self._idx]
        self._idx += 1
        return x

    def advance(self, dt_s: float) -> float:
        """Advance by ``dt_s`` (s) and return the new value."""
        if dt_s != self._dt:
            self._dt = dt_s
            self._a = math.exp(-2.0 * math.pi * self.cutoff_hz * dt_s)
            self._b = self.std * math.sqrt(1.0 - self._a * self._a)
        if self._idx >= len(self._buf):
            self._buf = self._rng.standard_normal(_BLOCK).tolist()
            self._idx = 0
        self.value = self._a * self.value + self._b * self._buf[self._idx]
        self._idx += 1
        return self.value
