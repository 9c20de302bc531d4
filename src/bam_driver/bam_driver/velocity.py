"""Alternative joint-velocity estimators for quantized encoders (no ROS import).

Same interface as :class:`VelocityEstimator` (the driver's least-squares
slope, kind ``"ls"``): ``update(position) -> velocity`` (both (n,) arrays, rad or m and rad/s or
m/s) once per period, ``reset()``. They are selectable in the batch tools (``bam zwidth
--estimator``); the driver itself still uses its least-squares estimator.

* ``"deadband"`` (paper Sec. 5: "a dead band around the encoder resolution ... similar to [22]"):
  the least-squares slope over ``window`` samples, set to 0 on a joint while its magnitude is below
  ``deadband_counts`` encoder counts per window, |v| < k·q / ((window − 1)·dt). Below that speed
  the slope is mostly quantization noise; the dead band removes it at the cost of a small step
  (k·q/((N−1)dt)) when the estimate leaves the band.
* ``"foaw"``: first-order adaptive windowing (Janabi-Sharifi, Hayward & Chen, IEEE TCST 2000,
  end-fit variant). For window lengths n = 1, 2, ..., the line through the newest sample y_k and
  y_{k−n} is accepted while every sample in between lies within ±d of it (d = ``fit_counts``
  encoder counts); the velocity is the slope of the longest accepted line (n ≤ ``window_max``).
  Fast motion → short window (little delay); slow motion → long window (little quantization
  noise). Per-joint, vectorised over the window (about 20 µs per update for 30 samples).

Resolutions are the encoder counts in joint units (rad, rad, m), e.g. from
:func:`encoder_resolution`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.kernel import law

__all__ = [
    "ESTIMATORS",
    "DeadbandEstimator",
    "FoawEstimator",
    "VelocityEstimator",
    "VelocityEstimatorLike",
    "encoder_resolution",
    "ls_slope3",
    "ls_velocity_update",
    "make_velocity_estimator",
]

FloatArray = NDArray[np.float64]
Floats = FloatArray | list[float]
"""A law's buffer: the batch kernel's array, or the interpreted path's list of the same floats."""

ESTIMATORS: tuple[str, ...] = ("ls", "deadband", "foaw")
"""Known estimator kinds: the driver's least squares, least squares with a dead band, FOAW."""


class VelocityEstimatorLike(Protocol):
    """What the loops need from a velocity estimator."""

    def update(self, position: ArrayLike) -> FloatArray: ...

    def reset(self) -> None: ...


def encoder_resolution(plant_params: Any) -> tuple[float, float, float]:
    """Encoder count size (rad, rad, m) of a ``bam_sim.params.PlantParams``."""
    s = plant_params.sensors
    q = 2.0 * math.pi / s.encoder_counts_per_rev
    return (q, q, float(s.encoder_linear_resolution_m))


@law
def ls_slope3(
    weights: Floats, w_off: int, buf: Floats, start: int, k: int
) -> tuple[float, float, float]:
    """The least-squares slopes Σ_j w_j y_(start+j) of three joints over k samples: ``weights``
    from ``w_off``, the samples ``buf`` (flat, three per row) from row ``start``.

    The sum is ordered as the matrix-vector product (gemv) the estimator used to call, an
    accumulator per joint over pairs of products, 4 samples a step, then one sample at a time,
    added to 0.0 at the end: the very floats of ``weights @ rows`` (rad/s, rad/s, m/s)."""
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    j = 0
    k4 = k - k % 4
    while j < k4:
        a = 3 * (start + j)
        x0 = weights[w_off + j]
        x1 = weights[w_off + j + 1]
        x2 = weights[w_off + j + 2]
        x3 = weights[w_off + j + 3]
        t0 += buf[a] * x0 + buf[a + 3] * x1
        t1 += buf[a + 1] * x0 + buf[a + 4] * x1
        t2 += buf[a + 2] * x0 + buf[a + 5] * x1
        t0 += buf[a + 6] * x2 + buf[a + 9] * x3
        t1 += buf[a + 7] * x2 + buf[a + 10] * x3
        t2 += buf[a + 8] * x2 + buf[a + 11] * x3
        j += 4
    while j < k:
        a = 3 * (start + j)
        x = weights[w_off + j]
        t0 += buf[a] * x
        t1 += buf[a + 1] * x
        t2 += buf[a + 2] * x
        j += 1
    return 0.0 + t0, 0.0 + t1, 0.0 + t2


@law(inline=True)
def ls_velocity_update(
    weights: Floats,
    buf: Floats,
    window: int,
    i: int,
    count: int,
    p0: float,
    p1: float,
    p2: float,
) -> tuple[int, int, float, float, float]:
    """One sample (p0, p1, p2) (rad, rad, m) into the estimator's doubled ring ``buf`` (flat,
    2·window rows of 3) at row i: (next i, sample count, velocity (rad/s, rad/s, m/s)). The
    slope weights of k samples are ``weights[k·window : k·window + k]`` (:func:`ls_slope3`);
    until the window is full the k samples seen so far are used (0 for the first)."""
    w = window
    a = 3 * i
    b = 3 * (i + w)
    buf[a] = p0
    buf[a + 1] = p1
    buf[a + 2] = p2
    buf[b] = p0
    buf[b + 1] = p1
    buf[b + 2] = p2
    i = (i + 1) % w
    if count < w:
        count += 1
        if count < 2:
            return i, count, 0.0, 0.0, 0.0
        # the k samples seen so far are rows i-k .. i-1 (in the doubled ring at +w)
        v0, v1, v2 = ls_slope3(weights, count * w, buf, i + w - count, count)
        return i, count, v0, v1, v2
    v0, v1, v2 = ls_slope3(weights, w * w, buf, i, w)
    return i, count, v0, v1, v2


class VelocityEstimator:
    """Joint velocity from quantized encoder positions: least-squares slope over a sliding window.

    The estimate is the slope of the straight line fitted (OLS) to the last ``window`` samples
    spaced ``dt_s``: exact for constant velocity, and for smooth motion it equals the velocity at
    the window's centre, i.e. a pure delay of (window − 1)/2 · dt (7 ms for 15 samples at 1 kHz).
    As a filter it is an FIR low-pass with its first zero at rate/window (≈ 67 Hz for 15 at
    1 kHz; −3 dB near 0.44·rate/window ≈ 30 Hz). Quantization noise (uniform, step q) gives a
    velocity std of q/√12 · √(12 / (N (N² − 1))) / dt: for q = 9.59e-5 rad and N = 15 about
    1.7e-3 rad/s (1.3 mm/s at r = 0.76 m, 0.06 N of 44 N·s/m), for q = 5 µm about 9e-5 m/s.
    Until the window is full the slope of the samples seen so far is used (0 for the first).
    Deterministic: a fixed-weight dot product, no recursion, so no round-off drift.
    """

    def __init__(self, window: int, dt_s: float, n: int = 3) -> None:
        if window < 2:
            raise ValueError("window must be >= 2")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError("dt_s must be finite and > 0")
        self.window = self._w = int(window)
        self.dt_s = float(dt_s)
        self.n = n
        w = self.window
        self.weights = np.zeros((w + 1) * w)
        """The slope weights of k = 0..window samples, flat: k's at ``[k·window, k·window + k)``
        (:func:`ls_velocity_update`)."""
        for k in range(w + 1):
            self.weights[k * w : k * w + k] = self._slope_weights(k)[:k]
        self.buf = np.zeros(2 * w * n)
        """The doubled ring of samples, flat (2·window rows of n): the batch kernel steps it in
        place (then :meth:`load_ring`)."""
        self._buf = self.buf.reshape(2 * w, n)
        # The same numbers as lists for update3's interpreted law: indexing a list is four times
        # faster than an array's scalars (the driver's 1 kHz loop), and the floats are the same.
        self._weights_l: list[float] = self.weights.tolist()
        self._ring: list[float] = self.buf.tolist()
        self.i = 0
        """The ring's next row."""
        self.count = 0
        """Samples seen (up to the window)."""

    def _slope_weights(self, k: int) -> FloatArray:
        if k < 2:
            return np.zeros(max(k, 1))
        idx = np.arange(k, dtype=float)
        c = idx - idx.mean()
        return c / (c @ c) / self.dt_s

    @property
    def delay_s(self) -> float:
        """Group delay of the full-window estimate (s)."""
        return 0.5 * (self.window - 1) * self.dt_s

    def reset(self) -> None:
        """Forget the history."""
        self.buf[:] = 0.0
        self._ring = self.buf.tolist()
        self.i = 0
        self.count = 0

    def load_ring(self) -> None:
        """Take up :attr:`buf` as the batch kernel left it (the interpreted path's copy)."""
        self._ring = self.buf.tolist()

    def update3(self, p0: float, p1: float, p2: float) -> tuple[float, float, float]:
        """Add one sample of three joints (floats) and return the velocity estimate, three floats
        (:func:`ls_velocity_update`)."""
        i0, w, ring = self.i, self._w, self._ring
        self.i, self.count, v0, v1, v2 = ls_velocity_update(
            self._weights_l, ring, w, i0, self.count, p0, p1, p2
        )
        a, b = 3 * i0, 3 * (i0 + w)  # the two rows the law wrote, into the kernel's array too
        self.buf[a : a + 3] = ring[a : a + 3]
        self.buf[b : b + 3] = ring[b : b + 3]
        return v0, v1, v2

    def update(self, position: ArrayLike) -> FloatArray:
        """Add one sample (n,) and return the velocity estimate (n,)."""
        if self.n == 3:
            p0, p1, p2 = (float(x) for x in np.asarray(position, dtype=float).reshape(3))
            return np.array(self.update3(p0, p1, p2))
        w = self._w
        i = self.i
        self._buf[i] = self._buf[i + w] = position
        self.i = i = (i + 1) % w
        if self.count < w:
            self.count += 1
        k = self.count
        if k < 2:
            return np.zeros(self.n)
        return np.dot(self.weights[k * w : k * w + k], self._buf[i + w - k : i + w])


def _check(dt_s: float, resolution: Sequence[float]) -> tuple[float, list[float]]:
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
    res = [float(x) for x in resolution]
    if not res or not all(math.isfinite(x) and x > 0.0 for x in res):
        raise ValueError(f"resolution: every value must be finite and > 0, got {resolution!r}")
    return float(dt_s), res


class DeadbandEstimator:
    """Least-squares slope (the driver's estimator) with a dead band of ``deadband_counts``
    encoder counts per window around zero velocity (module docstring)."""

    def __init__(
        self, window: int, dt_s: float, resolution: Sequence[float], deadband_counts: float = 1.0
    ) -> None:
        dt_s, res = _check(dt_s, resolution)
        if not (math.isfinite(deadband_counts) and deadband_counts >= 0.0):
            raise ValueError(f"deadband_counts must be >= 0, got {deadband_counts!r}")
        self._ls = VelocityEstimator(window, dt_s, n=len(res))
        self.deadband = [deadband_counts * q / ((window - 1) * dt_s) for q in res]
        """Dead band per joint (rad/s, rad/s, m/s)."""

    def reset(self) -> None:
        self._ls.reset()

    def update(self, position: ArrayLike) -> FloatArray:
        v = self._ls.update(position)
        out = [x if abs(x) >= db else 0.0 for x, db in zip(v.tolist(), self.deadband, strict=True)]
        return np.array(out)


class FoawEstimator:
    """First-order adaptive windowing, end-fit (module docstring)."""

    def __init__(
        self, window_max: int, dt_s: float, resolution: Sequence[float], fit_counts: float = 1.0
    ) -> None:
        dt_s, res = _check(dt_s, resolution)
        if not (isinstance(window_max, int) and 2 <= window_max <= 500):
            raise ValueError(f"window_max must be an integer in [2, 500], got {window_max!r}")
        if not (math.isfinite(fit_counts) and fit_counts > 0.0):
            raise ValueError(f"fit_counts must be > 0, got {fit_counts!r}")
        self.window_max = window_max
        self.dt_s = dt_s
        self.n = len(res)
        self._d = np.array(res) * fit_counts
        m = window_max + 1
        j = np.arange(m, dtype=float)
        nn = np.arange(m, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(nn[:, None] > 0, j[None, :] / nn[:, None], 0.0)
        mask = (j[None, :] >= 1) & (j[None, :] < nn[:, None])
        self._ratio = np.where(mask, ratio, 0.0)[:, :, None]  # (n_win, j, 1)
        self._mask = mask[:, :, None]
        self._buf = np.zeros((2 * m, self.n))
        self._m = m
        self._i = 0
        self._count = 0
        self._ns = np.arange(m, dtype=float)
        self.last_window = np.zeros(self.n, dtype=int)
        """Window length n chosen per joint at the last update (samples)."""

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._i = 0
        self._count = 0

    def update(self, position: ArrayLike) -> FloatArray:
        m = self._m
        i = self._i
        self._buf[i] = self._buf[i + m] = position
        self._i = (i + 1) % m
        self._count = min(self._count + 1, m)
        c = self._count
        if c < 2:
            return np.zeros(self.n)
        # newest first: y[0] = y_k, y[j] = y_{k-j}
        hist = self._buf[i + m - c + 1 : i + m + 1][::-1]
        d = hist[0] - hist  # d[j] = y_k − y_{k−j}, (c, n)
        ratio = self._ratio[:c, :c]
        mask = self._mask[:c, :c]
        dev = np.abs(ratio * d[:, None, :] - d[None, :, :])  # (n_win, j, joint)
        bad = np.any(mask & (dev > self._d), axis=1)  # (n_win, joint)
        ok = np.logical_and.accumulate(~bad[1:], axis=0)  # windows 1..c-1
        nsel = ok.sum(axis=0)  # ≥ 1 (window 1 has no interior points)
        self.last_window = nsel
        idx = np.arange(self.n)
        return d[nsel, idx] / (nsel * self.dt_s)


def make_velocity_estimator(
    kind: str,
    dt_s: float,
    resolution: Sequence[float],
    window: int = 15,
    deadband_counts: float = 1.0,
    foaw_window_max: int = 30,
    foaw_fit_counts: float = 1.0,
) -> VelocityEstimatorLike:
    """An estimator of ``kind`` (:data:`ESTIMATORS`); ``window`` is the least-squares window of
    "ls" and "deadband" (the driver's ``velocity_window``)."""
    if kind == "ls":
        return VelocityEstimator(window, dt_s, n=len(resolution))
    if kind == "deadband":
        return DeadbandEstimator(window, dt_s, resolution, deadband_counts)
    if kind == "foaw":
        return FoawEstimator(foaw_window_max, dt_s, resolution, foaw_fit_counts)
    raise ValueError(f"unknown velocity estimator {kind!r}; known: {', '.join(ESTIMATORS)}")
