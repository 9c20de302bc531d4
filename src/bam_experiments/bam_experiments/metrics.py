"""Validation metrics of the paper's §4 (no ROS import).

- :func:`damping_regression`: the viscous-field check of §4.2 / Fig. 4 — "by transforming the joint
  space information into Cartesian space a line can be fit ... an estimate of B_ve" (eq. 13).
- :func:`rms_error`: RMS force-tracking error of the non-linear Coulomb trials (eq. 14, Fig. 5).
- :func:`itae`: Integral of Time multiplied by Absolute Error (Table IV).
- :func:`free_motion_residual`: residual force at constant speeds, both directions (transparency).
- :func:`relative_drop`: (off − on)/off, e.g. the ITAE reductions quoted with Table IV.

Every function validates shapes and finiteness and raises :class:`ValueError` with the argument's
name. Vectors are (N, 3) in ``bam_base`` (m/s, N); "axis" data are (N,) already projected.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _finite(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.size and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains non-finite values (NaN or inf)")
    return arr


def project_on_axis(
    name: str, values: ArrayLike, axis_direction: ArrayLike | None = None
) -> FloatArray:
    """Samples of ``values`` along the tested axis, shape (N,).

    ``values`` is (N,) (already along the axis; ``axis_direction`` must then be None) or (N, 3)
    Cartesian vectors. ``axis_direction`` is one direction (3,) or one per sample (N, 3) — e.g.
    e_φ(q_k) for pitch trials — and is normalised; it is required for (N, 3) values.
    """
    v = _finite(name, values)
    if v.ndim == 1:
        if axis_direction is not None:
            raise ValueError(f"{name}: 1-D samples are already projected; omit axis_direction")
        return v
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N,) or (N, 3), got {v.shape}")
    if axis_direction is None:
        raise ValueError(f"{name}: (N, 3) samples need axis_direction ((3,) or (N, 3))")
    a = _finite("axis_direction", axis_direction)
    if a.shape == (3,):
        a = np.broadcast_to(a, v.shape)
    elif a.shape != v.shape:
        raise ValueError(f"axis_direction: expected shape (3,) or {v.shape}, got {a.shape}")
    norms = np.linalg.norm(a, axis=1)
    if np.any(norms < 1e-12):
        raise ValueError("axis_direction: contains zero-length directions")
    return np.einsum("ij,ij->i", v, a) / norms


@dataclass(frozen=True)
class DampingFit:
    """Least-squares line force_axis = estimate · velocity_axis + intercept.

    ``estimate`` (N·s/m) is the rendered damping B_ve, ``se`` its standard error (N·s/m; the
    paper's "33.94 ± 0.085 Ns/m"), ``r2`` the coefficient of determination, ``intercept`` (N) the
    force at zero velocity (friction offset), ``n`` the number of samples.
    """

    estimate: float
    se: float
    r2: float
    intercept: float
    n: int


def damping_regression(
    velocity: ArrayLike,
    force: ArrayLike,
    axis_direction: ArrayLike | None = None,
    force_convention: Literal["user", "ve"] = "user",
) -> DampingFit:
    """Estimate B_ve (N·s/m) from a viscous-field trial (eq. 13, §4.2, Fig. 4) by OLS.

    ``velocity`` is Cartesian ṗ (m/s) and ``force`` (N) either as (N, 3) ``bam_base`` vectors with
    ``axis_direction`` ((3,) or per sample (N, 3), e.g. e_φ(q_k) for the pitch trials), or as (N,)
    samples already projected on the tested axis (e.g. r φ̇ and τ_φ / r).

    Sign convention: the estimate is positive for a resisting field.
    ``force_convention="user"`` (default): ``force`` is the force the user applies to the grip
    (the ATI reading in base frame, A f_u); perfect rendering gives A f_u = −f_ve = +B_ve ṗ, so
    the slope of force against velocity is fitted. ``"ve"``: ``force`` is the force on the hand
    (f_ve convention), and the slope of −force against velocity is fitted.

    The standard error is the usual OLS slope SE (scipy.stats.linregress).
    """
    v = project_on_axis("velocity", velocity, axis_direction)
    f = project_on_axis("force", force, axis_direction)
    if v.shape != f.shape:
        raise ValueError(f"velocity and force: sample counts differ ({v.shape} vs {f.shape})")
    if force_convention == "ve":
        f = -f
    elif force_convention != "user":
        raise ValueError(f"force_convention: must be 'user' or 've', got {force_convention!r}")
    n = int(v.shape[0])
    if n < 3:
        raise ValueError(f"damping_regression needs at least 3 samples, got {n}")
    if np.ptp(v) <= 0.0:
        raise ValueError("velocity: all samples equal along the axis; the slope is undefined")
    from scipy.stats import linregress  # here: scipy.stats costs a second at a CLI's start

    res = linregress(v, f)
    return DampingFit(
        estimate=float(res.slope),
        se=float(res.stderr),
        r2=float(res.rvalue**2),
        intercept=float(res.intercept),
        n=n,
    )


def _pair(desired: ArrayLike, measured: ArrayLike) -> FloatArray:
    d = _finite("desired", desired)
    m = _finite("measured", measured)
    if d.shape != m.shape:
        raise ValueError(f"desired and measured: shapes differ ({d.shape} vs {m.shape})")
    if d.ndim not in (1, 2) or d.shape[0] == 0:
        raise ValueError(f"desired: expected shape (N,) or (N, k) with N >= 1, got {d.shape}")
    return d - m


def rms_error(desired: ArrayLike, measured: ArrayLike) -> float | FloatArray:
    """sqrt(mean((desired − measured)²)) over samples (axis 0), in the inputs' unit (N or N·m).

    (N,) inputs give a float; (N, k) give one RMS per column. §4.2 reports e.g. 3.93 N·m → 2.07 N·m
    on pitch between control off and on.
    """
    e = _pair(desired, measured)
    r = np.sqrt(np.mean(e * e, axis=0))
    return float(r) if e.ndim == 1 else r


def itae(
    t: ArrayLike, desired: ArrayLike, measured: ArrayLike, t0: float | None = None
) -> float | FloatArray:
    """ITAE = ∫ (t − t0) |desired − measured| dt (trapezoid rule), Table IV.

    ``t`` (s) strictly increasing, shape (N,); ``t0`` defaults to ``t[0]`` (the trial start).
    Units: error unit · s² (N·s² or N·m·s²). A constant error e over a duration T gives e·T²/2.
    (N,) errors give a float, (N, k) one value per column.
    """
    e = _pair(desired, measured)
    tt = _finite("t", t)
    if tt.ndim != 1 or tt.shape[0] != e.shape[0]:
        raise ValueError(f"t: expected shape ({e.shape[0]},), got {tt.shape}")
    if tt.shape[0] < 2:
        raise ValueError("itae needs at least 2 samples")
    if np.any(np.diff(tt) <= 0.0):
        raise ValueError("t: must be strictly increasing")
    start = float(tt[0]) if t0 is None else float(t0)
    if not np.isfinite(start) or start > tt[0]:
        raise ValueError(f"t0: must be finite and <= t[0], got {t0!r}")
    w = tt - start
    integrand = np.abs(e) * (w if e.ndim == 1 else w[:, None])
    from scipy.integrate import trapezoid

    value = trapezoid(integrand, tt, axis=0)
    return float(value) if e.ndim == 1 else value


@dataclass(frozen=True)
class FreeMotionResidual:
    """Mean |force| (N) per speed bin, separately for positive and negative velocity.

    Bin k holds samples with edges[k] ≤ |v| < edges[k+1] (m/s). ``positive``/``negative`` are the
    mean |force| (N) of samples moving in +/− direction (NaN where a bin is empty; ``count_*``
    says how many samples each mean used).
    """

    edges: FloatArray
    positive: FloatArray
    negative: FloatArray
    count_positive: NDArray[np.int64]
    count_negative: NDArray[np.int64]


def free_motion_residual(
    velocity: ArrayLike,
    force: ArrayLike,
    speed_bins: ArrayLike,
    axis_direction: ArrayLike | None = None,
) -> FreeMotionResidual:
    """Residual user force (N) needed to move freely at roughly constant speed, both directions.

    ``velocity`` (m/s) and ``force`` (N) are (N,) along the axis or (N, 3) with ``axis_direction``
    (as in :func:`damping_regression`). ``speed_bins`` are ≥ 2 strictly increasing, non-negative
    speed edges (m/s). A transparent device gives small values in every bin.
    """
    v = project_on_axis("velocity", velocity, axis_direction)
    f = project_on_axis("force", force, axis_direction)
    if v.shape != f.shape:
        raise ValueError(f"velocity and force: sample counts differ ({v.shape} vs {f.shape})")
    edges = _finite("speed_bins", speed_bins)
    if edges.ndim != 1 or edges.shape[0] < 2:
        raise ValueError(f"speed_bins: need at least 2 edges in a 1-D list, got {edges.shape}")
    if np.any(np.diff(edges) <= 0.0) or edges[0] < 0.0:
        raise ValueError("speed_bins: must be non-negative and strictly increasing")
    k = edges.shape[0] - 1
    speed = np.abs(v)
    idx = np.searchsorted(edges, speed, side="right") - 1
    inside = (idx >= 0) & (idx < k)
    out: dict[str, tuple[FloatArray, NDArray[np.int64]]] = {}
    for label, mask in (("pos", v > 0.0), ("neg", v < 0.0)):
        sel = inside & mask
        counts = np.bincount(idx[sel], minlength=k).astype(np.int64)
        sums = np.bincount(idx[sel], weights=np.abs(f[sel]), minlength=k)
        with np.errstate(invalid="ignore", divide="ignore"):
            means = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        out[label] = (means, counts)
    return FreeMotionResidual(
        edges=edges,
        positive=out["pos"][0],
        negative=out["neg"][0],
        count_positive=out["pos"][1],
        count_negative=out["neg"][1],
    )


def relative_drop(off: ArrayLike, on: ArrayLike) -> float | FloatArray:
    """(off − on) / off: the fraction by which a metric falls when the controller is switched on.

    E.g. Table IV, viscous pitch ITAE 2.16e3 → 456 gives 0.79. ``off`` must be non-zero.
    """
    a = _finite("off", off)
    b = _finite("on", on)
    if a.shape != b.shape:
        raise ValueError(f"off and on: shapes differ ({a.shape} vs {b.shape})")
    if np.any(a == 0.0):
        raise ValueError("off: must be non-zero")
    r = (a - b) / a
    return float(r) if r.ndim == 0 else r
