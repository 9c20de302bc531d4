"""Identification of the linear-axis friction model (paper Sec. 2.2, eq. 1; Table I) — no ROS.

Input: samples (t s, r m, force N) recorded while a user drives the linear joint back and forth,
``force`` being the user's force on the grip along +e_r (the F/T sensor's x). With the carriage a
point mass m (Sec. 2.3), m r̈ = F_user − F_f(ṙ) − m g sin φ, so the friction is

    F_f = F_user − m r̈ − m g sin φ          ("subtracting any inertial terms", Sec. 2.2)

and (1), F̂_f = F̂c (2/(1 + e^(−αṙ)) − 1) + B̂ ṙ, is fitted to (ṙ, F_f) by non-linear least squares
(``scipy.optimize.least_squares``). Standard deviations come from the Jacobian at the optimum,
cov = σ² (JᵀJ)⁻¹ with σ² = Σres²/(n − 3), the residual variance that Table I reports and that the
passivity bound (6) uses.

Differentiation: encoder positions are quantized, so ṙ and r̈ come from a Savitzky-Golay filter
(``scipy.signal.savgol_filter``, cubic, ``window_s`` = 0.051 s by default, i.e. 51 samples at
1 kHz): a local cubic least-squares fit whose derivatives are exact for motion up to third order
and whose noise gain on quantization steps is small for human motion (< 3 Hz). Half a window of
samples is dropped at each end, where the filter extrapolates. Samples must be strictly increasing
in time; a sampling jitter above 1 % of the median period is removed by linear interpolation onto
a uniform grid first.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from bam_control.friction import friction_model, gravity_compensation, sigmoid_coulomb
from bam_control.passivity import cancelled_ratio, kc_bound
from bam_msgs_py.device import device_description

__all__ = [
    "BreakawayFit",
    "FrictionFit",
    "differentiate",
    "identify_breakaway",
    "identify_friction",
]

MIN_FIT_SAMPLES = 20
"""Fewest samples left after trimming the ends (3 parameters; fewer says nothing)."""


@dataclass(frozen=True, slots=True)
class FrictionFit:
    """Estimates of (1) with their standard deviations (Table I), the residual variance σ², the
    passivity bound (6) and the cancelled proportion (Sec. 2.3)."""

    fc: float
    """F̂c (N)."""
    fc_sd: float
    b: float
    """B̂ (N·s/m)."""
    b_sd: float
    alpha: float
    """α (s/m)."""
    alpha_sd: float
    sigma2: float
    """Residual variance of F_f − F̂_f (N²)."""
    kc_bound: float
    """1 − 2σ/F̂c, eq. (6)."""
    cancelled_ratio: float
    """(F̂c − 2σ)/(F̂c + 2σ), Sec. 2.3."""
    n_samples: int
    """Samples used in the fit (after trimming the ends)."""

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def _as_1d(x: ArrayLike, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: not numeric") from None
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D series, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}: non-finite value at sample {int(bad[0])}")
    return arr


def differentiate(
    t_s: ArrayLike, r_m: ArrayLike, window_s: float = 0.051, polyorder: int = 3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Smoothed ṙ (m/s) and r̈ (m/s²) of sampled positions for the inertial term of Sec. 2.2.

    Savitzky-Golay (cubic by default) over ``window_s`` seconds, on a uniform grid. Returns
    (t, ṙ, r̈, half) where t is the (possibly resampled) time base and ``half`` the number of
    samples at each end the caller should drop."""
    t = _as_1d(t_s, "t")
    r = _as_1d(r_m, "r")
    if t.shape != r.shape:
        raise ValueError(f"t and r differ in length ({t.size} vs {r.size})")
    steps = np.diff(t)
    if steps.size == 0 or np.any(steps <= 0.0):
        k = int(np.flatnonzero(steps <= 0.0)[0]) + 1 if steps.size else 0
        raise ValueError(f"t: time must be strictly increasing (sample {k})")
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 0.01 * dt:
        n = math.floor((t[-1] - t[0]) / dt) + 1
        grid = t[0] + dt * np.arange(n)
        r = np.interp(grid, t, r)
        t = grid
    window = max(round(window_s / dt), polyorder + 2)
    if window % 2 == 0:
        window += 1  # savgol_filter needs an odd window
    need = window - 1 + MIN_FIT_SAMPLES
    if t.size < need:
        raise ValueError(
            f"too few samples: {t.size} (need at least {need} for a {window}-sample "
            "differentiation window)"
        )
    rd = savgol_filter(r, window, polyorder, deriv=1, delta=dt)
    rdd = savgol_filter(r, window, polyorder, deriv=2, delta=dt)
    return t, rd, rdd, window // 2


def _device_mass(mass_kg: float | None) -> float:
    """``mass_kg`` (kg), or the device description's effective linear mass m when None."""
    return device_description().linear_mass_kg if mass_kg is None else mass_kg


def _trial(
    t_s: ArrayLike, r_m: ArrayLike, force_n: ArrayLike, window_s: float, **scalars: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, slice]:
    """The checked samples of a friction trial, differentiated: (grid, ṙ, r̈, force on the grid,
    the slice without the filter's ends). ``scalars`` must be finite; ``mass_kg`` ≥ 0 and
    ``window_s`` > 0. Raises ValueError naming the culprit."""
    t = _as_1d(t_s, "t")
    force = _as_1d(force_n, "force")
    r = _as_1d(r_m, "r")
    if not (t.size == r.size == force.size):
        raise ValueError(f"t, r and force differ in length ({t.size}, {r.size}, {force.size})")
    for name, value in (*scalars.items(), ("window_s", window_s)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    if scalars.get("mass_kg", 0.0) < 0.0 or window_s <= 0.0:
        raise ValueError("mass_kg must be >= 0 and window_s > 0")
    grid, rd, rdd, half = differentiate(t, r, window_s)
    if grid.shape != t.shape or not np.array_equal(grid, t):
        force = np.interp(grid, t, force)
    return grid, rd, rdd, force, slice(half, grid.size - half)


def identify_friction(
    t_s: ArrayLike,
    r_m: ArrayLike,
    force_n: ArrayLike,
    mass_kg: float | None = None,
    phi_rad: float = 0.0,
    gravity_mps2: float = 9.81,
    window_s: float = 0.051,
) -> FrictionFit:
    """Fit (1) to linear-axis samples by non-linear least squares (Sec. 2.2, Table I).

    ``t_s`` time (s), ``r_m`` position (m), ``force_n`` user force along +e_r (N), ``mass_kg`` the
    effective mass m whose inertial term m r̈ is subtracted (None: the device description's
    ``linear_mass_kg``, :mod:`bam_msgs_py.device`), ``phi_rad`` the (constant) pitch during
    the trial (gravity term m g sin φ of (8) is subtracted). Raises ValueError for too few samples,
    non-monotonic time, mismatched lengths or non-finite data."""
    mass_kg = _device_mass(mass_kg)
    _grid, rd, rdd, force, sl = _trial(
        t_s, r_m, force_n, window_s, mass_kg=mass_kg, phi_rad=phi_rad, gravity_mps2=gravity_mps2
    )
    v = rd[sl]
    f_fric = force[sl] - mass_kg * rdd[sl] - gravity_compensation(phi_rad, mass_kg, gravity_mps2)
    n = v.size

    # Start: α from the velocity scale, then (F̂c, B̂) by linear least squares for that α.
    vscale = float(np.percentile(np.abs(v), 90))
    if not vscale > 0.0:
        raise ValueError("the axis did not move: cannot identify friction")
    alpha0 = 4.0 / vscale
    basis = np.column_stack([sigmoid_coulomb(v, 1.0, alpha0), v])
    (fc0, b0), *_ = np.linalg.lstsq(basis, f_fric, rcond=None)
    x0 = np.array([max(float(fc0), 1e-3), float(b0), alpha0])

    def residual(x: np.ndarray) -> np.ndarray:
        return friction_model(v, x[0], x[1], x[2]) - f_fric

    def jac(x: np.ndarray) -> np.ndarray:
        th = sigmoid_coulomb(v, 1.0, x[2])  # ∂F̂_f/∂F̂c of (1)
        return np.column_stack([th, v, x[0] * 0.5 * v * (1.0 - th * th)])

    sol = least_squares(residual, x0, jac=jac, bounds=([0.0, -np.inf, 1e-6], np.inf), x_scale="jac")
    fc, b, alpha = (float(x) for x in sol.x)
    res = sol.fun
    sigma2 = float(res @ res) / (n - 3)
    jm = jac(sol.x)
    jtj = jm.T @ jm
    if not np.all(np.isfinite(jtj)) or np.linalg.cond(jtj) > 1e12:
        raise ValueError(
            "the data do not determine F̂c, B̂ and α (move the axis at several speeds "
            "in both directions)"
        )
    cov = sigma2 * np.linalg.inv(jtj)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    if fc <= 0.0:
        raise ValueError("fitted Coulomb friction is 0 N: no passivity bound exists")
    return FrictionFit(
        fc=fc,
        fc_sd=float(sd[0]),
        b=b,
        b_sd=float(sd[1]),
        alpha=alpha,
        alpha_sd=float(sd[2]),
        sigma2=sigma2,
        kc_bound=kc_bound(fc, sigma2),
        cancelled_ratio=cancelled_ratio(fc, sigma2),
        n_samples=int(n),
    )


@dataclass(frozen=True, slots=True)
class BreakawayFit:
    """Breakaway force of the linear joint at rest (beyond the paper's Table I, which has none:
    model (1) is 0 at ṙ = 0)."""

    fs: float
    """F̂s: median over the reversals of the largest push in the direction of departure (N)."""
    fs_sd: float
    """σ_s: the spread of that push from reversal to reversal (N, sample SD)."""
    gain_bound: float
    """1 − 2σ_s/F̂s, never below 0: the largest static-assist gain that stays below the
    breakaway force with 95 % confidence ((6) read for F_s)."""
    n_reversals: int


def identify_breakaway(
    t_s: ArrayLike,
    r_m: ArrayLike,
    force_n: ArrayLike,
    phi_rad: float = 0.0,
    mass_kg: float | None = None,
    gravity_mps2: float = 9.81,
    rest_speed_mps: float = 0.005,
    min_rest_s: float = 0.02,
    window_s: float = 0.051,
) -> BreakawayFit:
    """The force it takes to set the resting carriage moving, from the same trial as (1).

    Input as :func:`identify_friction` (friction trial, brakes off, no control). A reversal is
    a stretch of at least ``min_rest_s`` (s) with |ṙ| < ``rest_speed_mps`` (m/s, ṙ from
    :func:`differentiate`) that ends with motion; its breakaway force is the largest user force
    along the direction of that motion within the stretch, less the gravity hold m g sin φ of
    (8) (at rest r̈ ≈ 0). Returns their median and spread. Raises ValueError for bad input or
    fewer than 3 reversals."""
    if not (rest_speed_mps > 0.0 and min_rest_s > 0.0):
        raise ValueError("rest_speed_mps and min_rest_s must be > 0")
    mass_kg = _device_mass(mass_kg)
    grid, rd, _rdd, force, sl = _trial(
        t_s,
        r_m,
        force_n,
        window_s,
        mass_kg=mass_kg,
        phi_rad=phi_rad,
        gravity_mps2=gravity_mps2,
        rest_speed_mps=rest_speed_mps,
        min_rest_s=min_rest_s,
    )
    v = rd[sl]
    push = force[sl] - gravity_compensation(phi_rad, mass_kg, gravity_mps2)
    dt = float(np.median(np.diff(grid)))
    rest = np.abs(v) < rest_speed_mps
    edges = np.diff(rest.astype(np.int8))
    starts = np.flatnonzero(edges == 1) + 1
    ends = np.flatnonzero(edges == -1) + 1
    peaks = []
    for start in starts:
        later = ends[ends > start]
        if later.size == 0:
            break
        end = int(later[0])
        if (end - start) * dt < min_rest_s - 1e-12:
            continue
        direction = 1.0 if v[end] > 0.0 else -1.0
        peaks.append(float(np.max(direction * push[start:end])))
    if len(peaks) < 3:
        raise ValueError(
            f"found {len(peaks)} reversals at rest (need 3): drive the axis back and forth"
        )
    arr = np.asarray(peaks)
    fs = float(np.median(arr))
    sd = float(np.std(arr, ddof=1))
    bound = 1.0 - 2.0 * sd / fs if fs > 0.0 else 0.0
    return BreakawayFit(
        fs=fs, fs_sd=sd, gain_bound=bound if bound > 0.0 else 0.0, n_reversals=len(peaks)
    )
