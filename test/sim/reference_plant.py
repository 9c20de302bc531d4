"""A plain reference of the simulated BAM's physics, for differential tests (test support only).

Written from the paper (Sec. 2: spherical arm, friction model (1), MR brakes and the linear
motor) and from the documented scheme of :mod:`bam_sim.plant` (its module docstring), not from
the fast code: numpy vectors and matrices where the physics has them (M(q), J(q), Jᵀ f), a
bisection for the sliding root of model (1), the brakes' hysteresis and static curve and the
friction noise re-derived from the docstrings of :mod:`bam_sim.brake` and :mod:`bam_sim.noise`.
Nothing here is fast and nothing is shared with the plant except the parameter dataclasses.

One substep of h seconds (:func:`reference_substep`), in the documented order:

1. actuators: the motor torque's first-order lag ``τ ← τ + (τ_cmd − τ)(1 − e^{−h/τ_e})``, the
   brakes' lag ``L ← L + (T* − L)(1 − e^{−h/τ_b})`` (capacity ``(drag + L)/Kb`` in joint
   units), the friction noise ``w ← a w + σ √(1 − a²) ξ``, ``a = e^{−2π f_c h}``;
2. the impulse of every force but friction and the end stops over h at the substep's start,
   ``P = M(q) q̇ + h (∂T/∂q + Jᵀ f_hand + Q_gravity + Q_balancer + Q_motor)``;
3. per joint, the implicit friction solve (viscous b implicit; Coulomb + brake a capacity with
   Karnopp's stick test; the linear axis' sliding Coulomb term ``(F_c + w) tanh(α|v'|/2)``,
   model (1), at the new velocity), then the end stop's implicit spring (and damper, if already
   in contact) when the free solve would end beyond a limit, kept only if it pushes;
4. works as force × displacement h v'; drift with the momenta kept; the energy cap.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from bam_sim.params import BrakeParams, PlantParams

STICK_BAND_MPS = 1e-3
"""The linear axis' Karnopp dead band (m/s), plant module docstring."""

Array = NDArray[np.float64]
FreeSolve = Callable[[float, float], tuple[float, ...]]
"""A joint's friction solve without end stop: (impulse P, K = M + h b) -> (v', f_coulomb[,
f_brake])."""


# --------------------------------------------------------------------------- kinematics
def mass_matrix(p: PlantParams, q: Array) -> Array:
    """M(q) = diag(I_θ0 + m (r cos φ)², I_φ0 + m r², m_lin) (kg·m², kg·m², kg)."""
    _, phi, r = q
    m = p.moving_mass_kg
    return np.diag(
        [
            p.yaw_inertia0_kgm2 + m * (r * np.cos(phi)) ** 2,
            p.pitch_inertia0_kgm2 + m * r**2,
            p.linear_mass_kg,
        ]
    )


def jacobian(q: Array) -> Array:
    """J(q) = [r cos φ e_θ | r e_φ | e_r] (ARCHITECTURE.md, "Coordinates")."""
    th, phi, r = q
    e_r = np.array([np.cos(phi) * np.cos(th), np.cos(phi) * np.sin(th), np.sin(phi)])
    e_th = np.array([-np.sin(th), np.cos(th), 0.0])
    e_phi = np.array([-np.sin(phi) * np.cos(th), -np.sin(phi) * np.sin(th), np.cos(phi)])
    return np.column_stack([r * np.cos(phi) * e_th, r * e_phi, e_r])


def kinetic_energy(p: PlantParams, q: Array, v: Array) -> float:
    """T = ½ q̇ᵀ M(q) q̇ (J)."""
    return float(0.5 * v @ mass_matrix(p, q) @ v)


def dT_dq(p: PlantParams, q: Array, v: Array) -> Array:
    """∂T/∂q (N·m, N·m, N): 0 for the cyclic yaw, −m r² cos φ sin φ θ̇², m r (cos²φ θ̇² + φ̇²)."""
    _, phi, r = q
    m = p.moving_mass_kg
    return np.array(
        [
            0.0,
            -m * r**2 * np.cos(phi) * np.sin(phi) * v[0] ** 2,
            m * r * (np.cos(phi) ** 2 * v[0] ** 2 + v[1] ** 2),
        ]
    )


def balancer_potential(p: PlantParams, q: Array) -> float:
    """V_b(φ, r) = g (μ0 + μ1 r) sin φ + ½ κ φ² (J), the pitch balancer's residual."""
    _, phi, r = q
    g = p.gravity_mps2
    mu0, mu1 = p.pitch_balance_moment_kgm, p.pitch_balance_mass_kg
    kappa = p.pitch_balance_stiffness_Nmprad
    return float(g * (mu0 + mu1 * r) * np.sin(phi) + 0.5 * kappa * phi**2)


def balancer_force(p: PlantParams, q: Array) -> Array:
    """Q_b = −∇V_b: (0, −g (μ0 + μ1 r) cos φ − κ φ, −g μ1 sin φ)."""
    _, phi, r = q
    g = p.gravity_mps2
    mu0, mu1 = p.pitch_balance_moment_kgm, p.pitch_balance_mass_kg
    return np.array(
        [
            0.0,
            -g * (mu0 + mu1 * r) * np.cos(phi) - p.pitch_balance_stiffness_Nmprad * phi,
            -g * mu1 * np.sin(phi),
        ]
    )


def gravity_force(p: PlantParams, q: Array) -> Array:
    """Gravity along r only (the balancer holds pitch): (0, 0, −m_lin g sin φ)."""
    return np.array([0.0, 0.0, -p.linear_mass_kg * p.gravity_mps2 * np.sin(q[1])])


def stop_potential(p: PlantParams, q: Array) -> float:
    """Energy in the end-stop springs, Σ ½ k penetration² (J)."""
    pen = np.maximum(np.maximum(np.array(p.q_min) - q, q - np.array(p.q_max)), 0.0)
    return float(np.sum(0.5 * np.array(p.stop_stiffness) * pen**2))


# --------------------------------------------------------------------------- brakes
def brake_static_curve(b: BrakeParams, x: float, scale: float) -> float:
    """T*(x) = σ (T_sat − drag) tanh(k s(x) / (T_sat − drag)), s the smooth threshold (N·m)."""
    w, i_th = b.knee_width_A, b.threshold_current_A
    s = w * np.logaddexp(0.0, (x - i_th) / w) - w * np.logaddexp(0.0, -i_th / w)
    span = b.saturation_torque_nm - b.residual_drag_nm
    return float(scale * span * np.tanh(b.torque_per_amp_NmpA * s / span))


@dataclass
class ReferenceBrakes:
    """Three brakes: amplifier clamp, Prandtl–Ishlinskii plays, static curve, first-order lag."""

    params: BrakeParams
    plays: Array = field(init=False)
    targets_nm: Array = field(init=False)
    levels_nm: Array = field(init=False)

    def __post_init__(self) -> None:
        self.plays = np.zeros((3, self.params.hysteresis_plays))
        self.targets_nm = np.zeros(3)
        self.levels_nm = np.zeros(3)

    def set_current(self, currents_A: Array) -> None:
        b = self.params
        n = b.hysteresis_plays
        radii = b.hysteresis_A * np.arange(1, n + 1) / (n + 1)
        for j, i in enumerate(np.minimum(currents_A, b.rated_current_A)):
            self.plays[j] = np.maximum(np.clip(self.plays[j], i - radii, i + radii), 0.0)
            self.targets_nm[j] = brake_static_curve(
                b, float(np.mean(self.plays[j])), b.torque_scale[j]
            )

    def advance(self, h: float) -> None:
        lag = 1.0 - math.exp(-h / self.params.time_constant_s)
        self.levels_nm = self.levels_nm + (self.targets_nm - self.levels_nm) * lag

    def capacities_nm(self) -> Array:
        """drag + L at the brake shafts (N·m)."""
        return self.params.residual_drag_nm + self.levels_nm


# --------------------------------------------------------------------------- joint solves
@dataclass(frozen=True)
class JointResult:
    """One joint's substep: new velocity, Coulomb (+ brake) force, brake force, stop force."""

    v: float
    coulomb: float
    """Friction force of the Coulomb capacity (revolute: friction and brake together)."""
    brake: float
    """The brake's own force (linear axis only; the revolute brake is a share of ``coulomb``)."""
    stop: float


def revolute_karnopp(P: float, K: float, h: float, C: float) -> tuple[float, float]:
    """Karnopp friction of capacity C ≥ 0 on ``K v' = P + h f``: stick (v' = 0, f = −P/h) when
    |P| ≤ h C, else slide with f = −C sign P."""
    if abs(P) <= h * C:
        return 0.0, -P / h
    f = -C if P > 0.0 else C
    return (P + h * f) / K, f


def sliding_speed_exact(P_abs: float, K: float, h: float, Cs: float, Cb: float, a: float) -> float:
    """The root u ≥ 0 of ``g(u) = K u + h (Cs tanh(a u) + Cb) − |P|`` by bisection to the last
    bit (g is increasing); 0 when the constant part h Cb already absorbs |P|."""
    if P_abs <= h * Cb:
        return 0.0
    lo, hi = 0.0, P_abs / K  # g(lo) < 0 <= g(hi)
    while True:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            return hi
        if K * mid + h * (Cs * math.tanh(a * mid) + Cb) < P_abs:
            lo = mid
        else:
            hi = mid


def _sech(x: float) -> float:
    """sech x = 1 / cosh x, 0 where cosh x overflows a float (|x| > 710; sech x < 1e-308)."""
    return 0.0 if abs(x) > 700.0 else 1.0 / math.cosh(x)


def sliding_speed_newton(
    P_abs: float, K: float, h: float, Cs: float, Cb: float, a: float, s: float
) -> float:
    """The plant's documented approximation of the same root (:func:`bam_sim.joint_friction.
    linear_karnopp`): Newton's method from ``max((|P| − h (s Cs + Cb))/K, 0)``, ending at the
    first step that does not rise by 1e-15 (1 + u) (at most 30 steps), clipped at 0."""
    if P_abs <= h * Cb:
        return 0.0
    u = max((P_abs - h * (s * Cs + Cb)) / K, 0.0)
    for _ in range(30):
        g = K * u + h * (Cs * math.tanh(a * u) + Cb) - P_abs
        dg = K + h * Cs * a * _sech(a * u) ** 2
        step = -g / dg
        u += step
        if step < 1e-15 * (1.0 + u):
            break
    return max(u, 0.0)


def linear_karnopp(
    P: float,
    K: float,
    h: float,
    Cs: float,
    Cb: float,
    a: float,
    v_prev: float,
    s: float,
    exact_root: bool = False,
) -> tuple[float, float, float]:
    """Model (1) with Karnopp's stick test: (v', Coulomb force, brake force); the sliding speed
    by the plant's Newton rule or, with ``exact_root``, to the last bit."""
    static = h * (s * Cs + Cb)
    reverses = v_prev * P <= 0.0
    in_band = abs(v_prev) < STICK_BAND_MPS
    if abs(P) <= static and (reverses or in_band):
        return 0.0, -P / h, 0.0
    if exact_root:
        u = sliding_speed_exact(abs(P), K, h, Cs, Cb, a)
    else:
        u = sliding_speed_newton(abs(P), K, h, Cs, Cb, a, s)
    if u < STICK_BAND_MPS and abs(P) <= static:
        return 0.0, -P / h, 0.0
    sign = 1.0 if P > 0.0 else -1.0
    return sign * u, -sign * Cs * math.tanh(a * u), -sign * Cb


def solve_joint(
    free_solve: FreeSolve,
    P: float,
    M: float,
    b: float,
    h: float,
    q: float,
    lo: float,
    hi: float,
    k: float,
    d: float,
) -> JointResult:
    """Friction solve ``free_solve(P, K) -> (v', f_coulomb[, f_brake])`` with K = M + h b; then
    the end stop if the free step would end beyond [lo, hi]: stop force on the end-of-substep
    penetration ``F = k (lo − q − h v') − d v'`` (damper only if in contact at the start; mirror
    at hi), kept only if it pushes the joint back."""
    K = M + h * b
    out = free_solve(P, K)
    v = out[0]
    q_end = q + h * v
    for limit, side in ((lo, 1.0), (hi, -1.0)):
        beyond = side * (limit - q_end) > 0.0
        if not beyond:
            continue
        pen0 = side * (limit - q)  # penetration at the start of the substep
        D = k * h + (d if pen0 > 0.0 else 0.0)
        F0 = side * k * pen0
        trial = free_solve(P + h * F0, K + h * D)
        F = F0 - D * trial[0]
        if side * F >= 0.0:
            return JointResult(trial[0], trial[1], trial[2] if len(trial) > 2 else 0.0, F)
    return JointResult(v, out[1], out[2] if len(out) > 2 else 0.0, 0.0)


# --------------------------------------------------------------------------- the plant
@dataclass
class Works:
    """Works done on the arm since the start (J)."""

    motor: float = 0.0
    brakes: float = 0.0
    friction: float = 0.0
    gravity: float = 0.0
    balance: float = 0.0
    hand: float = 0.0
    end_stops: float = 0.0
    numerical: float = 0.0


class ReferencePlant:
    """The simulated BAM, plainly: ``step(dt, (i_yaw, i_pitch, i_lin A, τ_motor N·m), f_hand)``.

    The friction noise uses the first of the two streams ``SeedSequence(seed).spawn(2)`` (the F/T
    noise has the second); its k-th value uses the k-th standard normal of that stream."""

    def __init__(
        self,
        p: PlantParams,
        seed: int,
        q0: Array | None = None,
        qd0: Array | None = None,
        exact_root: bool = False,
    ) -> None:
        self.p = p
        self.exact_root = exact_root
        self.q = np.array(p.q0 if q0 is None else q0, dtype=float)
        self.v = np.zeros(3) if qd0 is None else np.array(qd0, dtype=float)
        self.brakes = ReferenceBrakes(p.brake)
        self.motor_tau_nm = 0.0
        self.works = Works()
        self.kinetic0_J = kinetic_energy(p, self.q, self.v)
        self.balance0_J = balancer_potential(p, self.q)
        self._rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(2)[0])
        self.noise_std_N = math.sqrt(p.linear_friction_noise_var_N2)
        self.noise_N = self.noise_std_N * float(self._rng.standard_normal())

    def step(self, dt: float, cmd: Array, f_hand: Array) -> None:
        p = self.p
        n = max(1, math.ceil(dt / p.max_substep_s - 1e-9))
        h = dt / n
        self.brakes.set_current(np.asarray(cmd[:3], dtype=float))
        lim = p.motor.torque_limit_nm
        tau_cmd = float(np.clip(cmd[3], -lim, lim))
        for _ in range(n):
            self.substep(h, np.asarray(f_hand, dtype=float), tau_cmd)

    def substep(self, h: float, f_hand: Array, tau_cmd: float) -> None:
        p, q, v = self.p, self.q, self.v
        # 1. actuators and noise over this substep
        te = p.motor.electrical_time_constant_s
        motor_lag = 1.0 - math.exp(-h / te) if te > 0.0 else 1.0
        self.motor_tau_nm += (tau_cmd - self.motor_tau_nm) * motor_lag
        f_motor = self.motor_tau_nm / p.motor.km_m
        self.brakes.advance(h)
        brake = self.brakes.capacities_nm() / np.array(p.brake.kb)  # joint units
        a = math.exp(-2.0 * math.pi * p.linear_friction_noise_cutoff_hz * h)
        xi = float(self._rng.standard_normal())
        self.noise_N = a * self.noise_N + self.noise_std_N * math.sqrt(1.0 - a * a) * xi
        coulomb = np.array(p.coulomb_friction)
        Cs = max(coulomb[2] + self.noise_N, 0.0)

        # 2. impulse of the non-friction forces
        M = mass_matrix(p, q)
        Q_hand = jacobian(q).T @ f_hand
        Q_grav = gravity_force(p, q)
        Q_bal = balancer_force(p, q)
        Q_motor = np.array([0.0, 0.0, f_motor])
        P = M @ v + h * (dT_dq(p, q, v) + Q_hand + Q_grav + Q_bal + Q_motor)

        # 3. friction and end stops per joint
        b = np.array(p.viscous_friction)
        a_half = 0.5 * p.friction_alpha_spm
        s = p.linear_static_friction_ratio
        solves: list[FreeSolve] = [
            lambda Pi, K: revolute_karnopp(Pi, K, h, coulomb[0] + brake[0]),
            lambda Pi, K: revolute_karnopp(Pi, K, h, coulomb[1] + brake[1]),
            lambda Pi, K: linear_karnopp(
                Pi, K, h, Cs, brake[2], a_half, float(v[2]), s, self.exact_root
            ),
        ]
        res = []
        for i in range(3):
            res.append(
                solve_joint(
                    solves[i],
                    float(P[i]),
                    float(M[i, i]),
                    float(b[i]),
                    h,
                    float(q[i]),
                    p.q_min[i],
                    p.q_max[i],
                    p.stop_stiffness[i],
                    p.stop_damping[i],
                )
            )
        v_new = np.array([r.v for r in res])
        dq = h * v_new

        # 4. works (force × displacement), drift keeping the momenta, energy cap
        w_brakes = w_friction = 0.0
        for i in range(2):
            C = coulomb[i] + brake[i]
            share = brake[i] / C if C > 0.0 else 0.0
            w_brakes += res[i].coulomb * share * dq[i]
            w_friction += (res[i].coulomb * (1.0 - share) - b[i] * v_new[i]) * dq[i]
        w_brakes += res[2].brake * dq[2]
        w_friction += (res[2].coulomb - b[2] * v_new[2]) * dq[2]
        works = {
            "brakes": w_brakes,
            "friction": w_friction,
            "motor": f_motor * dq[2],
            "gravity": Q_grav[2] * dq[2],
            "balance": float(Q_bal @ dq),
            "hand": float(Q_hand @ dq),
            "end_stops": float(np.array([r.stop for r in res]) @ dq),
        }
        allowed = kinetic_energy(p, q, v) + sum(works.values())
        momentum = M @ v_new
        q_new = q + dq
        v_next = np.linalg.solve(mass_matrix(p, q_new), momentum)
        ke = kinetic_energy(p, q_new, v_next)
        if ke > allowed:
            v_next = v_next * (math.sqrt(allowed / ke) if allowed > 0.0 else 0.0)
            ke = kinetic_energy(p, q_new, v_next)
        works["numerical"] = ke - allowed
        for name, w in works.items():
            setattr(self.works, name, getattr(self.works, name) + w)
        self.q, self.v = q_new, v_next

    def kinetic_energy_J(self) -> float:
        return kinetic_energy(self.p, self.q, self.v)

    def stop_potential_J(self) -> float:
        return stop_potential(self.p, self.q)

    def balance_potential_J(self) -> float:
        """V_b(q) − V_b(q0) (J)."""
        return balancer_potential(self.p, self.q) - self.balance0_J
