"""Passivity audit of a session (§2.3, (3)-(6)) on plain arrays, and the motor's work on them.

At the user's port: the energy delivered to the user against the decrease of the device's stored
energy; the motor line: the linear motor's work beyond the gravity hold against the friction it
certainly dissipates (the lower bound of (4)-(6), :class:`FrictionBound`); the tank line: the
driver guard's own account. :mod:`bam_experiments.session_metrics` calls it per segment and for
the whole session (``bam analyze``, ``bam demo``). Inputs as :mod:`bam_experiments.analysis`'s:
one row per control period, ``t`` (s), ``q``/``qd`` (θ, φ, r), ``f_u`` (N, ``bam_ft_sensor``).
No ROS import.

Work sums are taken along the recorded displacements, not as ∫ force · (velocity estimate) dt:
the driver's least-squares velocity lags the encoders by (window − 1)/2 periods (7 ms), and
∫ f(t) v(t − τ) dt misses τ ∫ f·v̇ dt: 0.36 J of the hand's 131.7 J in the linear viscous trial
(control on, 20 s, against the plant's ledger), where the displacement sum is 0.015 J off.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bam_control.friction import friction_model, gravity_compensation, motor_force_beyond_hold
from bam_control.kinematics import jt_a_times, lever_arms

if TYPE_CHECKING:
    from bam_driver.passivity_guard import GuardParams

__all__ = [
    "NOISE_SIGMAS",
    "PASSIVITY_TOLERANCE_J",
    "REST_SPEED",
    "FrictionBound",
    "ft_noise_n",
    "motor_energy",
    "passivity_audit",
]

FloatArray = NDArray[np.float64]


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
