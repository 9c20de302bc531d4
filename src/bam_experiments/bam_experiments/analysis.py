"""The §4 / §2.2 trial metrics on plain arrays — one definition for the batch simulator and bags.

Both :mod:`bam_experiments.protocols` (batch trials) and :mod:`bam_experiments.bag_analysis`
(recorded sessions) compute their metrics here, so a bag of a simulated trial gives the batch
simulator's numbers. No ROS import.

Inputs, one row per control period: ``t`` (s, strictly increasing; the trial starts at t = 0, so
the window kept is t ≥ ``settle``), ``q`` the measured joint state (θ, φ, r) and ``qd`` its
velocity estimate, ``f_u`` the tared F/T reading (N, ``bam_ft_sensor``), ``f_ve`` the VE force
(N, ``bam_base``). ``axis`` is the tested axis ("pitch", "linear"; "yaw" too for bags).

Definitions (protocols.py's module docstring):

* damping regression of A f_u on ṗ = J q̇, both projected on the axis direction at each sample;
* force error e = (−f_ve − A f_u) · axis: RMS and ITAE with t0 = start of the kept window, also in
  joint units (× lever arm: r for pitch, r cos φ for yaw, 1 for linear);
* free-motion residual: mean |f_u,x| per speed bin on the Savitzky-Golay velocity of r.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import trapezoid

from bam_control.friction import friction_model
from bam_control.kinematics import attitude_times, jacobian_times, lever_arms
from bam_experiments.metrics import damping_regression, free_motion_residual, itae, rms_error

__all__ = ["AXES", "autocorr_inflation", "axis_directions", "base_velocity", "field_metrics",
           "friction_metrics", "lever_arm", "motor_energy", "passivity_audit", "sensor_to_base"]

FloatArray = NDArray[np.float64]
AXES = ("yaw", "pitch", "linear")
JOINT_INDEX = {"yaw": 0, "pitch": 1, "linear": 2}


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
    return np.stack(jacobian_times(q[:, 0], q[:, 1], q[:, 2], qd[:, 0], qd[:, 1], qd[:, 2]),
                    axis=1)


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
    (A f_u and J q̇); otherwise they are computed here. Returns (JSON-ready metrics, arrays for
    figures: velocity, desired, measured, t, free, fit)."""
    t = np.asarray(t, dtype=float)
    m = t >= settle - 1e-9  # 1 ns slack: stamps (ns) and k·dt (s) may differ in the last bit
    if int(np.count_nonzero(m)) < 3:
        raise ValueError(f"fewer than 3 samples after the settle interval of {settle} s")
    qm = np.asarray(q, dtype=float)[m]
    fub = (sensor_to_base(qm, np.asarray(f_u, dtype=float)[m]) if f_u_base is None
           else np.asarray(f_u_base, dtype=float)[m])
    pdm = (base_velocity(qm, np.asarray(qd, dtype=float)[m]) if pd is None
           else np.asarray(pd, dtype=float)[m])
    e_dir = axis_directions(qm, axis)
    fit = damping_regression(pdm, fub, e_dir)
    desired = -_dot(np.asarray(f_ve, dtype=float)[m], e_dir)
    measured = _dot(fub, e_dir)
    tm = t[m]
    lever = lever_arm(qm, axis)
    j = JOINT_INDEX[axis]
    velocity = _dot(pdm, e_dir)
    free_j = None if free is None else np.asarray(free, dtype=bool)[m, j]
    metrics = {
        "damping_estimate": fit.estimate, "damping_se": fit.se, "damping_r2": fit.r2,
        "damping_intercept": fit.intercept, "n_samples": fit.n,
        "rms_error": rms_error(desired, measured),
        "itae": itae(tm, desired, measured, t0=float(tm[0])),
        "rms_error_joint": rms_error(desired * lever, measured * lever),
        "itae_joint": itae(tm, desired * lever, measured * lever, t0=float(tm[0])),
        "joint_unit": "N" if axis == "linear" else "N·m",
        "free_fraction": None if free_j is None else float(np.mean(free_j)),
        "rms_velocity": float(np.sqrt(np.mean(velocity ** 2))),
    }
    extra = {"velocity": velocity, "desired": desired, "measured": measured, "t": tm,
             "free": free_j, "fit": fit}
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
    the FrictionFit fields + residual_edges/pos/neg, max_speed, motor_fraction; arrays: velocity,
    friction, fit)."""
    from bam_control.identification import differentiate, identify_friction

    t = np.asarray(t, dtype=float)
    m = t >= settle - 1e-9  # 1 ns slack: stamps (ns) and k·dt (s) may differ in the last bit
    tm, rm, fm = t[m], np.asarray(r, dtype=float)[m], np.asarray(fx, dtype=float)[m]
    phi_mean = float(np.mean(np.asarray(phi, dtype=float)[m])) if tm.size else 0.0
    fit = identify_friction(tm, rm, fm, mass_kg=mass_kg, phi_rad=phi_mean,
                            gravity_mps2=gravity_mps2)
    grid, rd, rdd, half = differentiate(tm, rm)
    if grid.shape != tm.shape or not np.array_equal(grid, tm):
        fm = np.interp(grid, tm, fm)
    sl = slice(half, grid.size - half)
    ffric = fm[sl] - mass_kg * rdd[sl] - mass_kg * gravity_mps2 * math.sin(phi_mean)
    bins = [float(x) for x in speed_bins]
    res = free_motion_residual(rd[sl], fm[sl], bins)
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
        residual_edges=bins, residual_pos=[_nan_none(x) for x in res.positive],
        residual_neg=[_nan_none(x) for x in res.negative],
        max_speed=float(np.max(np.abs(rd[sl]))),
        motor_fraction=None if motor_mode is None
        else float(np.mean(np.asarray(motor_mode, dtype=bool)[m])),
    )
    extra = {"velocity": rd[sl], "friction": ffric, "fit": fit, "t": grid[sl]}
    return metrics, extra


def autocorr_inflation(res: FloatArray, max_lag: int = 2000) -> float:
    """Integrated autocorrelation time 1 + 2 Σ ρ_k of the fit residuals (in samples), summed
    until ρ first drops below 0.05: the factor by which correlated residuals shrink the effective
    sample count (the friction noise is band-limited, 5 Hz, sampled at 1 kHz)."""
    x = res - np.mean(res)
    n = x.size
    spec = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[:min(max_lag, n - 1) + 1]
    rho = acf / acf[0]
    tau = 1.0
    for k in range(1, rho.size):
        if rho[k] < 0.05:
            break
        tau += 2.0 * rho[k]
    return float(tau)


def motor_energy(t: FloatArray, motor_torque_nm: FloatArray, rdot: FloatArray,
                 km_m: float) -> dict[str, float]:
    """Energy (J) the linear motor put into the device: ∫ (τ_m / Km) ṙ dt (trapezoid).

    ``motor_torque_nm`` the commanded shaft torque (N·m, +outward), ``rdot`` (m/s) at the same
    times, ``km_m`` the motor N·m per belt N. Returns the net work and its positive part
    (``injected_J``: only the intervals where the motor pushed along the motion) and the
    negative part (``absorbed_J``)."""
    if not km_m > 0.0:
        raise ValueError(f"km_m must be > 0, got {km_m}")
    tt = np.asarray(t, dtype=float)
    if tt.size < 2:
        return {"net_J": 0.0, "injected_J": 0.0, "absorbed_J": 0.0}
    p = np.asarray(motor_torque_nm, dtype=float) / km_m * np.asarray(rdot, dtype=float)
    return {"net_J": float(trapezoid(p, tt)),
            "injected_J": float(trapezoid(np.clip(p, 0.0, None), tt)),
            "absorbed_J": float(trapezoid(np.clip(p, None, 0.0), tt))}


PASSIVITY_TOLERANCE_J = 0.05
"""Slack of the audit's verdicts (J): trapezoid round-off, F/T noise and quantization."""


def passivity_audit(t: FloatArray, q: FloatArray, qd: FloatArray, f_u: FloatArray,
                    motor_torque_nm: FloatArray | None, km_m: float, mass_kg: float,
                    gravity_mps2: float,
                    tolerance_j: float = PASSIVITY_TOLERANCE_J) -> dict[str, Any]:
    """Energy the actuators put into the user over a session (J), and a verdict.

    * motor: :func:`motor_energy` of the commanded torque, and its non-conservative part
      ``∫ (τ_m/Km − m g sin φ) ṙ dt`` (the gravity hold (8) only exchanges potential energy,
      as the driver's energy tank counts it). The motor may only cancel friction, so this net
      must be ≤ 0 J (+ tolerance): ``motor_passive``.
    * hand: ``hand_work_J = ∫ (A f_u)·ṗ dt``, the work the user's hand did on the grip;
      ``energy_to_user_J = −hand_work_J − ΔE`` with ΔE the change of the linear carriage's
      kinetic + potential energy (what the device gave back beyond what it stored). A passive
      device gives the user no net energy: ``energy_to_user_J`` ≤ 0 J (+ tolerance):
      ``device_passive``.

    ``net_J`` is the motor's non-conservative net; ``passive`` both verdicts; ``flags`` says in
    words what broke. Motor figures are None without a command stream."""
    tt = np.asarray(t, dtype=float)
    qq = np.asarray(q, dtype=float)
    vv = np.asarray(qd, dtype=float)
    out: dict[str, Any] = {"tolerance_J": tolerance_j, "flags": []}
    if tt.size < 2:
        out.update(net_J=0.0, passive=True, motor_passive=True, device_passive=True)
        return out
    pd = base_velocity(qq, vv)
    p_hand = _dot(sensor_to_base(qq, np.asarray(f_u, dtype=float)), pd)
    hand = float(trapezoid(p_hand, tt))
    r, phi, rdot = qq[:, 2], qq[:, 1], vv[:, 2]
    stored = (0.5 * mass_kg * (rdot[-1] ** 2 - rdot[0] ** 2)
              + mass_kg * gravity_mps2 * (r[-1] * math.sin(phi[-1]) - r[0] * math.sin(phi[0])))
    to_user = -hand - float(stored)
    out.update(hand_work_J=hand, stored_change_J=float(stored), energy_to_user_J=to_user,
               device_passive=bool(to_user <= tolerance_j))
    if not out["device_passive"]:
        out["flags"].append(f"the device gave the user {to_user:.3f} J net (> {tolerance_j} J)")
    if motor_torque_nm is None:
        out.update(net_J=None, motor=None, motor_passive=None)
        out["flags"].append("no motor command stream: motor energy not audited")
    else:
        tau = np.asarray(motor_torque_nm, dtype=float)
        motor = motor_energy(tt, tau, rdot, km_m)
        grav = float(trapezoid(mass_kg * gravity_mps2 * np.sin(phi) * rdot, tt))
        p_nc = (tau / km_m - mass_kg * gravity_mps2 * np.sin(phi)) * rdot
        net = float(trapezoid(p_nc, tt))
        motor.update(gravity_hold_J=grav, nonconservative_net_J=net,
                     nonconservative_injected_J=float(trapezoid(np.clip(p_nc, 0.0, None),
                                                                   tt)))
        out.update(net_J=net, motor=motor, motor_passive=bool(net <= tolerance_j))
        if not out["motor_passive"]:
            out["flags"].append(f"the motor put {net:.3f} J net into the device beyond the "
                                f"gravity hold (> {tolerance_j} J)")
    out["passive"] = bool(out["device_passive"] and out["motor_passive"] is not False)
    return out
