"""The simulated BAM: a ROS-free, deterministic 3-DOF spherical arm with MR brakes and a motor.

Dynamics (paper sections 2-3; ARCHITECTURE.md for coordinates and actuator units)
---------------------------------------------------------------------------------
q = (θ yaw rad, φ pitch rad, r m). Kinetic energy of a rigid structure plus a point mass m_mv at
the grip (parallel-axis theorem, paper section 5)::

    T = ½ [ (I_θ0 + m_mv (r cos φ)²) θ̇² + (I_φ0 + m_mv r²) φ̇² + m_lin ṙ² ]

Coriolis/centrifugal terms are **included**, in momentum form (Lagrange): p_i = M_i(q) q̇_i,
ṗ_i = ∂T/∂q_i + Q_i, with ∂T/∂φ = −m_mv r² cos φ sin φ θ̇², ∂T/∂r = m_mv r (cos²φ θ̇² + φ̇²).
Generalized forces Q: hand (Jᵀ f_hand), gravity along r (−m_lin g sin φ), the residual of the
pitch spring balancer (below), motor (τ/Km along r), joint friction, brakes (capacity/Kb) and end
stops.

Gravity and the pitch balancer (paper 2.3: "a spring loaded mechanism counteracts gravity along the
pitch axis irrespective of r"; 4.2: the pitch axis' open-loop error is larger "due to the effects
of gravity"). An ideal balancer would cancel the pitch torque for every r but not the radial weight,
so the ideal field (0, 0, −m g sin φ) is not the gradient of a potential; the ledger records its
work (with φ fixed the work equals −Δ(m g r sin φ)). The springs do not balance perfectly: the
residual is the conservative potential

    V_b(φ, r) = g (μ0 + μ1 r) sin φ + ½ κ φ²

(μ0 = ``pitch_balance_moment_kgm``: unbalanced mass moment; μ1 = ``pitch_balance_mass_kg``: the
part of the moving mass the r-coupled balancer misses; κ = ``pitch_balance_stiffness_Nmprad``:
the springs' stiffness error about φ = 0), acting with Q_φ = −∂V_b/∂φ = −g (μ0 + μ1 r) cos φ − κ φ
and Q_r = −∂V_b/∂r = −g μ1 sin φ (a balancer coupled to r to work irrespective of r also pulls
along r when it is off). Its work is ``work_balance_J`` and, being conservative, equals
−ΔV_b up to the O(h) error of the explicit force (``balance_potential_J``).

Integration (substeps h = dt / ceil(dt / ``max_substep_s``); default 2 per 1 ms control step)
-------------------------------------------------------------------------------------------
1. Non-friction impulse per joint ``P = M v + h (∂T/∂q + Q_hand + Q_grav + Q_balance + Q_motor)``
   at the substep's start; then each joint's implicit friction, brake and end-stop solve
   (:mod:`bam_sim.joint_friction`): viscous friction and the stop's spring/damper implicit,
   Coulomb friction + brake (+ noise) a capacity with Karnopp's stick test, so friction can stop
   a joint but never reverse it; the linear axis' sliding Coulomb term is model (1) (Table I)
   at the new velocity, with a static capacity at rest; the revolute axes' hard-sign Coulomb.
2. End stops: spring on the penetration at the end of the substep, damper only when the joint
   was already in contact; the contact force may push, never pull. Stops never inject energy:
   cumulative stop work ≤ −stop potential.
3. Drift ``q ← q + h v'``; momenta are kept, so ``v ← M(q_old) v' / M(q_new)`` (angular momentum
   of the cyclic yaw coordinate is conserved exactly).
4. Works are force × displacement (h v') per substep, so friction, brake and viscous work are ≤ 0
   at every substep by construction. The energy identity is closed by ``work_numerical_J``:
   the scheme's own dissipation (implicit Euler loses ½ M Δv²); if the O(h²) inertia-coupling
   error would ever *raise* T above T₀ + ΣW, the velocities are scaled down to match, so
   work_numerical_J ≤ 0 always and the plant can never gain energy.

Layout: the joints' solve is :mod:`bam_sim.joint_friction`, the ledger's type
:mod:`bam_sim.energy_ledger`. The per-step arithmetic is a set of laws (:mod:`bam_control.kernel`)
on plain floats and tuples: :func:`plant_substeps` (the substep loop, on locals; the revolute
joints' free solve inlined, calls per joint and substep cost ~5 % of an interpreted step,
``bench/plant_step.py``), the motor's saturation and lag, the substep count and the energy terms.
:class:`SimulatedBAM` keeps the state and calls them; the batch engine's kernel
(:mod:`bam_sim.plant_kernel`) calls the same functions compiled. Over 500 lines because the
state, the actuators, the sensors and the substep law stay together.

Noise: the linear Coulomb friction magnitude is F_c + w, with w band-limited (first-order low-pass
white noise) of stationary variance 5.47 N² (Table I), clipped so the capacity stays ≥ 0:
friction can only oppose motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.kernel import law
from bam_control.kinematics import Trig, _a, joint_inertias, joint_inertias_cos, jt_times_trig, trig
from bam_sim.brake import BrakeBank, brake_lag_step
from bam_sim.energy_ledger import EnergyLedger
from bam_sim.joint_friction import linear_karnopp, solve_linear_joint, solve_revolute_joint
from bam_sim.noise import BandLimitedNoise, ou_step
from bam_sim.params import PlantParams
from bam_sim.sensors import Encoders, ForceTorqueSensor

__all__ = [
    "PLANT_CONSTANTS",
    "SUBSTEP_STATE",
    "SimulatedBAM",
    "balance_potential",
    "grip_state",
    "kinetic_energy",
    "motor_command",
    "motor_lag_factor",
    "plant_substeps",
    "stop_potential",
    "substep_count",
]


def _vec(x: ArrayLike, n: int, name: str) -> list[float]:
    seq = None  # fast path for plain sequences and flat float arrays
    if isinstance(x, list | tuple):
        if len(x) == n:
            seq = x
    elif isinstance(x, np.ndarray) and x.shape == (n,) and x.dtype.kind in "fiu":
        seq = x.tolist()
    if seq is not None:
        try:
            out = [float(v) for v in seq]
        except (TypeError, ValueError):
            out = None
        if out is not None:
            tot = sum(out)
            # all finite ⇔ the sum is finite, unless it overflowed: then check one by one
            if tot - tot == 0.0 or all(math.isfinite(v) for v in out):
                return out
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {n} numbers, got {x!r}") from exc
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr.tolist()


PLANT_CONSTANTS = (
    "m_grip", "kb0", "kb1", "kb2", "fc0", "fc1", "fc_lin", "b0", "b1", "b2", "lo0", "lo1", "lo2",
    "hi0", "hi1", "hi2", "k0", "k1", "k2", "d0", "d1", "d2", "mg", "gmu0", "gmu1", "kappa", "km",
    "half_alpha", "static_ratio", "drag", "i0", "i1", "i2", "i3",
)  # fmt: skip
"""The fields of the plant's constants tuple (:meth:`SimulatedBAM.constants`; units of
:class:`~bam_sim.params.PlantParams`: per joint yaw, pitch, linear)."""

SUBSTEP_STATE = (
    "th", "ph", "r", "vth", "vph", "vr", "ct", "st", "cp", "sp", "motor_tau", "lv0", "lv1", "lv2",
    "w", "w_brakes", "w_friction", "w_motor", "w_gravity", "w_balance", "w_hand", "w_stops",
    "w_num",
)  # fmt: skip
"""The fields of the state tuple :func:`plant_substeps` steps (:meth:`SimulatedBAM.substep_state`):
q (rad, rad, m), q̇, (cos θ, sin θ, cos φ, sin φ) of q, the motor torque (N·m), the brakes' lagged
torques L (N·m), the friction noise w (N) and the ledger's works (J)."""


@law
def grip_state(
    th: float,
    ph: float,
    r: float,
    vth: float,
    vph: float,
    vr: float,
    ct: float,
    st: float,
    cp: float,
    sp: float,
) -> tuple[float, float, float, float, float, float]:
    """Grip position p = r e_r (m) and velocity ṗ = J q̇ (m/s) in ``bam_base`` of the joint
    state, given its trigonometry (:func:`bam_control.kinematics.grip_position`,
    :func:`~bam_control.kinematics.jacobian_times`, the same products)."""
    px, py, pz = _a(ct, st, cp, sp, r, 0.0, 0.0)
    vx, vy, vz = _a(ct, st, cp, sp, vr, r * cp * vth, r * vph)
    return px, py, pz, vx, vy, vz


@law
def substep_count(dt_s: float, max_substep_s: float) -> tuple[int, float]:
    """(n, h): ``n = ceil(dt / max_substep)`` substeps (≥ 1) of ``h = dt / n`` s per step."""
    n = max(1, math.ceil(dt_s / max_substep_s - 1e-9))
    return n, dt_s / n


@law
def motor_lag_factor(h_s: float, te_s: float) -> float:
    """1 − e^{−h/τ_e}: the motor torque's electrical lag over a substep (1 without lag)."""
    return 1.0 - math.exp(-h_s / te_s) if te_s > 0.0 else 1.0


@law
def motor_command(tau_nm: float, limit_nm: float) -> float:
    """The motor command (N·m) saturated at ±``limit_nm``: min(max(τ, −lim), lim)."""
    tau_cmd = -limit_nm if -limit_nm > tau_nm else tau_nm
    if limit_nm < tau_cmd:
        tau_cmd = limit_nm
    return tau_cmd


@law
def kinetic_energy(P: Any, S: Any) -> float:
    """½ q̇ᵀ M(q) q̇ (J) of the state ``S`` (:data:`SUBSTEP_STATE`) of the plant ``P``."""
    m0, m1, m2 = joint_inertias_cos(S[8], S[2], P[30], P[31], P[32], P[33])
    v0, v1, v2 = S[3], S[4], S[5]
    return 0.5 * (m0 * v0 * v0 + m1 * v1 * v1 + m2 * v2 * v2)


@law
def _stop_energy(q: float, lo: float, hi: float, k: float) -> float:
    """½ k pen² of one joint's end-stop penetration pen = max(lo − q, q − hi, 0) (J)."""
    pen = lo - q  # without the builtins
    above = q - hi
    if above > pen:
        pen = above
    if pen < 0.0:
        pen = 0.0
    return 0.5 * k * pen * pen


@law
def stop_potential(P: Any, S: Any) -> float:
    """Energy stored in the end-stop springs (J)."""
    e = 0.0
    e += _stop_energy(S[0], P[10], P[13], P[16])
    e += _stop_energy(S[1], P[11], P[14], P[17])
    e += _stop_energy(S[2], P[12], P[15], P[18])
    return e


@law
def balance_potential(P: Any, S: Any) -> float:
    """V_b(q) = g (μ0 + μ1 r) sin φ + ½ κ φ² of the pitch balancer's residual (J)."""
    ph, r = S[1], S[2]
    return (P[23] + P[24] * r) * math.sin(ph) + 0.5 * P[25] * ph * ph


@law(inline=True)
def plant_substeps(
    P: Any,
    S: Any,
    n: int,
    h: float,
    fx: float,
    fy: float,
    fz: float,
    tau_cmd: float,
    motor_alpha: float,
    brake_lag: float,
    tg0: float,
    tg1: float,
    tg2: float,
    noise_a: float,
    noise_b: float,
    xi: Any,
    xi_idx: int,
) -> Any:
    """``n`` physics substeps of ``h`` s (module docstring, steps 1-4): the new state tuple.

    ``P``: the plant's constants (:data:`PLANT_CONSTANTS`), ``S`` its state
    (:data:`SUBSTEP_STATE`); the hand force (``fx``, ``fy``, ``fz``) N (``bam_base``) and the
    saturated motor command ``tau_cmd`` N·m are held; ``motor_alpha``, ``brake_lag``: the
    actuators' lag factors over h; ``tg0``..``tg2``: the brakes' targets T* (N·m); the friction
    noise steps with (``noise_a``, ``noise_b``) (:func:`~bam_sim.noise.ou_step`) on the normals
    ``xi[xi_idx]``, .., ``xi[xi_idx + n − 1]``. Suffixes 0, 1, 2 are the joints yaw, pitch,
    linear."""
    (
        m_grip, kb0, kb1, kb2, fc0, fc1, fc_lin, b0, b1, b2, lo0, lo1, lo2, hi0, hi1, hi2,
        k0, k1, k2, d0, d1, d2, mg, gmu0, gmu1, kappa, km, half_alpha, static_ratio, drag,
        i0, i1, i2, i3,
    ) = P  # fmt: skip
    (
        th, ph, r, vth, vph, vr, ct, st, cp, sp, motor_tau, lv0, lv1, lv2, w,
        w_brakes, w_friction, w_motor, w_gravity, w_balance, w_hand, w_stops, w_num,
    ) = S  # fmt: skip
    neg_mg, neg_gmu1 = -mg, -gmu1
    viscous_h0, viscous_h1, viscous_h2 = h * b0, h * b1, h * b2  # h·b in every substep
    Mth, Mph, Mr = joint_inertias_cos(cp, r, i0, i1, i2, i3)
    for s in range(n):
        cos_ph, sin_ph = cp, sp
        ke_start = 0.5 * (Mth * vth * vth + Mph * vph * vph + Mr * vr * vr)

        # actuators and noise over this substep
        motor_tau += (tau_cmd - motor_tau) * motor_alpha
        f_motor = motor_tau / km
        lv0 = brake_lag_step(lv0, tg0, brake_lag)  # the brakes' lag
        lv1 = brake_lag_step(lv1, tg1, brake_lag)
        lv2 = brake_lag_step(lv2, tg2, brake_lag)
        brake0 = (drag + lv0) / kb0  # brake capacities in joint units (N·m, N·m, N)
        brake1 = (drag + lv1) / kb1
        brake2 = (drag + lv2) / kb2
        w = ou_step(noise_a, noise_b, w, xi[xi_idx + s])
        coulomb_lin = fc_lin + w  # F_c + w, clipped: friction only opposes
        if coulomb_lin < 0.0:
            coulomb_lin = 0.0

        # generalized forces without friction: hand (Jᵀ f), gravity along r, the balancer's
        # residual −∇V_b, motor, ∂T/∂q
        hand0, hand1, hand2 = jt_times_trig(ct, st, cp, sp, r, fx, fy, fz)
        grav2 = neg_mg * sin_ph
        bal1 = -(gmu0 + gmu1 * r) * cos_ph - kappa * ph
        bal2 = neg_gmu1 * sin_ph
        dT1 = -(m_grip * r * r) * cos_ph * sin_ph * vth * vth
        dT2 = m_grip * r * (cos_ph * cos_ph * vth * vth + vph * vph)

        # implicit friction, brakes and end stops per joint (bam_sim.joint_friction). Yaw and
        # pitch: revolute_karnopp's free solve inlined (the same arithmetic; the calls cost
        # ~5 % of a step, bench/plant_step.py), solve_revolute_joint only when the free step
        # would end beyond a limit; test/sim/test_plant_reference.py covers both copies
        cap0 = fc0 + brake0
        imp0 = Mth * vth + h * hand0
        cap_impulse = h * cap0
        if imp0 > cap_impulse:
            v0, f0 = (imp0 - cap_impulse) / (Mth + viscous_h0), -cap0
        elif imp0 < -cap_impulse:
            v0, f0 = (imp0 + cap_impulse) / (Mth + viscous_h0), cap0
        else:
            v0, f0 = 0.0, -imp0 / h
        stop0 = 0.0
        q_end = th + h * v0
        if q_end < lo0 or q_end > hi0:
            v0, f0, stop0 = solve_revolute_joint(Mth, imp0, h, b0, cap0, th, lo0, hi0, k0, d0)
        cap1 = fc1 + brake1
        imp1 = Mph * vph + h * (hand1 + bal1 + dT1)
        cap_impulse = h * cap1
        if imp1 > cap_impulse:
            v1, f1 = (imp1 - cap_impulse) / (Mph + viscous_h1), -cap1
        elif imp1 < -cap_impulse:
            v1, f1 = (imp1 + cap_impulse) / (Mph + viscous_h1), cap1
        else:
            v1, f1 = 0.0, -imp1 / h
        stop1 = 0.0
        q_end = ph + h * v1
        if q_end < lo1 or q_end > hi1:
            v1, f1, stop1 = solve_revolute_joint(Mph, imp1, h, b1, cap1, ph, lo1, hi1, k1, d1)
        imp2 = Mr * vr + h * (hand2 + grav2 + bal2 + f_motor + dT2)
        v2, f2, fb2 = linear_karnopp(
            imp2, Mr + viscous_h2, h, coulomb_lin, brake2, half_alpha, vr, static_ratio
        )
        stop2 = 0.0
        q_end = r + h * v2
        if q_end < lo2 or q_end > hi2:
            v2, f2, fb2, stop2 = solve_linear_joint(
                Mr, imp2, h, b2, coulomb_lin, brake2, half_alpha, vr, static_ratio, r, lo2,
                hi2, k2, d2,
            )  # fmt: skip

        # works = force · displacement (h v'); a revolute brake's share of the capacity
        dq0, dq1, dq2 = h * v0, h * v1, h * v2
        wb = wf = 0.0
        if dq0 != 0.0:
            share = brake0 / cap0 if cap0 > 0.0 else 0.0
            wb += f0 * share * dq0
            wf += (f0 * (1.0 - share) - b0 * v0) * dq0
        if dq1 != 0.0:
            share = brake1 / cap1 if cap1 > 0.0 else 0.0
            wb += f1 * share * dq1
            wf += (f1 * (1.0 - share) - b1 * v1) * dq1
        if dq2 != 0.0:
            wb += fb2 * dq2
            wf += (f2 - b2 * v2) * dq2
        wm = f_motor * dq2
        wg = grav2 * dq2
        wbal = bal1 * dq1 + bal2 * dq2
        wh = hand0 * dq0 + hand1 * dq1 + hand2 * dq2
        ws = stop0 * dq0 + stop1 * dq1 + stop2 * dq2
        w_brakes += wb
        w_friction += wf
        w_motor += wm
        w_gravity += wg
        w_balance += wbal
        w_hand += wh
        w_stops += ws

        # drift, keeping the momenta p = M(q_old) v'
        p0, p1, p2 = Mth * v0, Mph * v1, Mr * v2
        th += dq0
        ph += dq1
        r += dq2
        ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
        Mth, Mph, Mr = joint_inertias_cos(cp, r, i0, i1, i2, i3)
        v0, v1, v2 = p0 / Mth, p1 / Mph, p2 / Mr
        ke_end = 0.5 * (p0 * v0 + p1 * v1 + p2 * v2)
        allowed = ke_start + wb + wf + wm + wg + wbal + wh + ws
        if ke_end > allowed:  # the energy cap (module docstring, step 4)
            scale = math.sqrt(allowed / ke_end) if allowed > 0.0 else 0.0
            v0 *= scale
            v1 *= scale
            v2 *= scale
            ke_end = 0.5 * (Mth * v0 * v0 + Mph * v1 * v1 + Mr * v2 * v2)
        w_num += ke_end - allowed
        vth, vph, vr = v0, v1, v2
    return (
        th, ph, r, vth, vph, vr, ct, st, cp, sp, motor_tau, lv0, lv1, lv2, w,
        w_brakes, w_friction, w_motor, w_gravity, w_balance, w_hand, w_stops, w_num,
    )  # fmt: skip


class SimulatedBAM:
    """The simulated Brake Actuated Manipulator (true state, actuators, sensors, energy ledger).

    ``step(dt, actuator_cmd, f_hand_base)`` advances by ``dt`` seconds with internal substeps.
    ``actuator_cmd`` = (brake coil currents yaw, pitch, linear ≥ 0 A; motor shaft torque N·m
    signed): the brakes are driven by current (:mod:`bam_sim.brake`: the truth of current →
    torque), the motor by its torque loop (ARCHITECTURE.md); ``f_hand_base`` is the hand's
    force on the grip (N, ``bam_base``), held constant over the step. Deterministic for a given
    ``seed`` (separate streams for the friction noise and the F/T noise, so reading sensors
    never changes the physics). ``q0`` (rad, rad, m; default ``params.q0``) and ``qd0``
    (rad/s, rad/s, m/s; default 0) set the initial state.
    """

    def __init__(
        self,
        params: PlantParams,
        seed: int,
        q0: ArrayLike | None = None,
        qd0: ArrayLike | None = None,
    ) -> None:
        self.params = params
        p = params
        q_init = _vec(p.q0 if q0 is None else q0, 3, "q0")
        self._q: list[float] = q_init
        self._cs: Trig = trig(q_init[0], q_init[1])  # the trigonometry of _q, kept with it
        self._v: list[float] = [0.0, 0.0, 0.0] if qd0 is None else _vec(qd0, 3, "qd0")
        self._t = 0.0
        self.reseed(seed)
        self._brakes = BrakeBank(p.brake)
        self._encoders = Encoders(p.sensors)
        self._fh = (0.0, 0.0, 0.0)
        self._motor_tau = 0.0  # actual motor shaft torque (N·m) after the electrical lag
        self._motor_h = -1.0
        self._motor_alpha = 1.0
        self._step_dt = -1.0
        self._step_nh = (1, 1.0)
        self._step_p: PlantParams | None = None
        self._w_motor = self._w_brakes = self._w_friction = 0.0
        self._w_gravity = self._w_hand = self._w_stops = self._w_num = 0.0
        self._w_balance = 0.0
        self._inertia = (
            p.yaw_inertia0_kgm2,
            p.pitch_inertia0_kgm2,
            p.moving_mass_kg,
            p.linear_mass_kg,
        )
        # per-joint constants as plain floats (speed: the substep runs in pure Python)
        self._kb = [float(x) for x in p.brake.kb]
        self._fc = [float(x) for x in p.coulomb_friction]
        self._b = [float(x) for x in p.viscous_friction]
        self._lo = [float(x) for x in p.q_min]
        self._hi = [float(x) for x in p.q_max]
        self._ks = [float(x) for x in p.stop_stiffness]
        self._ds = [float(x) for x in p.stop_damping]
        self._mm = p.moving_mass_kg
        self._ml = p.linear_mass_kg
        self._mg = p.linear_mass_kg * p.gravity_mps2
        self._gmu0 = p.gravity_mps2 * p.pitch_balance_moment_kgm
        self._gmu1 = p.gravity_mps2 * p.pitch_balance_mass_kg
        self._kappa = p.pitch_balance_stiffness_Nmprad
        self._km = p.motor.km_m
        self._half_alpha = 0.5 * p.friction_alpha_spm
        self._static_ratio = p.linear_static_friction_ratio
        self._P: tuple[float, ...] = tuple(
            float(x)
            for x in (
                self._mm, *self._kb, *self._fc, *self._b, *self._lo, *self._hi, *self._ks,
                *self._ds, self._mg, self._gmu0, self._gmu1, self._kappa, self._km,
                self._half_alpha, self._static_ratio, p.brake.residual_drag_nm, *self._inertia,
            )
        )  # fmt: skip
        self._ke0 = self.kinetic_energy_J()
        self._vb0 = self.balance_potential_abs_J()

    # ------------------------------------------------------------------ state
    @property
    def q(self) -> NDArray[np.float64]:
        """True joint positions (rad, rad, m)."""
        return np.array(self._q)

    @property
    def qd(self) -> NDArray[np.float64]:
        """True joint velocities (rad/s, rad/s, m/s)."""
        return np.array(self._v)

    def q_list(self) -> list[float]:
        """:attr:`q` as a list of three floats (the batch loop's path): a fresh list after every
        :meth:`step`, never changed by the plant afterwards, so it may be kept (read-only)."""
        return self._q

    def qd_list(self) -> list[float]:
        """:attr:`qd` as a list of three floats, fresh after every :meth:`step` (as
        :meth:`q_list`)."""
        return self._v

    @property
    def t(self) -> float:
        """Simulated time since construction (s)."""
        return self._t

    def mass_matrix(self) -> NDArray[np.float64]:
        """Diagonal mass matrix M(q) (kg·m², kg·m², kg) as a (3, 3) array."""
        return np.diag(joint_inertias(self._q[1], self._q[2], *self._inertia))

    def reseed(self, seed: int) -> None:
        """Restart the random streams from ``seed`` as at construction: the friction noise w (its
        state too) and the F/T noise. The state, the brakes and the ledger go on. A study's
        trial then meets the noise a batch trial of the same seed meets from its t = 0
        (:meth:`bam_sim.backend.SimBackend.follow_target`)."""
        p = self.params
        ss_fric, ss_sensor = np.random.SeedSequence(int(seed)).spawn(2)
        self._noise = BandLimitedNoise(
            math.sqrt(p.linear_friction_noise_var_N2),
            p.linear_friction_noise_cutoff_hz,
            np.random.default_rng(ss_fric),
        )
        self._ft = ForceTorqueSensor(p.sensors, np.random.default_rng(ss_sensor))

    def kinetic_energy_J(self) -> float:
        """Kinetic energy ½ q̇ᵀ M(q) q̇ (J; :func:`kinetic_energy`)."""
        return kinetic_energy(self._P, self.substep_state())

    def stop_potential_J(self) -> float:
        """Energy stored in the end-stop springs (J; :func:`stop_potential`)."""
        return stop_potential(self._P, self.substep_state())

    def balance_potential_abs_J(self) -> float:
        """V_b(q) of the pitch balancer's residual (J; :func:`balance_potential`)."""
        return balance_potential(self._P, self.substep_state())

    def energy(self) -> EnergyLedger:
        """Snapshot of the energy ledger (J)."""
        return EnergyLedger(
            kinetic_J=self.kinetic_energy_J(),
            kinetic0_J=self._ke0,
            work_motor_J=self._w_motor,
            work_brakes_J=self._w_brakes,
            work_friction_J=self._w_friction,
            work_gravity_J=self._w_gravity,
            work_balance_J=self._w_balance,
            work_hand_J=self._w_hand,
            work_end_stops_J=self._w_stops,
            work_numerical_J=self._w_num,
            stop_potential_J=self.stop_potential_J(),
            balance_potential_J=self.balance_potential_abs_J() - self._vb0,
        )

    def grip_position(self) -> NDArray[np.float64]:
        """Grip position p(q) = r e_r in ``bam_base`` (m)."""
        return np.array(self._grip_pv()[:3])

    def grip_velocity(self) -> NDArray[np.float64]:
        """Grip velocity ṗ = J(q) q̇ in ``bam_base`` (m/s)."""
        return np.array(self._grip_pv()[3:])

    # ------------------------------------------------------------------ sensors
    def encoders(self) -> NDArray[np.float64]:
        """Quantized joint positions (rad, rad, m), as the encoders report them."""
        return np.array(self._encoders.read(self._q))

    def encoders_list(self) -> list[float]:
        """:meth:`encoders` as three floats (the simulated driver's 1 kHz path)."""
        return self._encoders.read(self._q)

    def ft_reading(self) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """ATI Mini45 reading: (f_u (3,) N in ``bam_ft_sensor``, torque (3,) N·m, saturated).

        f_u = Aᵀ f_hand of the hand force applied during the last step, plus noise,
        quantization and range clipping (see :mod:`bam_sim.sensors`)."""
        force, torque, saturated = self.ft_reading_list()
        return np.array(force), np.array(torque), saturated

    def ft_reading_list(self) -> tuple[list[float], list[float], bool]:
        """:meth:`ft_reading` with lists of floats (the simulated driver's 1 kHz path)."""
        fx, fy, fz = self._fh
        return self._ft.read(self._q[0], self._q[1], fx, fy, fz, self._cs)

    def _grip_pv(self) -> tuple[float, float, float, float, float, float]:
        """Grip position and velocity as six floats (the operator model's input)."""
        th, ph, r = self._q
        vth, vph, vr = self._v
        ct, st, cp, sp = self._cs
        return grip_state(th, ph, r, vth, vph, vr, ct, st, cp, sp)

    def _currents_list(self) -> list[float]:
        """:meth:`actuator_currents` as a list of floats (same values)."""
        c = self._brakes.currents_A
        return [c[0], c[1], c[2], self._motor_tau / self.params.motor.torque_constant_NmpA]

    def actuator_currents(self) -> NDArray[np.float64]:
        """(4,) A: brake coil currents (yaw, pitch, linear) and the motor current τ/kt."""
        out = np.empty(4)
        out[:3] = self._brakes.coil_currents_A()
        out[3] = self._motor_tau / self.params.motor.torque_constant_NmpA
        return out

    def brake_capacities_nm(self) -> NDArray[np.float64]:
        """Present brake friction capacities at the brake shafts (N·m), (3,)."""
        return self._brakes.capacities_nm()

    @property
    def motor_torque_nm(self) -> float:
        """Actual motor shaft torque after saturation and the electrical lag (N·m)."""
        return self._motor_tau

    @property
    def friction_noise_N(self) -> float:
        """Present value of the linear friction-magnitude noise w (N)."""
        return self._noise.value

    # ------------------------------------------------------------------ stepping
    def step(
        self,
        dt: float,
        actuator_cmd: Sequence[float] | ArrayLike,
        f_hand_base: Sequence[float] | ArrayLike,
    ) -> None:
        """Advance the true state by ``dt`` (s) with zero-order-hold inputs.

        Raises ValueError on a non-finite or non-positive ``dt``, a malformed or non-finite
        command or hand force, or a negative brake current (A ≥ 0). The motor command is
        saturated at ``motor.torque_limit_nm`` and brake currents at ``brake.rated_current_A``
        (device limits)."""
        if not (type(dt) is float and 0.0 < dt < math.inf) and not (
            isinstance(dt, int | float) and math.isfinite(dt) and dt > 0.0
        ):
            raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
        # fast paths (the batch loop's lists and tuples of floats), else _vec converts and checks
        ok = False
        if type(actuator_cmd) is list and len(actuator_cmd) == 4:
            c0, c1, c2, c3 = actuator_cmd
            if type(c0) is float and type(c1) is float and type(c2) is float and type(c3) is float:
                tot = c0 + c1 + c2 + c3
                ok = tot - tot == 0.0
        if not ok:
            c0, c1, c2, c3 = _vec(actuator_cmd, 4, "actuator_cmd")
        if c0 < 0.0 or c1 < 0.0 or c2 < 0.0:
            raise ValueError(f"brake currents must be >= 0 A, got {[c0, c1, c2]}")
        ok = False
        if (type(f_hand_base) is tuple or type(f_hand_base) is list) and len(f_hand_base) == 3:
            fx, fy, fz = f_hand_base
            if type(fx) is float and type(fy) is float and type(fz) is float:
                tot = fx + fy + fz
                ok = tot - tot == 0.0
        if not ok:
            fx, fy, fz = _vec(f_hand_base, 3, "f_hand_base")
        self._fh = (fx, fy, fz)
        self._brakes.set_current(c0, c1, c2)
        tau_cmd = motor_command(c3, self.params.motor.torque_limit_nm)
        if dt == self._step_dt and self.params is self._step_p:  # cached for this dt
            n, h = self._step_nh
        else:
            n, h = substep_count(dt, self.params.max_substep_s)
            self._step_dt, self._step_nh, self._step_p = dt, (n, h), self.params
        if h != self._motor_h:
            self._motor_h = h
            self._motor_alpha = motor_lag_factor(h, self.params.motor.electrical_time_constant_s)
        self._substeps(n, h, fx, fy, fz, tau_cmd)
        self._t += dt

    def _substeps(self, n: int, h: float, fx: float, fy: float, fz: float, tau_cmd: float) -> None:
        """``n`` physics substeps of ``h`` s (:func:`plant_substeps`) with the hand force
        (``fx``, ``fy``, ``fz``) N and the motor command ``tau_cmd`` N·m held: the friction
        noise's next ``n`` normals drawn, the state packed into a tuple and stored back."""
        brakes = self._brakes
        noise = self._noise
        noise_a, noise_b = noise.coefficients(h)
        normal = noise.normal
        xi = [normal() for _ in range(n)]
        tg0, tg1, tg2 = brakes.targets_nm
        S = plant_substeps(
            self._P, self.substep_state(), n, h, fx, fy, fz, tau_cmd, self._motor_alpha,
            brakes.lag_factor(h), tg0, tg1, tg2, noise_a, noise_b, xi, 0,
        )  # fmt: skip
        self.load_substep_state(S)

    def substep_state(self) -> tuple[float, ...]:
        """The state :func:`plant_substeps` steps, as a tuple (:data:`SUBSTEP_STATE`)."""
        lv = self._brakes.levels_nm
        return (
            *self._q, *self._v, *self._cs, self._motor_tau, lv[0], lv[1], lv[2], self._noise.value,
            self._w_brakes, self._w_friction, self._w_motor, self._w_gravity, self._w_balance,
            self._w_hand, self._w_stops, self._w_num,
        )  # fmt: skip

    def load_substep_state(self, S: Sequence[float]) -> None:
        """Store a :data:`SUBSTEP_STATE` tuple (the inverse of :meth:`substep_state`)."""
        (
            th, ph, r, vth, vph, vr, ct, st, cp, sp, self._motor_tau, lv0, lv1, lv2,
            self._noise.value, self._w_brakes, self._w_friction, self._w_motor, self._w_gravity,
            self._w_balance, self._w_hand, self._w_stops, self._w_num,
        ) = S  # fmt: skip
        self._q = [th, ph, r]
        self._v = [vth, vph, vr]
        self._cs = (ct, st, cp, sp)
        levels = self._brakes.levels_nm
        levels[0], levels[1], levels[2] = lv0, lv1, lv2

    @property
    def constants(self) -> tuple[float, ...]:
        """The constants tuple of :func:`plant_substeps` (:data:`PLANT_CONSTANTS`)."""
        return self._P
