"""Interaction controller of the BAM (paper Sec. 3, eqs. 9-12) — plain Python, no ROS import.

Per step, with the sign convention of docs/ARCHITECTURE.md (f_u is the ATI reading, the force of
the hand on the grip; f_ve the force the VE wants on the hand)::

    τ_ve = Jᵀ f_ve                  feed-forward (10)
    τ_u  = Jᵀ A f_u                 user's joint efforts
    e    = τ_ve + τ_u               force error; the paper's Jᵀ(f_ve − A f_u) with f_u = ATI
    u    = τ_ve + Kp (e + Ki ∫e) + Kis ∫e_s                                     (11.b)
    e_s  = 0 inside the band, τ_ve − u outside it                              (11.a)

and the linear axis gets F_comp = F̂_tot(ṙ) + m g sin φ + u_r (12), split by (9) into motor or brake.

Implementation notes (each is documented where it is coded):

* **Integrator states.** The controller stores the *contributions* I = ∫Kp·Ki·e dt and
  S = ∫Kis·e_s dt (joint efforts, N·m or N), not ∫e. A gain change then leaves u continuous; on
  top of that :meth:`InteractionController.set_params` moves (Kp_old − Kp_new)·e into I so the
  proportional term cannot jump either.
* **Band (11.a).** Read as a *signed* band: with s = u·sign(τ_ve), "inside" is
  η|τ_ve| ≤ s ≤ (1+η)|τ_ve|. The paper writes |u| ∈ [...], but states that the integral action can
  never command a brake torque opposite to f_ve — that needs the sign. The band saturates the
  brake command; a command opposite in sign to the feed-forward (s ≤ 0) gives 0 instead.
* **Anti-windup.** When the user's force saturates below the command (stuck in a stiff wall), e
  stays > 0 for ever. The paper's Kis∫e_s term bounds u, but then ∫e → +∞ and ∫e_s → −∞ (their sum
  is bounded, the states are not). We add (a) *conditional integration*: the Kp·Ki·e increment is
  clamped so that it alone never pushes u across a band edge, and frozen while u is already outside
  on the side e pushes towards; (b) *sign-consistent bookkeeping*: an increment of one state
  opposite in sign to the other state first unwinds the other one. u depends on I + S only, so (b)
  changes nothing in u, but it keeps I·S ≥ 0, hence |I| + |S| = |I + S|, and both stay bounded.
  The e_s step is limited to Kis·dt ≤ 1 (no overshoot past τ_ve for coarse dt).
* **Free mode (Sec. 3.2).** Joint i is free when u_i·τ_u,i ≥ free_threshold, with u_i the
  unsaturated (11.b) output from the current states: its brake (its u_i) is 0 and its integrators
  are reset to 0 on entering and held at 0 while free. The linear axis keeps friction and gravity
  compensation in free mode (u_r = 0 in (12)).
* **No VE** (``f_ve is None``): free motion — no brake from the controller, u = 0, integrators
  reset, the linear axis runs the compensator (8)+(9) only (which may brake to hold gravity).
* **Enable ramp** (beyond the paper): after :meth:`InteractionController.start_ramp` the actuator
  commands are scaled by a smoothstep rising from 0 to 1 over ``enable_ramp_s``, so enabling the
  controller is never felt as a bump.
* **Release rule** (``release_rule``). ``"paper"`` is the free-mode test above. ``"filtered"``
  (beyond the paper) replaces it by a per-joint state machine on the user's force *against* the
  VE, g_i = −sign(τ_ve,i)·τ_u,i / s_i (N; s = (r cos φ, r, 1) the lever arms, so g is the
  Cartesian force along the joint direction; > 0 while the user pushes into a wall), low-pass
  filtered with time constant ``release_tau_s``: an engaged joint releases (becomes free: brake 0,
  integrators reset) once the filtered g has stayed ≤ ``release_release_n`` for
  ``release_dwell_s``; a free joint re-engages as soon as it rises to ``release_engage_n``
  (> release, the hysteresis). The test uses forces only, so a joint held at zero velocity by its
  own brake still releases when the user pulls away; noise around zero force cannot toggle it.
  While τ_ve,i = 0 the last non-zero sign of τ_ve,i is used (0 before any: g = 0).
* **Gain scheduling** (``gain_schedule: inertia``, beyond the paper, Sec. 5). The revolute joints'
  inertia follows the parallel-axis theorem with the controller's own estimates (I_θ0, I_φ0, m):

      I_θ(q) = I_θ0 + m (r cos φ)²,   I_φ(q) = I_φ0 + m r²,   (linear: m, isotropic)
      ρ_i(q) = clamp(I_i(q_ref) / I_i(q), ρ_min, ρ_max),  q_ref: φ = 0, r = schedule_ref_radius_m
      Kp_i(q) = ρ_i Kp_i,   Kp_i Ki_i → ρ_i Kp_i Ki_i (Ki, the integral time, is kept),
      Kis_i(q) = max(1, ρ_i) Kis_i (keeps Kis ≥ Kp Ki)

  so the gains equal Table III at r_ref and fall as 1/I where the arm is extended (the paper: "Kp
  below unity helps"). Kp changes smoothly with q, and the integrators hold contributions, so u
  stays continuous.
* **Free-mode gate while decelerating** (``free_speed_mps``, beyond the paper). Either release
  rule may free a joint only while it is not decelerating (q̇_i·q̈_i ≥ 0, q̈ from the differentiator
  of the inertia feed-forward; "Inertia band") or while its Cartesian speed |q̇_i|·s_i is at most
  ``free_speed_mps`` (100 m/s: always, the paper). A brake can only resist motion: while the joint
  moves it cannot hold the user inside a constraint, so the 'stuck' wall the free mode is for
  (Sec. 3.2) exists only at rest. While the user decelerates a moving joint (pulls back before the
  reversal) the paper's test (u_i·τ_u,i ≥ 0) fires and drops the brake exactly when more brake
  would render the VE: the arm's inertia, which a brake can take out while decelerating (Sec.
  4.2: "the MR brakes are not effective for inertial compensation"), is then felt by the user,
  and the integrators restart from 0. With the gate the brake keeps rendering through the
  deceleration. While the joint accelerates (the user pushes it out of a reversal harder than the
  VE asks, which no brake can lighten) the paper's rule stays as it is: brake 0, integrators
  reset.
* **Inertia band** (``inertia_band_gain`` g per joint, beyond the paper, Sec. 4.2). The user's
  push on the grip is the brake's resistance plus the arm's inertia M q̈, so the force the brake
  must render is |τ_ve,i| + M̂_i|q̈_i| while the joint decelerates (the arm's momentum to take out)
  and |τ_ve,i| − M̂_i|q̈_i| while it accelerates (the push already holds the inertia); M̂ and q̈ as
  in the inertia feed-forward. The band (11.a) is widened on that side, the feed-forward staying
  the paper's: decelerating, its upper edge is (1+η)(|τ_ve,i| + g·M̂_i|q̈_i|); accelerating, its
  lower edge is η·max(0, |τ_ve,i| − g·M̂_i|q̈_i|). So the PI may brake harder than (1+η)|τ_ve|
  while the user slows the arm — with the table's brake rendering a fraction of its torque, the
  paper's edge caps the rendered force at about |τ_ve| there — and less than η|τ_ve| while he
  pushes it out of a reversal. The brake only dissipates, whatever g: passive.
* **Hysteresis compensation** (``brake_hysteresis_nm`` w per brake, beyond the paper, Sec. 3). The
  brake torques asked from the driver's table go through an inverse play of half-width w
  (:class:`bam_control.brake_hysteresis.InversePlay`): w more while the asked torque rises, w less
  while it falls (the table is measured rising), so the force loop does not have to wind through
  the brake's backlash with its integrator at every turn of the command. It acts after the
  brake-gain observer and before the enable ramp; 0 = off. Like ĝ it belongs to the brake: it
  survives :meth:`InteractionController.reset`.
* **Brake-gain observer** (``brake_gain_tau_s`` > 0 per joint, beyond the paper). The driver's
  table maps torque to current for the brake it was measured on; this brake may render only a
  fraction g_i of it (unit spread, drift, hysteresis on average). An additive integrator cannot
  hold a gain error: the correction flips sign with τ_ve at every reversal and Ki must rebuild
  it. The observer keeps one estimate ĝ_i per joint and commands b_i/ĝ_i from the table, b_i the
  brake effort the controller means to render (|u_i| after the band (11.a), which still bounds
  it; on the linear axis |F_comp| in brake mode (9.b)). While the joint's brake is commanded
  (b_i > 0), the joint is engaged and moves faster than ``brake_gain_min_speed_mps``,

      ln ĝ_i ← ln ĝ_i − (Δt / T_g) · clip( e_i·sign(τ_ve,i)·b_i / (b_i² + (s_i·F_floor)²), −1, 1 )

  (T_g = ``brake_gain_tau_s``, F_floor = ``brake_gain_floor_n``: a normalized LMS step with the
  brake effort as regressor), clamped to ``brake_gain_range``: a persistent force error in the
  direction "too little brake" lowers ĝ_i (more current for the same effort). A gain error grows
  with the brake effort; the arm's inertia, friction and tremor do not, so they are weighted down
  where the brake does little and average out over a stroke. Where friction, hysteresis and
  inertia dominate the force error at the brake's low levels (the revolute axes of the calibrated
  plant) the premise fails and the observer is better off (the defaults: linear axis only).
  Brakes only dissipate whatever their command, so the observer cannot make the device active;
  the linear axis' motor command is untouched (the passivity guard and (6) bound it as before).
  ĝ is a property of the brake: it survives free mode, :meth:`InteractionController.reset` and
  mode changes (``reset_brake_gains`` forgets it).
* **Inertia feed-forward** (``inertia_ff_gain``; beyond the paper, Sec. 5: "a model based
  observer for feedback will reduce controller action"). The feed-forward of (10) becomes
  ``τ_ff = τ_ve + g_I·M̂(q) q̈`` with M̂ the parallel-axis inertias of the controller's estimates
  (``schedule_*_inertia0_kgm2``, ``schedule_mass_kg``, ``mass_kg``) and q̈ from a critically damped
  state-variable differentiator of bandwidth ``derivative_filter_hz`` on the measured q̇. The
  user's force on the grip is the rendered resistance plus the arm's inertia M q̈: to make it τ_ve
  the brake must render τ_ve + M q̈ — more while the user decelerates the arm (Sec. 4.2: "the
  deceleration phase ... when the MR brakes are not effective for inertial compensation"), less
  while he accelerates it (down to nothing: a brake cannot push). Only the resistance part is
  used: τ_ff is taken in τ_ve's direction and never beyond 0 (no assist from a brake), and the
  band (11.a) is built around it: [η, 1+η]·|τ_ff|. With g_I = 0 (the default) τ_ff = τ_ve, the
  paper's (10).
* **Static-friction assist** (``fs_hat`` F̂s > 0, beyond the paper). Model (1), and so the
  compensator (2), is 0 at ṙ = 0: at each reversal the carriage sticks until the user has pushed
  up to its breakaway force, while the VE asks next to nothing. The linear axis' F_comp gets
  F_st = K_s F̂s·clamp(F_r/F_band, −1, 1)·max(0, 1 − |ṙ|/v_s)
  (:func:`bam_control.friction.static_friction_assist`; F_r the user's force along r, the F/T's
  x), so the motor lends itself to the push while the carriage is at rest, fading out as it
  slides. It is part of the friction compensation: kept in free mode and with no VE, not in
  mode "off". The driver's guard lets exactly this envelope through, and its tank accounts it.
* **Mode "off"**: the paper's open loop (Sec. 4.1): brake_i = Kb_i·|τ_ve,i|, motor 0, no
  compensation, no integrators.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.brake_hysteresis import InversePlay
from bam_control.friction import linear_axis_total, static_friction_assist
from bam_control.hybrid_switch import HybridSwitch
from bam_control.kinematics import Trig, joint_inertias, jt_a_times, jt_times, lever_arms, trig
from bam_control.params import FREE_SPEED_ALWAYS, ControllerParams

__all__ = ["ControllerOutput", "InteractionController"]

_JOINTS = ("yaw", "pitch", "linear")
_ZERO3 = (0.0, 0.0, 0.0)


class _AsArray:
    """A read-only attribute: the list stored under ``_<name>``, as a new float array."""

    def __init__(self, doc: str) -> None:
        self.__doc__ = doc

    def __set_name__(self, owner: type, name: str) -> None:
        self._slot = "_" + name

    @overload
    def __get__(self, obj: None, objtype: type) -> _AsArray: ...
    @overload
    def __get__(self, obj: object, objtype: type | None = None) -> NDArray[np.float64]: ...
    def __get__(self, obj: object, objtype: type | None = None) -> Any:
        return self if obj is None else np.array(getattr(obj, self._slot), dtype=float)


class ControllerOutput:
    """One controller step (the fields of :meth:`InteractionController.step_lists`; the vectors
    are built as numpy arrays when read).

    actuator: (brake_yaw, brake_pitch, brake_linear, motor_linear) shaft torques (N·m); brakes ≥ 0,
      motor signed (+ drives r outward).
    u: applied joint effort (N·m, N·m, N) after free mode, the band (11.a) and the sign rule — the
      value the brakes render and that enters (12) as u_r.
    u_raw: unsaturated (11.b) output (the value the free-mode test uses).
    error: force error e = Jᵀ(f_ve + A f_u) (N·m, N·m, N); Jᵀ A f_u when there is no VE.
    free: per-joint free mode flags (Sec. 3.2).
    motor_mode: True when (9) chose the motor on the linear axis.
    f_comp: F_comp of (12) (N along +e_r); 0 in mode "off".
    """

    __slots__ = ("_actuator", "_error", "_u", "_u_raw", "f_comp", "free", "motor_mode")

    def __init__(
        self,
        actuator: Sequence[float],
        u: Sequence[float],
        u_raw: Sequence[float],
        error: Sequence[float],
        free: tuple[bool, bool, bool],
        motor_mode: bool,
        f_comp: float,
    ) -> None:
        self._actuator, self._u, self._u_raw, self._error = actuator, u, u_raw, error
        self.free, self.motor_mode, self.f_comp = free, motor_mode, f_comp

    actuator = _AsArray("(4,) actuator command (N·m).")
    u = _AsArray("(3,) applied joint effort (N·m, N·m, N).")
    u_raw = _AsArray("(3,) unsaturated (11.b) output.")
    error = _AsArray("(3,) force error e.")


def _differentiate(
    state: list[list[float]] | None, x: Sequence[float], dt: float, cutoff_hz: float
) -> list[list[float]]:
    """One step of a critically damped state-variable differentiator per element of ``x``:
    x1'' = ω² (x − x1) − 2ω x1' with ω = 2π·cutoff_hz; returns the states [[x1, x1'], ...],
    x1' ≈ dx/dt delayed by ≈ 2/ω. ``state`` None starts at rest on ``x``."""
    if state is None:
        return [[float(v), 0.0] for v in x]
    w = 2.0 * math.pi * cutoff_hz
    k1, k2 = w * w * dt, 2.0 * w * dt
    for j, v in enumerate(x):
        s = state[j]
        s[1] += k1 * (v - s[0]) - k2 * s[1]
        s[0] += dt * s[1]
    return state


def _inertia_efforts(
    qd: Sequence[float], inertia_qdd: Sequence[float]
) -> tuple[float, float, float]:
    """The arm's inertia effort per joint, signed on the brake's side (N·m, N·m, N): +|M̂ q̈|
    while the joint decelerates (q̇·q̈ < 0: the brake must add it to the VE's force), −|M̂ q̈|
    while it accelerates (the user's push already holds it); module docstring, "Inertia band"."""
    m0, m1, m2 = inertia_qdd  # written out: this runs every 1 kHz step
    a0, a1, a2 = abs(m0), abs(m1), abs(m2)
    return (
        a0 if m0 * qd[0] < 0.0 else -a0,
        a1 if m1 * qd[1] < 0.0 else -a1,
        a2 if m2 * qd[2] < 0.0 else -a2,
    )


def _add_unwinding(target: list[float], other: list[float], i: int, inc: float) -> None:
    """Add ``inc`` to ``target[i]``, first unwinding ``other[i]`` while it has the opposite sign
    (I_i into S_i or S_i into I_i): the two integrators of a joint keep I·S ≥ 0."""
    o = other[i]
    if o * inc < 0.0:
        if abs(inc) <= abs(o):
            other[i] = o + inc
            return
        inc += o
        other[i] = 0.0
    target[i] += inc


def _vec3(x: Any, name: str) -> tuple[float, float, float]:
    """Three plain floats from a numpy array or a sequence (fast path for ndarray/list/tuple);
    ValueError for anything else."""
    if type(x) is np.ndarray:
        x = x.tolist()
    try:
        a, b, c = x
        return float(a), float(b), float(c)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must have 3 finite numbers, got {x!r}") from None


class InteractionController:
    """PI force controller with feed-forward, dynamic saturation and back-propagated integral
    (10)-(11), free mode (Sec. 3.2), and friction/gravity compensation with the hybrid
    motor/brake switch on the linear axis (2), (8), (9), (12)."""

    __slots__ = (
        "_comp",
        "_dir",
        "_dq",
        "_dwell",
        "_engaged",
        "_filtered",
        "_free",
        "_gain_est",
        "_gains",
        "_hyst",
        "_i",
        "_last_e",
        "_lp",
        "_m_hat",
        "_need_qdd",
        "_observe",
        "_p",
        "_plays",
        "_pr",
        "_ramp",
        "_s",
        "_sched",
        "_switch",
    )

    def __init__(self, params: ControllerParams | None = None) -> None:
        """Controller with ``params`` (default: the paper's values, :class:`ControllerParams`)."""
        self._p = params if params is not None else ControllerParams()
        self._gains = self._gain_table(self._p)
        self._comp = self._compensation(self._p)
        self._switch = self._hybrid_switch(self._p)
        self._i = [0.0, 0.0, 0.0]
        self._s = [0.0, 0.0, 0.0]
        self._free = [False, False, False]
        self._last_e = [0.0, 0.0, 0.0]
        self._ramp = 1.0
        self._pr = (0.0, self._p.schedule_ref_radius_m)
        self._filtered = self._p.release_rule == "filtered"
        self._sched = self._p.gain_schedule == "inertia"
        self._need_qdd = self._needs_acceleration(self._p)
        self._observe = self._observes(self._p)
        self._m_hat = self._inertia_estimates(self._p)
        self._gain_est = [1.0, 1.0, 1.0]
        self._plays = self._inverse_plays(self._p)
        self._hyst = any(w > 0.0 for w in self._p.brake_hysteresis_nm)
        self._dq: list[list[float]] | None = None  # differentiator states of q̇ (x1, x2)
        self._reset_release()

    @property
    def brake_gains(self) -> tuple[float, float, float]:
        """The brake-gain observer's estimates ĝ per joint (1 = the table is right)."""
        return tuple(self._gain_est)  # type: ignore[return-value]

    def reset_brake_gains(self) -> None:
        """Forget the brake-gain estimates (back to the table: ĝ = 1)."""
        self._gain_est = [1.0, 1.0, 1.0]

    def _reset_release(self) -> None:
        self._lp = [0.0, 0.0, 0.0]
        self._dir = [0.0, 0.0, 0.0]
        self._dwell = [0.0, 0.0, 0.0]
        self._engaged = [True, True, True]

    @property
    def release_state(self) -> tuple[tuple[float, float, float], tuple[bool, bool, bool]]:
        """("filtered" rule) the filtered force against the VE per joint (N) and the engaged
        flags (True = control on; a joint starts engaged)."""
        return tuple(self._lp), tuple(self._engaged)  # type: ignore[return-value]

    def inertia_ratio(self, q: ArrayLike) -> tuple[float, float, float]:
        """Scheduling ratio ρ(q) = clamp(I_i(q_ref)/I_i(q)) per joint (linear: 1); see the module
        docstring. Independent of ``gain_schedule`` (it is what "inertia" would use)."""
        _, ph, r = _vec3(q, "q")
        return self._ratio(ph, r)

    def _ratio(self, ph: float, r: float) -> tuple[float, float, float]:
        p = self._p
        i0 = (
            p.schedule_yaw_inertia0_kgm2,
            p.schedule_pitch_inertia0_kgm2,
            p.schedule_mass_kg,
            p.schedule_mass_kg,
        )
        ref_y, ref_p, _ = joint_inertias(0.0, p.schedule_ref_radius_m, *i0)
        i_y, i_p, _ = joint_inertias(ph, r, *i0)
        lo, hi = p.schedule_ratio_min, p.schedule_ratio_max
        return (min(max(ref_y / i_y, lo), hi), min(max(ref_p / i_p, lo), hi), 1.0)

    def scheduled_gains(self, q: ArrayLike) -> tuple[tuple[float, float, float, float], ...]:
        """(Kp, Kp·Ki, Kis, η) per joint at configuration q as this controller uses them (Table
        III when ``gain_schedule`` is "none")."""
        _, ph, r = _vec3(q, "q")
        return self._gains_at(ph, r)

    def _gains_at(self, ph: float, r: float) -> tuple[tuple[float, float, float, float], ...]:
        if not self._sched:
            return self._gains
        rho = self._ratio(ph, r)
        return tuple(
            (kp * rho[i], kpki * rho[i], kis * max(1.0, rho[i]), eta)
            for i, (kp, kpki, kis, eta) in enumerate(self._gains)
        )

    @staticmethod
    def _compensation(p: ControllerParams) -> tuple[float, ...]:
        """The estimates of (2)/(8) in :func:`linear_axis_total`'s order (F̂c, B̂, α, Kc, m, g)."""
        return (p.fc_hat, p.b_hat, p.alpha, p.kc, p.mass_kg, p.gravity_mps2)

    @staticmethod
    def _inverse_plays(p: ControllerParams) -> tuple[InversePlay, InversePlay, InversePlay]:
        """The brakes' hysteresis compensators (yaw, pitch, linear)."""
        w, lim = p.brake_hysteresis_nm, p.brake_torque_limit_nm
        return InversePlay(w[0], lim[0]), InversePlay(w[1], lim[1]), InversePlay(w[2], lim[2])

    @staticmethod
    def _needs_acceleration(p: ControllerParams) -> bool:
        """Whether a step needs q̈: the inertia feed-forward, the inertia band or the
        free-mode gate is on."""
        return (
            p.inertia_ff_gain > 0.0
            or any(g > 0.0 for g in p.inertia_band_gain)
            or p.free_speed_mps < FREE_SPEED_ALWAYS
        )

    @staticmethod
    def _inertia_estimates(p: ControllerParams) -> tuple[float, float, float, float]:
        """The estimates of :func:`joint_inertias` for M̂(q) (I_θ0, I_φ0, m, m_lin)."""
        return (
            p.schedule_yaw_inertia0_kgm2,
            p.schedule_pitch_inertia0_kgm2,
            p.schedule_mass_kg,
            p.mass_kg,
        )

    @staticmethod
    def _observes(p: ControllerParams) -> tuple[int, ...]:
        """The joints the brake-gain observer runs on (T_g > 0; none: it is off)."""
        return tuple(j for j, t in enumerate(p.brake_gain_tau_s) if t > 0.0)

    @staticmethod
    def _hybrid_switch(p: ControllerParams) -> HybridSwitch:
        """(9) of the linear axis with the parameters' δ, gearings and torque limits."""
        return HybridSwitch(
            p.delta, p.km_m, p.kb_linear_m, p.motor_torque_limit_nm, p.brake_torque_limit_nm[2]
        )

    @staticmethod
    def _gain_table(p: ControllerParams) -> tuple[tuple[float, float, float, float], ...]:
        return tuple((p.kp[i], p.kp[i] * p.ki[i], p.kis[i], p.eta[i]) for i in range(3))

    @property
    def params(self) -> ControllerParams:
        """The active parameters."""
        return self._p

    @property
    def integrators(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(I, S): the integral contributions ∫Kp·Ki·e dt and ∫Kis·e_s dt of (11.b) per joint
        (N·m, N·m, N)."""
        return (tuple(self._i), tuple(self._s))  # type: ignore[return-value]

    @property
    def free(self) -> tuple[bool, bool, bool]:
        """Free-mode flags of the last step (Sec. 3.2)."""
        return tuple(self._free)  # type: ignore[return-value]

    def reset(self) -> None:
        """Zero the integrators of (11.b) and the free-mode flags (Sec. 3.2)."""
        self._i = [0.0, 0.0, 0.0]
        self._s = [0.0, 0.0, 0.0]
        self._free = [False, False, False]
        self._last_e = [0.0, 0.0, 0.0]
        self._dq = None
        self._reset_release()

    def restart(self) -> None:
        """The dynamic state as at start-up (a study's trial start, ``restart_after_s``):
        :meth:`reset`, the brake-gain estimates (ĝ = 1), the inverse plays and the gain
        schedule's last radius; the enable ramp is the caller's (:meth:`start_ramp`)."""
        self.reset()
        self.reset_brake_gains()
        self._plays = self._inverse_plays(self._p)
        self._pr = (0.0, self._p.schedule_ref_radius_m)

    def start_ramp(self) -> None:
        """Ramp brake and motor commands in from 0 over ``enable_ramp_s`` (call on enable): no
        bump is felt when compensation and force feedback come on. The integrators run as usual;
        only the actuator command is scaled, by a smoothstep of the elapsed fraction."""
        self._ramp = 0.0 if self._p.enable_ramp_s > 0.0 else 1.0

    @property
    def ramp(self) -> float:
        """Progress of the enable ramp in [0, 1] (1 = full commands)."""
        return self._ramp

    def _ramped(self, dt: float, b0: float, b1: float, b2: float, motor: float) -> list[float]:
        r = self._ramp
        if r >= 1.0:
            return [b0, b1, b2, motor]
        r += dt / self._p.enable_ramp_s
        if r > 1.0:  # min(1.0, r)
            r = 1.0
        self._ramp = r
        g = r * r * (3.0 - 2.0 * r)
        return [g * b0, g * b1, g * b2, g * motor]

    def set_params(self, params: ControllerParams) -> None:
        """Switch to ``params`` without a jump in u (11.b).

        The integrators hold the contributions Kp·Ki∫e and Kis∫e_s, so changing Ki or Kis leaves
        u unchanged; a change of Kp is absorbed by adding (Kp_old − Kp_new)·e_last to I. Switching
        the mode resets the integrators."""
        if not isinstance(params, ControllerParams):
            raise TypeError("set_params needs a ControllerParams")
        old = self._p
        kp_old = [g[0] for g in self._gains_at(*self._pr)]
        self._p = params
        self._gains = self._gain_table(params)
        self._comp = self._compensation(params)
        self._switch = self._hybrid_switch(params)
        self._filtered = params.release_rule == "filtered"
        self._sched = params.gain_schedule == "inertia"
        self._need_qdd = self._needs_acceleration(params)
        self._observe = self._observes(params)
        self._m_hat = self._inertia_estimates(params)
        if params.brake_hysteresis_nm != old.brake_hysteresis_nm:
            self._plays = self._inverse_plays(params)
            self._hyst = any(w > 0.0 for w in params.brake_hysteresis_nm)
        if params.mode != old.mode:
            self.reset()
            return
        if params.release_rule != old.release_rule:
            self._reset_release()
        kp_new = [g[0] for g in self._gains_at(*self._pr)]
        for i in range(3):
            delta = (kp_old[i] - kp_new[i]) * self._last_e[i]
            if delta != 0.0 and not self._free[i]:
                _add_unwinding(self._i, self._s, i, delta)

    def step(
        self,
        dt: float,
        q: ArrayLike,
        qd: ArrayLike,
        f_u: ArrayLike,
        f_ve: ArrayLike | None,
    ) -> ControllerOutput:
        """One control period: (10)/(11) per joint, (2)+(8)+(12) and (9) on the linear axis.

        dt: period (s, > 0); q: (θ rad, φ rad, r m); qd: (rad/s, rad/s, m/s); f_u: ATI force in
        ``bam_ft_sensor`` (N); f_ve: VE force in ``bam_base`` (N) or None (free motion).
        Raises ValueError on non-finite input or dt ≤ 0; the state is then unchanged."""
        return ControllerOutput(*self.step_lists(dt, q, qd, f_u, f_ve))

    def step_lists(
        self,
        dt: float,
        q: ArrayLike,
        qd: ArrayLike,
        f_u: ArrayLike,
        f_ve: ArrayLike | None,
    ) -> tuple[list[float], Any, Any, list[float], tuple[bool, bool, bool], bool, float]:
        """:meth:`step` returning the ControllerOutput fields as plain lists/tuples (actuator,
        u, u_raw, error, free, motor_mode, f_comp): the same step without arrays, the path of the
        controller node and the batch loop."""
        th, ph, r = _vec3(q, "q")
        qd_y, qd_p, qd_r = _vec3(qd, "qd")
        fux, fuy, fuz = _vec3(f_u, "f_u")
        if f_ve is None:
            fvx = fvy = fvz = 0.0
        else:
            fvx, fvy, fvz = _vec3(f_ve, "f_ve")
        dt = float(dt)
        total = dt + th + ph + r + qd_y + qd_p + qd_r + fux + fuy + fuz + fvx + fvy + fvz
        if total - total != 0.0 or not dt > 0.0:
            self._raise_bad_input(dt, q, qd, f_u, f_ve)
        p = self._p

        cs = trig(th, ph)  # shared by the kinematics of this q
        ff = jt_times(th, ph, r, fvx, fvy, fvz, cs)  # τ_ve = Jᵀ f_ve, feed-forward of (10)
        tu = jt_a_times(ph, r, fux, fuy, fuz, cs)  # τ_u = Jᵀ A f_u, the user's joint efforts
        err = [ff[0] + tu[0], ff[1] + tu[1], ff[2] + tu[2]]
        self._last_e = err
        self._pr = (ph, r)

        if p.mode == "off":
            # Open loop (Sec. 4.1): the VE effort straight to the brakes, nothing else.
            self.reset()
            self._last_e = err
            l0, l1, l2 = p.brake_torque_limit_nm
            b0 = p.kb_yaw * abs(ff[0])  # each min(b, limit)
            b0 = l0 if l0 < b0 else b0
            b1 = p.kb_pitch * abs(ff[1])
            b1 = l1 if l1 < b1 else b1
            b2 = p.kb_linear_m * abs(ff[2])
            b2 = l2 if l2 < b2 else b2
            return (
                self._ramped(dt, b0, b1, b2, 0.0),
                ff,
                ff,
                err,
                (False, False, False),
                False,
                0.0,
            )

        if f_ve is None:
            self._i = [0.0, 0.0, 0.0]
            self._s = [0.0, 0.0, 0.0]
            self._free = [True, True, True]
            if self._filtered:
                self._reset_release()
            u_app = [0.0, 0.0, 0.0]
            u_raw = [0.0, 0.0, 0.0]
        else:
            gains = self._gains_at(ph, r) if self._sched else self._gains
            lever = lever_arms(ph, r, cs)
            if self._filtered:
                self._release_step(dt, ff, tu, lever)
            speed = (abs(qd_y) * lever[0], abs(qd_p) * lever[1], abs(qd_r))
            fwd: Sequence[float] = ff
            inertia_eff = _ZERO3
            if self._need_qdd:
                qd3 = (qd_y, qd_p, qd_r)
                inertia_qdd = self._inertia_times_qdd(dt, qd3, ph, r, cs)
                if p.inertia_ff_gain > 0.0:
                    fwd = self._feed_forward(ff, inertia_qdd)
                inertia_eff = _inertia_efforts(qd3, inertia_qdd)
            u_app, u_raw = self._pi_step(
                dt, fwd, tu, err, p.free_threshold, gains, speed, inertia_eff
            )

        # Linear axis: (2) + (8) + (12), then (9); the brake-gain observer's ĝ divides the
        # brake torques asked from the driver's table (1 when off).
        fc, b, alpha, kc, m, g = self._comp  # positional: a starred call is not specialized
        f_comp = linear_axis_total(qd_r, ph, u_app[2], fc, b, alpha, kc, m, g)
        if p.fs_hat > 0.0:
            f_comp += static_friction_assist(
                qd_r, fux, p.fs_hat, p.static_gain, p.static_speed_mps, p.static_band_n
            )
        l0, l1, l2 = p.brake_torque_limit_nm
        g0, g1, g2 = self._gain_est
        motor, b2, motor_mode = self._switch(f_comp, fux)
        if g2 != 1.0:
            b2 /= g2
            b2 = l2 if l2 < b2 else b2  # min(b2, limit), as below
        if f_ve is not None and self._observe:
            effort = (abs(u_app[0]), abs(u_app[1]), 0.0 if motor_mode else abs(f_comp))
            self._observe_gain(dt, ff, err, effort, speed, lever)
        b0 = p.kb_yaw * abs(u_app[0]) / g0
        b0 = l0 if l0 < b0 else b0
        b1 = p.kb_pitch * abs(u_app[1]) / g1
        b1 = l1 if l1 < b1 else b1
        if self._hyst:  # a play of width 0 is the identity on [0, limit]: not called
            h0, h1, h2 = self._plays
            if h0.width_nm > 0.0:
                b0 = h0(b0)
            if h1.width_nm > 0.0:
                b1 = h1(b1)
            if h2.width_nm > 0.0:
                b2 = h2(b2)
        return (
            self._ramped(dt, b0, b1, b2, motor),
            u_app,
            u_raw,
            err,
            (self._free[0], self._free[1], self._free[2]),
            motor_mode,
            f_comp,
        )

    def _inertia_times_qdd(
        self, dt: float, qd: tuple[float, float, float], ph: float, r: float, cs: Trig
    ) -> list[float]:
        """M̂(q) q̈ per joint (N·m, N·m, N): the controller's parallel-axis inertias times q̈ from
        the state-variable differentiator on the measured q̇ (module docstring); ``cs``: the
        :func:`~bam_control.kinematics.trig` of q."""
        self._dq = _differentiate(self._dq, qd, dt, self._p.derivative_filter_hz)
        i0, i1, m, m_lin = self._m_hat
        inertia = joint_inertias(ph, r, i0, i1, m, m_lin, cs)
        d0, d1, d2 = self._dq
        return [inertia[0] * d0[1], inertia[1] * d1[1], inertia[2] * d2[1]]

    def _feed_forward(
        self, ff: tuple[float, float, float], inertia_qdd: list[float]
    ) -> list[float]:
        """τ_ff of the inertia feed-forward (module docstring), per joint."""
        g = self._p.inertia_ff_gain
        out = [0.0, 0.0, 0.0]
        for j in range(3):
            f = ff[j]
            if f == 0.0:
                continue
            a = f + g * inertia_qdd[j]
            out[j] = a if a * f > 0.0 else 0.0  # resistance only: a brake cannot push
        return out

    def _observe_gain(
        self,
        dt: float,
        ff: tuple[float, float, float],
        err: list[float],
        effort: tuple[float, float, float],
        speed: tuple[float, float, float],
        lever: tuple[float, float, float],
    ) -> None:
        """One step of the brake-gain observer (module docstring); ``effort``: the brake efforts
        b_i meant to be rendered (joint units)."""
        p = self._p
        lo_g, hi_g = p.brake_gain_range
        for j in self._observe:  # the joints with T_g > 0
            f, b, tau = ff[j], effort[j], p.brake_gain_tau_s[j]
            if f == 0.0 or b <= 0.0 or self._free[j]:
                continue
            if speed[j] < p.brake_gain_min_speed_mps:
                continue
            k = dt / tau
            floor = lever[j] * p.brake_gain_floor_n
            rel = (err[j] if f > 0.0 else -err[j]) * b / (b * b + floor * floor)
            rel = -1.0 if rel < -1.0 else (1.0 if rel > 1.0 else rel)
            g = self._gain_est[j] * math.exp(-k * rel)
            self._gain_est[j] = lo_g if g < lo_g else (hi_g if g > hi_g else g)

    def _release_step(
        self,
        dt: float,
        ff: tuple[float, float, float],
        tu: tuple[float, float, float],
        lever: tuple[float, float, float],
    ) -> None:
        """The "filtered" release rule's state machine, one step (module docstring)."""
        p = self._p
        a = dt / (p.release_tau_s + dt)
        lo, hi, dwell = p.release_release_n, p.release_engage_n, p.release_dwell_s
        for j in range(3):
            f = ff[j]
            if f != 0.0:
                self._dir[j] = 1.0 if f > 0.0 else -1.0
            s = abs(lever[j])
            g = -self._dir[j] * tu[j] / s if s > 1e-9 else 0.0
            y = self._lp[j] + a * (g - self._lp[j])
            self._lp[j] = y
            if self._engaged[j]:
                if y <= lo:
                    self._dwell[j] += dt
                    if self._dwell[j] >= dwell - 1e-12:
                        self._engaged[j] = False
                        self._dwell[j] = 0.0
                else:
                    self._dwell[j] = 0.0
            elif y >= hi:
                self._engaged[j] = True
                self._dwell[j] = 0.0

    def _pi_step(
        self,
        dt: float,
        ff: Sequence[float],
        tu: tuple[float, float, float],
        err: list[float],
        threshold: float,
        gains: tuple[tuple[float, float, float, float], ...] | None = None,
        speed: tuple[float, float, float] = (0.0, 0.0, 0.0),
        inertia_eff: Sequence[float] = _ZERO3,
    ) -> tuple[list[float], list[float]]:
        """(10)/(11.a)/(11.b) per joint with free mode and anti-windup (see the module docstring).
        ``speed``: Cartesian joint speeds (m/s) for the free-mode gate. Returns (applied u,
        raw u); updates the integrator states for the next step."""
        u_app = [0.0, 0.0, 0.0]
        u_raw = [0.0, 0.0, 0.0]
        istate, sstate, free = self._i, self._s, self._free
        if gains is None:
            gains = self._gains
        filtered = self._filtered
        engaged = self._engaged
        gate = self._p.free_speed_mps
        band_g = self._p.inertia_band_gain
        for j in range(3):
            kp, kpki, kis, eta = gains[j]
            f = ff[j]
            e = err[j]
            u = f + kp * e + istate[j] + sstate[j]
            u_raw[j] = u
            if (speed[j] <= gate or inertia_eff[j] <= 0.0) and (
                (not engaged[j]) if filtered else (u * tu[j] >= threshold)
            ):
                # Free mode (Sec. 3.2): control off on this joint, integrals reset.
                free[j] = True
                istate[j] = 0.0
                sstate[j] = 0.0
                continue
            free[j] = False
            inc_i = kpki * e * dt
            if f != 0.0:
                sgn = 1.0 if f > 0.0 else -1.0
                a = f * sgn
                lo = eta * a
                hi = a + lo
                widen = band_g[j] * inertia_eff[j]  # inertia band (module docstring)
                if widen > 0.0:
                    hi += (1.0 + eta) * widen
                elif widen < 0.0:
                    lo = eta * (a + widen) if a + widen > 0.0 else 0.0
                s = u * sgn  # projection on the feed-forward direction
                # Brake command: band (11.a) as a saturation; opposite sign -> 0.
                if s <= 0.0:
                    u_app[j] = 0.0
                elif s < lo:
                    u_app[j] = sgn * lo
                elif s > hi:
                    u_app[j] = sgn * hi
                else:
                    u_app[j] = u
                inside = lo <= s <= hi
                # Conditional integration: the Ki term alone never drives u across an edge.
                d = inc_i * sgn
                if d > 0.0:
                    room = hi - s
                    if room <= 0.0:
                        inc_i = 0.0
                    elif d > room:
                        inc_i = sgn * room
                elif d < 0.0:
                    room = s - lo
                    if room <= 0.0:
                        inc_i = 0.0
                    elif -d > room:
                        inc_i = -sgn * room
            else:
                # No feed-forward: the band is {0}; the Ki term may only bring u back to 0.
                u_app[j] = 0.0
                inside = u == 0.0
                if inc_i * u >= 0.0:
                    inc_i = 0.0
                elif abs(inc_i) > abs(u):
                    inc_i = -u
            if inc_i != 0.0:
                _add_unwinding(self._i, self._s, j, inc_i)
            if not inside:
                g = kis * dt
                _add_unwinding(self._s, self._i, j, (g if g < 1.0 else 1.0) * (f - u))
        return u_app, u_raw

    def _raise_bad_input(
        self, dt: float, q: ArrayLike, qd: ArrayLike, f_u: ArrayLike, f_ve: ArrayLike | None
    ) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite period > 0 s, got {dt}")
        for name, v in (("q", q), ("qd", qd), ("f_u", f_u), ("f_ve", f_ve)):
            if v is None:
                continue
            vals = _vec3(v, name)
            if not all(math.isfinite(x) for x in vals):
                raise ValueError(f"{name} must be finite, got {vals}")
        raise ValueError("inputs overflow to a non-finite sum")
