"""The §4 / §2.2 trial metrics on plain arrays — one definition for the batch simulator and bags.

Both :mod:`bam_experiments.protocols` (batch trials) and :mod:`bam_experiments.bag_analysis`
(recorded sessions) compute their metrics here, so a bag of a simulated trial gives the batch
simulator's numbers. No ROS import.

Inputs, one row per control period: ``t`` (s, strictly increasing; the trial starts at t = 0, so
the window kept is t ≥ ``settle``: :class:`AnalysisWindow`), ``q`` the measured joint state
(θ, φ, r) and ``qd`` its velocity estimate, ``f_u`` the tared F/T reading (N,
``bam_ft_sensor``), ``f_ve`` the VE force (N, ``bam_base``). ``axis`` is the tested axis
("pitch", "linear"; "yaw" too for bags).

Definitions (protocols.py's module docstring):

* damping regression of A f_u on ṗ = J q̇, both projected on the axis direction at each sample;
* force error e = (−f_ve − A f_u) · axis: RMS and ITAE with t0 = start of the kept window, also in
  joint units (× lever arm: r for pitch, r cos φ for yaw, 1 for linear: N·m about a revolute
  joint, N along r — the paper's units, in which every table reports them), and the ITAE on the
  paper's trial length (:func:`bam_experiments.paper.itae_on_paper_length`);
* free-motion residual: mean |f_u,x| per speed bin on the Savitzky-Golay velocity of r.

The session's passivity audit (§2.3, (3)-(6)) and the motor's work on the same arrays:
:mod:`bam_experiments.passivity_audit`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.friction import friction_model
from bam_control.kinematics import attitude_times, jacobian_times, lever_arms
from bam_experiments.metrics import damping_regression, free_motion_residual, itae, rms_error
from bam_experiments.paper import itae_on_paper_length

__all__ = [
    "AXES",
    "AnalysisWindow",
    "autocorr_inflation",
    "axis_directions",
    "base_velocity",
    "field_metrics",
    "friction_metrics",
    "lever_arm",
    "sensor_to_base",
]

FloatArray = NDArray[np.float64]
AXES = ("yaw", "pitch", "linear")
JOINT_INDEX = {"yaw": 0, "pitch": 1, "linear": 2}
JOINT_UNIT = {"yaw": "N·m", "pitch": "N·m", "linear": "N"}
"""The unit of a force error about / along each joint (the paper's: N·m pitch, N linear)."""


@dataclass(frozen=True)
class AnalysisWindow:
    """The analysed window of a trial or of a recorded segment: one definition for every tool
    (``bam demo``, ``bam analyze``, ``bam reproduce``, ``bam experiment``, ``bam calibrate``,
    ``bam sweep``).

    Time t runs from the start of the trial or segment: t = 0 one period before its first
    sample (a batch trial's first sample is t = dt; a recorded segment starts where its
    controller mode took effect, :func:`bam_experiments.segmentation.segment_session`). The first
    ``settle_s`` seconds are dropped (the operator catches the dot, the integrators settle) and
    the window runs to the end of the trial or segment, however long: its length
    :meth:`length_s` is what :func:`bam_experiments.paper.itae_on_paper_length` scales the ITAE
    from."""

    settle_s: float

    SLACK_S = 1e-9
    """Stamps (ns) and k·dt (s) may differ in the last bit: a sample 1 ns early is kept."""

    def mask(self, t: FloatArray) -> NDArray[np.bool_]:
        """Which samples of ``t`` (s since the start) are analysed."""
        return np.asarray(t, dtype=float) >= self.settle_s - self.SLACK_S

    @staticmethod
    def length_s(t_kept: FloatArray) -> float:
        """The window's length T (s): from its first sample to its last, the span the ITAE
        integrates over."""
        return float(t_kept[-1] - t_kept[0]) if len(t_kept) else 0.0


def _check_axis(axis: str) -> None:
    if axis not in AXES:
        raise ValueError(f"axis must be one of {', '.join(AXES)}, got {axis!r}")


_UNIT_IN_SENSOR = {"yaw": (0.0, 1.0, 0.0), "pitch": (0.0, 0.0, 1.0), "linear": (1.0, 0.0, 0.0)}
"""The joint directions e_θ, e_φ, e_r in the sensor frame (the columns of A)."""


def axis_directions(q: FloatArray, axis: str) -> FloatArray:
    """Unit direction of the tested axis at each sample (N, 3): e_θ, e_φ or e_r (bam_base)."""
    _check_axis(axis)
    return np.stack(attitude_times(q[:, 0], q[:, 1], *_UNIT_IN_SENSOR[axis]), axis=1)


def lever_arm(q: FloatArray, axis: str) -> FloatArray:
    """|J e_i|: m per rad (r cos φ yaw, r pitch) or 1 (linear), per sample."""
    _check_axis(axis)
    return np.asarray(lever_arms(q[:, 1], q[:, 2])[JOINT_INDEX[axis]], dtype=float).copy()


def sensor_to_base(q: FloatArray, f_u: FloatArray) -> FloatArray:
    """A(q) f_u per sample (N, 3): the F/T reading in ``bam_base`` (A = [e_r | e_θ | e_φ])."""
    return np.stack(attitude_times(q[:, 0], q[:, 1], f_u[:, 0], f_u[:, 1], f_u[:, 2]), axis=1)


def base_velocity(q: FloatArray, qd: FloatArray) -> FloatArray:
    """ṗ = J(q) q̇ per sample (N, 3), m/s in ``bam_base``."""
    return np.stack(jacobian_times(q[:, 0], q[:, 1], q[:, 2], qd[:, 0], qd[:, 1], qd[:, 2]), axis=1)


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.einsum("ij,ij->i", a, b)


def field_metrics(
    t: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    f_u: FloatArray,
    f_ve: FloatArray,
    axis: str,
    settle: float,
    free: NDArray[np.bool_] | None = None,
    f_u_base: FloatArray | None = None,
    pd: FloatArray | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Metrics of a VE trial (viscous / Coulomb): damping fit, RMS error, ITAE (module docstring).

    ``free`` (N, 3) bool per-joint free-mode flags when known (the batch trace has them; a bag
    usually not → ``free_fraction`` None). ``f_u_base``/``pd`` may be passed when already computed
    (A f_u and J q̇); otherwise they are computed here.

    Errors: ``rms_error`` / ``itae`` along the axis direction in Cartesian terms (N, N·s²);
    ``rms_error_joint`` / ``itae_joint`` about or along the joint (``joint_unit``: N·m, N·m·s²
    for pitch and yaw; N, N·s² linear), the paper's units, which every table reports;
    ``itae_paper_length`` the joint ITAE on the paper's trial length
    (:func:`bam_experiments.paper.itae_on_paper_length`) from the window's ``analysed_s``.
    Returns (JSON-ready metrics, arrays for figures: velocity, desired, measured (N along the
    axis), desired_joint, measured_joint (``joint_unit``), t, free, fit)."""
    t = np.asarray(t, dtype=float)
    m = AnalysisWindow(settle).mask(t)
    if int(np.count_nonzero(m)) < 3:
        raise ValueError(f"fewer than 3 samples after the settle interval of {settle} s")
    qm = np.asarray(q, dtype=float)[m]
    fub = (
        sensor_to_base(qm, np.asarray(f_u, dtype=float)[m])
        if f_u_base is None
        else np.asarray(f_u_base, dtype=float)[m]
    )
    pdm = (
        base_velocity(qm, np.asarray(qd, dtype=float)[m])
        if pd is None
        else np.asarray(pd, dtype=float)[m]
    )
    e_dir = axis_directions(qm, axis)
    fit = damping_regression(pdm, fub, e_dir)
    desired = -_dot(np.asarray(f_ve, dtype=float)[m], e_dir)
    measured = _dot(fub, e_dir)
    tm = t[m]
    lever = lever_arm(qm, axis)
    j = JOINT_INDEX[axis]
    velocity = _dot(pdm, e_dir)
    free_j = None if free is None else np.asarray(free, dtype=bool)[m, j]
    itae_joint = itae(tm, desired * lever, measured * lever, t0=float(tm[0]))
    analysed = AnalysisWindow.length_s(tm)
    metrics = {
        "damping_estimate": fit.estimate,
        "damping_se": fit.se,
        "damping_r2": fit.r2,
        "damping_intercept": fit.intercept,
        "n_samples": fit.n,
        "rms_error": rms_error(desired, measured),
        "itae": itae(tm, desired, measured, t0=float(tm[0])),
        "rms_error_joint": rms_error(desired * lever, measured * lever),
        "itae_joint": itae_joint,
        "itae_paper_length": itae_on_paper_length(float(itae_joint), analysed),
        "analysed_s": analysed,
        "joint_unit": JOINT_UNIT[axis],
        "free_fraction": None if free_j is None else float(np.mean(free_j)),
        "rms_velocity": float(np.sqrt(np.mean(velocity**2))),
    }
    extra = {
        "velocity": velocity,
        "desired": desired,
        "measured": measured,
        "desired_joint": desired * lever,
        "measured_joint": measured * lever,
        "joint_unit": JOINT_UNIT[axis],
        "t": tm,
        "free": free_j,
        "fit": fit,
    }
    return metrics, extra


def _nan_none(x: float) -> float | None:
    return None if not math.isfinite(float(x)) else float(x)


def friction_metrics(
    t: FloatArray,
    r: FloatArray,
    fx: FloatArray,
    phi: FloatArray,
    settle: float,
    mass_kg: float,
    gravity_mps2: float,
    speed_bins: Sequence[float],
    motor_mode: NDArray[np.bool_] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Friction identification (1) and free-motion residual of a linear-axis trial (Sec. 2.2).

    ``t`` (s), encoder ``r`` (m), tared F/T x ``fx`` (N, the user's force along +e_r), pitch
    ``phi`` (rad, per sample; its mean over the window is the constant φ of the gravity term);
    samples with t ≥ ``settle`` are used. ``motor_mode`` (N,) bool when known. Returns (metrics:
    the FrictionFit fields + residual_edges/pos/neg, max_speed, motor_fraction, and the
    breakaway force at rest ``fs``/``fs_sd``/``fs_gain_bound``/``fs_reversals`` (None when the
    trial has fewer than 3 reversals at rest); arrays: velocity, friction, fit)."""
    from bam_control.identification import differentiate, identify_breakaway, identify_friction

    t = np.asarray(t, dtype=float)
    m = AnalysisWindow(settle).mask(t)
    tm, rm, fm = t[m], np.asarray(r, dtype=float)[m], np.asarray(fx, dtype=float)[m]
    phi_mean = float(np.mean(np.asarray(phi, dtype=float)[m])) if tm.size else 0.0
    fit = identify_friction(
        tm, rm, fm, mass_kg=mass_kg, phi_rad=phi_mean, gravity_mps2=gravity_mps2
    )
    grid, rd, rdd, half = differentiate(tm, rm)
    same_grid = grid.shape == tm.shape and np.array_equal(grid, tm)
    fgrid = fm if same_grid else np.interp(grid, tm, fm)
    sl = slice(half, grid.size - half)
    ffric = fgrid[sl] - mass_kg * rdd[sl] - mass_kg * gravity_mps2 * math.sin(phi_mean)
    bins = [float(x) for x in speed_bins]
    res = free_motion_residual(rd[sl], fgrid[sl], bins)
    metrics = fit.as_dict()
    # identify_friction's SDs assume independent residuals; the friction noise is band-limited,
    # so consecutive 1 kHz residuals are strongly correlated. Report SDs inflated by the residual
    # autocorrelation time (checked against the seed-to-seed spread), keep the i.i.d. ones too.
    model = friction_model(rd[sl], fit.fc, fit.b, fit.alpha)
    resid = ffric - model
    infl = math.sqrt(autocorr_inflation(resid))
    for k in ("fc_sd", "b_sd", "alpha_sd"):
        metrics[f"{k}_iid"] = metrics[k]
        metrics[k] = metrics[k] * infl
    # σ² splits into sliding samples and the static-friction dwell at reversals (the carriage at
    # rest while the hand force swings through ±(F_c + drag): not a function of v, so (1) cannot
    # fit it): report both parts
    moving = np.abs(rd[sl]) >= 0.01
    metrics.update(
        sigma2_moving=float(np.mean(resid[moving] ** 2)) if moving.any() else float("nan"),
        rest_fraction=float(np.mean(~moving)),
        sd_inflation=infl,
        phi_rad=phi_mean,
        residual_edges=bins,
        residual_pos=[_nan_none(x) for x in res.positive],
        residual_neg=[_nan_none(x) for x in res.negative],
        max_speed=float(np.max(np.abs(rd[sl]))),
        motor_fraction=None
        if motor_mode is None
        else float(np.mean(np.asarray(motor_mode, dtype=bool)[m])),
    )
    try:
        brk = identify_breakaway(
            tm,
            rm,
            fm,
            phi_rad=phi_mean,
            mass_kg=mass_kg,
            gravity_mps2=gravity_mps2,
        )
        metrics.update(
            fs=brk.fs, fs_sd=brk.fs_sd, fs_gain_bound=brk.gain_bound, fs_reversals=brk.n_reversals
        )
    except ValueError:  # too few reversals at rest (e.g. with the static assist on)
        metrics.update(fs=None, fs_sd=None, fs_gain_bound=None, fs_reversals=None)
    extra = {"velocity": rd[sl], "friction": ffric, "fit": fit, "t": grid[sl]}
    return metrics, extra


def autocorr_inflation(res: FloatArray, max_lag: int = 2000) -> float:
    """Integrated autocorrelation time 1 + 2 Σ ρ_k of the fit residuals (in samples), summed
    until ρ first drops below 0.05: the factor by which correlated residuals shrink the effective
    sample count (the friction noise is band-limited, 5 Hz, sampled at 1 kHz)."""
    x = res - np.mean(res)
    n = x.size
    spec = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[: min(max_lag, n - 1) + 1]
    rho = acf / acf[0]
    tau = 1.0
    for k in range(1, rho.size):
        if rho[k] < 0.05:
            break
        tau += 2.0 * rho[k]
    return float(tau)
