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
* free-motion residual: mean |f_u,x| per speed bin on the Savitzky-Golay velocity of r;
* passivity audit (§2.3, (3)-(6)): energy delivered to the user against the decrease of stored
  energy, and the motor's work against the friction it cancels (:func:`passivity_audit`).

Over 500 lines because the field and friction metrics and the passivity audit share the one
analysed window, the joint units and the sensor/base conversions every caller must agree on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bam_control.friction import friction_model, gravity_compensation, motor_force_beyond_hold
from bam_control.kinematics import attitude_times, jacobian_times, jt_a_times, lever_arms
from bam_experiments.metrics import damping_regression, free_motion_residual, itae, rms_error
from bam_experiments.paper import itae_on_paper_length

if TYPE_CHECKING:
    from bam_driver.passivity_guard import GuardParams

__all__ = [
    "AXES",
    "AnalysisWindow",
    "FrictionBound",
    "autocorr_inflation",
    "axis_directions",
    "base_velocity",
    "field_metrics",
    "friction_metrics",
    "ft_noise_n",
    "lever_arm",
    "motor_energy",
    "passivity_audit",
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


# ------------------------------------------------------------------ passivity audit
#
# Work sums are taken along the recorded displacements, not as ∫ force · (velocity estimate) dt:
# the driver's least-squares velocity lags the encoders by (window − 1)/2 periods (7 ms), and
# ∫ f(t) v(t − τ) dt misses τ ∫ f·v̇ dt: 0.36 J of the hand's 131.7 J in the linear viscous trial
# (control on, 20 s, against the plant's ledger), where the displacement sum is 0.015 J off.


def motor_energy(r_m: FloatArray, motor_torque_nm: FloatArray, km_m: float) -> dict[str, float]:
    """Work (J) the linear motor did on the carriage: Σ (τ_k / Km)(r_{k+1} − r_k).

    ``r_m`` the encoder position of the linear joint (m), ``motor_torque_nm`` the commanded shaft
    torque (N·m, +outward) of the same samples, ``km_m`` the motor N·m per belt N. The command of
    sample k is computed from that sample and applied by the driver during the next period, so it
    is held over [r_k, r_{k+1}] (zero-order hold): the sum is the motor's work exactly, up to the
    encoder resolution (the plant's ledger agrees to a few mJ). Returns the net work
    (``net_J``), its positive part (``injected_J``: the periods where the motor pushed along the
    motion) and the negative part (``absorbed_J``)."""
    if not km_m > 0.0:
        raise ValueError(f"km_m must be > 0, got {km_m}")
    r = np.asarray(r_m, dtype=float)
    if r.size < 2:
        return {"net_J": 0.0, "injected_J": 0.0, "absorbed_J": 0.0}
    w = np.asarray(motor_torque_nm, dtype=float)[:-1] / km_m * np.diff(r)
    return {
        "net_J": float(np.sum(w)),
        "injected_J": float(np.sum(np.clip(w, 0.0, None))),
        "absorbed_J": float(np.sum(np.clip(w, None, 0.0))),
    }


@dataclass(frozen=True)
class FrictionBound:
    """The linear axis' friction the audit is sure of, the lower bound of (4)-(6) (N along ṙ):
    ``(F̂c − 2σ)·(2/(1 + e^(−α ṙ)) − 1) + B̂ ṙ``, model (1) with the Coulomb term at its 95 %
    lower limit ``|F_c + w| ≥ F̂c − 2σ`` and the viscous term at B̂, as (5) counts it (the
    compensator (2) cancels B̂ ṙ exactly; passivity rests on Kc F̂c ≤ F̂c − 2σ, i.e. (6)).

    The compensator (2) at the bound (6) is this force exactly, so a motor that only compensates
    friction does at most this work. ``source`` says where the numbers came from."""

    fc_low_n: float
    """F̂c − 2σ (N), ≥ 0."""
    b_nspm: float
    """B̂ (N·s/m)."""
    alpha_spm: float
    """α of (1) (s/m)."""
    source: str = ""

    @classmethod
    def from_guard(cls, params: GuardParams, source: str = "") -> FrictionBound:
        """The driver's own friction estimates (``guard.*``: F̂c, σ², B̂, α of Table I), not the
        controller's: the audit checks the controller's commands, so it must not take the
        friction it is allowed to cancel from the controller. ``GuardParams.f_low_n`` is
        F̂c − 2σ."""
        return cls(
            params.f_low_n, params.b_hat_nspm, params.alpha_spm, source or "driver guard estimates"
        )

    def force_n(self, rdot_mps: FloatArray) -> FloatArray:
        """The bound's friction force (N, the sign of ṙ) at ``rdot_mps`` (m/s)."""
        return friction_model(
            np.asarray(rdot_mps, dtype=float), self.fc_low_n, self.b_nspm, self.alpha_spm
        )


PASSIVITY_TOLERANCE_J = 0.05
"""Floor of both tolerances of :func:`passivity_audit` (J): what the per-sample terms do not
cover — the F/T tare's residual bias (σ/√500 ≈ 0.005 N per component over at most 1.3 m of net
displacement: ≤ 0.007 J), what is left of the velocity estimate's error in the end-point kinetic
energies once its lag is aligned (a few mJ at 1 m/s against the plant's ledger), the encoder
resolution and floating-point rounding."""

NOISE_SIGMAS = 4.0
"""Multiple of the F/T noise term's standard deviation in the port tolerance (a false FLAG from
noise alone has a probability of about 3e-5)."""

REST_SPEED = 0.01
"""|θ̇|, |φ̇| (rad/s) above which a revolute joint counts as moving at the start or end of a
session: its kinetic energy is not in the audit's stored energy (the bag does not know the
revolute inertias), and a note says so."""


def ft_noise_n(noise_std_n: float, resolution_n: float) -> float:
    """Standard deviation (N) of one F/T force component's reading error: white noise
    ``noise_std_n`` plus quantization to ``resolution_n`` (uniform, resolution²/12; the noise,
    larger than the step, dithers it so the two errors are independent)."""
    return math.sqrt(noise_std_n**2 + resolution_n**2 / 12.0)


def _port(
    q: FloatArray,
    qd: FloatArray,
    f_u: FloatArray,
    mass_kg: float,
    gravity_mps2: float,
    noise_n: float,
    floor_j: float,
    lag: int,
) -> dict[str, Any]:
    """The audit at the user's port (see :func:`passivity_audit`)."""
    lag = lag if 0 <= lag <= q.shape[0] - 2 else 0
    # the velocity estimate of sample k + lag is the velocity at sample k: the interval ends
    # ``lag`` samples before the last one, its end speeds are those ``lag`` samples later
    v0, v1 = qd[lag], qd[-1]
    q, f_u = q[: q.shape[0] - lag], f_u[: f_u.shape[0] - lag]
    ph, r = q[:, 1], q[:, 2]
    # Jᵀ A f_u, the hand's generalized force (joint efforts)
    gen = np.stack(jt_a_times(ph, r, f_u[:, 0], f_u[:, 1], f_u[:, 2]), axis=1)
    dq = np.diff(q, axis=0)
    hand = float(np.sum(0.5 * (gen[1:] + gen[:-1]) * dq))
    left = float(np.sum(gen[:-1] * dq))
    rm, pm = 0.5 * (r[1:] + r[:-1]), 0.5 * (ph[1:] + ph[:-1])
    # |J dq|² at the midpoint: the grip's squared path element (J's columns are orthogonal)
    dp2 = np.sum((np.stack(lever_arms(pm, rm), axis=1) * dq) ** 2, axis=1)
    noise_j = NOISE_SIGMAS * noise_n * math.sqrt(float(np.sum(dp2)))
    integration_j = abs(hand - left)
    tol = floor_j + noise_j + integration_j
    kinetic = 0.5 * mass_kg * float(v1[2] ** 2 - v0[2] ** 2)
    # gravity acts along r only (the balancer cancels the pitch torque: plant.py): its potential
    # changes by m g sin φ dr, = m g Δ(r sin φ) at constant φ
    weight = gravity_compensation(ph, mass_kg, gravity_mps2)  # m g sin φ, the hold of (8)
    potential = float(np.sum(0.5 * (weight[1:] + weight[:-1]) * dq[:, 2]))
    held = potential >= 0.0  # the accounting of gravity (passivity_audit's docstring)
    stored = kinetic + (0.0 if held else potential)
    to_user = -hand
    excess = to_user + stored  # E_user − (−ΔE)
    return {
        "hand_work_J": hand,
        "energy_to_user_J": to_user,
        "kinetic_change_J": kinetic,
        "potential_change_J": potential,
        "gravity": "held" if held else "weight",
        "stored_change_J": stored,
        "stored_decrease_J": -stored,
        "excess_J": excess,
        "tolerance_J": tol,
        "tolerance_terms": {
            "floor_J": floor_j,
            "ft_noise_J": noise_j,
            "integration_J": integration_j,
        },
        "lag_samples": lag,
        "start_speeds": v0.tolist(),
        "end_speeds": v1.tolist(),
        "passive": bool(excess <= tol),
    }


def _motor(
    q: FloatArray,
    qd: FloatArray,
    tau: FloatArray,
    km_m: float,
    mass_kg: float,
    gravity_mps2: float,
    friction: FrictionBound,
    floor_j: float,
) -> dict[str, Any]:
    """The motor's line of the audit (see :func:`passivity_audit`)."""
    phi, r, rdot = q[:, 1], q[:, 2], qd[:, 2]
    dr = np.diff(r)
    out: dict[str, Any] = motor_energy(r, tau, km_m)
    force = tau[:-1] / km_m
    beyond = motor_force_beyond_hold(force, gravity_compensation(phi[:-1], mass_kg, gravity_mps2))
    w_nc = beyond * dr
    # friction at the sample's measured ṙ over the period that sample's command was held: the
    # same pairing as the motor's work, so the compensator (2) at the bound (6), which is this
    # force, does this work at most, period by period
    dissipated = float(np.sum(friction.force_n(rdot[:-1]) * dr))
    net = float(np.sum(w_nc))
    out.update(
        gravity_hold_J=float(np.sum((force - beyond) * dr)),
        nonconservative_net_J=net,
        nonconservative_injected_J=float(np.sum(np.clip(w_nc, 0.0, None))),
        judged_net_J=net,
        friction_dissipated_low_J=dissipated,
        margin_J=dissipated - net,
        tolerance_J=floor_j,
        friction_bound={
            "fc_low_n": friction.fc_low_n,
            "b_nspm": friction.b_nspm,
            "alpha_spm": friction.alpha_spm,
            "source": friction.source,
        },
        passive=bool(net <= dissipated + floor_j),
    )
    return out


def _tank(guard: Mapping[str, Any], floor_j: float) -> dict[str, Any] | None:
    """The driver tank's line of the audit (see :func:`passivity_audit`); None when the guard
    figures lack the energy account."""
    if not all(
        isinstance(guard.get(k), float) for k in ("net_motor_j", "credited_j", "tank_max_j")
    ):
        return None
    initial = guard.get("tank_initial_j")
    # Without the initial level in the status (older bags), the capacity bounds what it lent.
    lent = initial if isinstance(initial, float) else guard["tank_max_j"]
    allowance = guard["credited_j"] + lent + floor_j
    lowest = guard.get("tank_min_j", guard.get("tank_min_level_j"))
    enabled = guard.get("enabled", True) is not False
    findings = []
    if not enabled:
        findings.append("the passivity guard was DISABLED: no envelope, no tank cap")
    if isinstance(lowest, float) and lowest < -1e-9:
        findings.append(f"the tank fell to {lowest:.3f} J, below 0")
    if guard["net_motor_j"] > allowance:
        findings.append(
            f"its net motor work beyond the gravity hold {guard['net_motor_j']:.3f} J exceeded "
            f"its {guard['credited_j']:.3f} J credited friction dissipation + {lent:.3f} J "
            "initial level"
        )
    return {
        "enabled": enabled,
        "lowest_J": lowest,
        "level_J": guard.get("tank_level_j"),
        "capacity_J": guard["tank_max_j"],
        "initial_J": initial,
        "clamped": guard.get("guard_clamped"),
        "tank_limited": guard.get("tank_limited"),
        "withheld_J": guard.get("withheld_j"),
        "motor_work_J": guard.get("motor_work_j"),
        "net_motor_J": guard["net_motor_j"],
        "credited_J": guard["credited_j"],
        "allowance_J": allowance,
        "findings": findings,
        "ok": not findings,
    }


def passivity_audit(
    t: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    f_u: FloatArray,
    motor_torque_nm: FloatArray | None,
    km_m: float,
    mass_kg: float,
    gravity_mps2: float,
    friction: FrictionBound,
    ft_noise_std_n: float,
    guard: Mapping[str, Any] | None = None,
    velocity_lag_samples: int = 0,
    floor_j: float = PASSIVITY_TOLERANCE_J,
) -> dict[str, Any]:
    """Passivity of a session at the user's port, and the motor's work against friction (J).

    Samples: ``t`` (s), measured ``q``/``qd`` (θ, φ, r), tared F/T ``f_u`` (N, sensor frame),
    commanded motor torque (N·m) or None; ``km_m`` (m), the carriage's ``mass_kg`` and
    ``gravity_mps2``; ``friction`` the lower bound of (4)-(6); ``ft_noise_std_n`` one F/T force
    component's reading error (N, :func:`ft_noise_n`); ``guard`` the driver guard's figures
    (:func:`bam_session.node_statuses.guard_figures`) or None; ``velocity_lag_samples`` the
    delay of the ``qd`` estimate (the driver's least-squares slope: (window − 1)/2 periods).

    **Verdict at the user's port**, (3) with the device's stored energy E: the energy delivered
    to the user ``E_user = −Σ ½(Q_k + Q_{k+1})·(q_{k+1} − q_k)`` (Q = Jᵀ A f_u, the hand's
    generalized force: −∫ (A f_u)·ṗ dt along the recorded displacements) must not exceed the
    decrease of stored energy ``−ΔE`` by more than the tolerance.

    * What the bag knows of E: the linear carriage's kinetic energy ½ m ṙ² at both ends, and the
      potential of gravity along r, ``ΔV = Σ m g sin φ̄ Δr`` (= m g Δ(r sin φ) at constant φ;
      the pitch balancer cancels the pitch torque, so moving φ alone stores nothing). The
      revolute inertias are not in the bag, so their kinetic energy is not counted: exact for a
      session whose revolute joints are at rest at both ends (sessions start at rest; a note
      says when a revolute joint is moving at either end).
    * Gravity at the port: *held* (the gravity hold (8) cancels the weight, the carriage is the
      point mass of (5): E kinetic only) or *weight* (E kinetic + potential). The audit takes
      *held* when the potential rose (ΔV ≥ 0: the hold, not the user, lifted the carriage) and
      *weight* when it fell (gravity gave the drop), so neither accounting's false alarm is
      raised. At φ = 0 (the linear trials) ΔV = 0.
    * ``qd`` lags the encoders: the interval ends ``velocity_lag_samples`` before the last
      sample, and its end speeds are the estimates that many samples later (those of its ends).
    * Tolerance = ``floor_j`` (:data:`PASSIVITY_TOLERANCE_J`) + ``NOISE_SIGMAS · σ_F ·
      √(Σ |Δp_k|²)`` (independent F/T errors of σ_F per component against the grip
      displacements Δp: grows as √(session length)) + ``|trapezoid − left-point sum|`` (the force
      is known at the ends of each period only; a force held from a period's first sample, or up
      to its last as the simulated plant's operator does, gives the left- or right-point sum,
      each this far from the trapezoid: grows with the session length and the force's rate of
      change). A fixed slack would be too loose for a short session and too tight for a long one.

    **Motor line**, its own verdict: the motor's net work beyond the gravity hold it provides,
    ``W_m = Σ e(τ_k/Km, m g sin φ_k) Δr_k`` with ``e`` :func:`bam_control.friction.
    motor_force_beyond_hold` (a motor force between 0 and the hold is a counterweight's exchange
    with the carriage's potential energy; with the motor off, gravity's work is not the motor's:
    the driver's tank counts the motor the same way), against the friction certainly dissipated
    over the same periods, ``D = Σ F_low(ṙ_k) Δr_k`` (:class:`FrictionBound` at the measured ṙ).
    Compensating friction needs motor work; (5)-(6) keep it below the friction it cancels:
    ``W_m ≤ D + floor_j`` (both sums pair the same samples, and the compensator (2) at the bound
    is F_low itself, so only rounding needs slack). A motor whose work exceeds D is EXCEEDED even
    when the port balance hides it (the user's own work through the brakes outweighing it).

    **Tank line**, the driver guard's state (the *applied* command, over the driver's whole
    run), not a verdict on the port: its lowest level (never below 0 while the guard is on), the
    commands it clamped and the compensation work it withheld; a finding when the guard was
    disabled, the level fell below 0, or the net motor work exceeded the credited dissipation
    (F̂c − 2σ, 0.8 B̂) plus the initial level plus ``floor_j``.

    Returns (JSON-ready): ``verdict`` "PASSIVE" / "FLAGGED" and ``passive`` (bool, the same):
    the port's; ``flags`` (why the port is FLAGGED); ``session_passive``: the port passive and the
    motor within its friction; ``notes``; ``duration_s``; ``port`` (None under 2 samples):
    hand_work_J, energy_to_user_J, kinetic_change_J, potential_change_J (ΔV), gravity ("held" /
    "weight"), stored_change_J (ΔE: kinetic, + ΔV under "weight"), stored_decrease_J (−ΔE),
    excess_J (E_user + ΔE), tolerance_J, tolerance_terms {floor_J, ft_noise_J, integration_J},
    lag_samples, start_speeds, end_speeds (q̇ at the interval's ends), passive; ``motor`` (None
    without a command stream): net_J / injected_J / absorbed_J (:func:`motor_energy`, the whole
    work), gravity_hold_J (the work inside the hold band), nonconservative_net_J /
    nonconservative_injected_J (beyond the hold), judged_net_J (W_m), friction_dissipated_low_J
    (D), margin_J (D − W_m), tolerance_J, friction_bound {fc_low_n, b_nspm, alpha_spm, source},
    passive, flag (why not, or None); ``tank`` (None without guard figures): enabled, lowest_J,
    level_J, capacity_J, initial_J, clamped, tank_limited, withheld_J, motor_work_J,
    net_motor_J, credited_J, allowance_J, findings, ok."""
    tt = np.asarray(t, dtype=float)
    qq = np.asarray(q, dtype=float)
    vv = np.asarray(qd, dtype=float)
    out: dict[str, Any] = {
        "flags": [],
        "notes": [],
        "duration_s": 0.0,
        "port": None,
        "motor": None,
        "tank": None,
    }
    if tt.size < 2:
        out["notes"].append("fewer than 2 samples: nothing to audit")
    else:
        out["duration_s"] = float(tt[-1] - tt[0])
        port = _port(
            qq,
            vv,
            np.asarray(f_u, dtype=float),
            mass_kg,
            gravity_mps2,
            ft_noise_std_n,
            floor_j,
            velocity_lag_samples,
        )
        out["port"] = port
        if not port["passive"]:
            out["flags"].append(
                f"the user got {port['energy_to_user_J']:.3f} J, more than the "
                f"{port['stored_decrease_J']:.3f} J the stored energy fell (excess "
                f"{port['excess_J']:.3f} J > tolerance {port['tolerance_J']:.3f} J)"
            )
        dt = np.diff(tt)
        gaps = dt > 1.5 * float(np.median(dt))
        if np.any(gaps):
            lost = int(np.sum(np.round(dt[gaps] / np.median(dt)) - 1))
            out["notes"].append(
                f"{int(np.count_nonzero(gaps))} gap(s) in the samples (about "
                f"{lost} periods missing): the work sums bridge them, the "
                "port's integration term grows with them"
            )
        ends = (port["start_speeds"], port["end_speeds"])
        moving = [
            name
            for name, j in (("yaw", 0), ("pitch", 1))
            if max(abs(ends[0][j]), abs(ends[1][j])) > REST_SPEED
        ]
        if moving:
            out["notes"].append(
                f"{' and '.join(moving)} not at rest at the start or end: their "
                "kinetic energy (inertia not in the bag) is not in ΔE"
            )
    if motor_torque_nm is None:
        out["notes"].append("no motor command stream: motor work not audited")
    elif tt.size >= 2:
        m = _motor(
            qq,
            vv,
            np.asarray(motor_torque_nm, dtype=float),
            km_m,
            mass_kg,
            gravity_mps2,
            friction,
            floor_j,
        )
        m["flag"] = (
            None
            if m["passive"]
            else (
                f"the motor's net work {m['judged_net_J']:.3f} J beyond the gravity hold "
                f"exceeded the {m['friction_dissipated_low_J']:.3f} J of friction dissipated "
                f"(lower bound (4)-(6), tolerance {floor_j} J)"
            )
        )
        out["motor"] = m
    if guard is None:
        out["notes"].append("no driver guard status in /diagnostics (guard figures unknown)")
    else:
        out["tank"] = _tank(guard, floor_j)
    out["passive"] = not out["flags"]
    out["verdict"] = "PASSIVE" if out["passive"] else "FLAGGED"
    out["session_passive"] = out["passive"] and (out["motor"] is None or out["motor"]["passive"])
    return out
