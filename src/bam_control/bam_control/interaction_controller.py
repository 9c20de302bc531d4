"""Interaction controller of the BAM (paper Sec. 3, eqs. 9-12) — plain Python, no ROS import.

One period: τ_ve = Jᵀ f_ve (10), τ_u = Jᵀ A f_u, e = τ_ve + τ_u; per joint the paper's law (10)/(11)
with free mode (:mod:`bam_control.force_tracking`); on the linear axis F_comp = F̂_tot(ṙ) +
m g sin φ + u_r (12) split by (9) into motor or brake (:mod:`bam_control.friction`,
:mod:`bam_control.hybrid_switch`). Around that core, the stages beyond the paper that
:class:`~bam_control.params.ControllerParams` selects (none with ``ControllerParams.paper()``):

* feed-forward: inertia feed-forward (:mod:`bam_control.feed_forward`), static-friction assist
  (:func:`bam_control.friction.static_friction_assist`);
* band: inertia band, gain schedule (:mod:`bam_control.band_modifiers`);
* release: filtered release, free-mode gate (:mod:`bam_control.release_policy`);
* actuator maps: brake-gain observer, hysteresis compensation, open-loop fallback, enable ramp
  (:mod:`bam_control.actuator_maps`, :mod:`bam_control.open_loop_fallback`).

Mode "off" is the paper's open loop (Sec. 4.1); ``f_ve`` None is free motion. What each stage
fixes and the numbers that justified it: docs/CONTROLLER.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.actuator_maps import BrakeGainObserver, BrakeHysteresis, EnableRamp
from bam_control.band_modifiers import GainSchedule, gain_table
from bam_control.controller_laws import controller_inputs_ok, track_joint
from bam_control.feed_forward import InertiaEstimate, inertia_efforts, inertia_feed_forward
from bam_control.force_tracking import JointGains, add_unwinding
from bam_control.friction import compensation_force, static_friction_assist
from bam_control.hybrid_switch import HybridSwitch, hybrid_switch
from bam_control.kinematics import Trig, jt_a_times, jt_times, lever_arms, trig
from bam_control.open_loop_fallback import OpenLoopFallback, open_loop_brakes
from bam_control.params import FREE_SPEED_ALWAYS, ControllerParams
from bam_control.release_policy import FilteredRelease

__all__ = ["ControllerOutput", "InteractionController", "StepResult"]

Vec3 = tuple[float, float, float]
_ZERO3 = (0.0, 0.0, 0.0)


class StepResult(NamedTuple):
    """One controller step as plain lists and floats (:meth:`InteractionController.step_lists`)."""

    actuator: list[float]
    """(brake_yaw, brake_pitch, brake_linear, motor_linear) shaft torques (N·m); brakes ≥ 0,
    motor signed (+ drives r outward)."""
    u: Sequence[float]
    """Applied joint effort (N·m, N·m, N) after free mode and the band (11.a): the brakes' share,
    u_r of (12)."""
    u_raw: Sequence[float]
    """Unsaturated (11.b) output (the free-mode test's u)."""
    error: list[float]
    """Force error e = Jᵀ(f_ve + A f_u) (N·m, N·m, N); Jᵀ A f_u when there is no VE."""
    free: tuple[bool, bool, bool]
    """Free mode per joint (Sec. 3.2)."""
    motor_mode: bool
    """True when (9) chose the motor on the linear axis."""
    f_comp: float
    """F_comp of (12) (N along +e_r); 0 in mode "off"."""


_result = tuple.__new__
"""``_result(StepResult, fields)``: a StepResult without the generated ``__new__``'s call
(bench/controller_step.py: about a third of the construction)."""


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
    """One controller step (:class:`StepResult`'s fields, the vectors built as numpy arrays when
    read)."""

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


def _vec3(x: Any, name: str) -> Vec3:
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
    """The paper's controller (10)-(12), (9) with the stages of ``params`` (module docstring)."""

    __slots__ = (
        "_band_gain",
        "_compensation",
        "_fallback",
        "_filtered",
        "_free",
        "_gains",
        "_hysteresis",
        "_inertia",
        "_inertia_effort",
        "_integral",
        "_last_error",
        "_last_phi_r",
        "_needs_acceleration",
        "_observer",
        "_p",
        "_ramp",
        "_release",
        "_saturation",
        "_schedule",
        "_switch",
    )

    def __init__(self, params: ControllerParams | None = None) -> None:
        """Controller with ``params`` (default: :class:`ControllerParams`' defaults)."""
        p = params if params is not None else ControllerParams()
        self._inertia = InertiaEstimate(p)
        self._release = FilteredRelease(p)
        self._observer = BrakeGainObserver(p)
        self._hysteresis = BrakeHysteresis(p)
        self._ramp = EnableRamp(p)
        self._fallback = OpenLoopFallback(p)
        self._inertia_effort: Sequence[float] = _ZERO3
        self._configure(p)
        self._integral = [0.0, 0.0, 0.0]
        """I = ∫Kp·Ki·e dζ per joint (N·m, N·m, N)."""
        self._saturation = [0.0, 0.0, 0.0]
        """S = ∫Kis·e_s dζ per joint (N·m, N·m, N)."""
        self._free = [False, False, False]
        self._last_error = [0.0, 0.0, 0.0]
        self._last_phi_r = (0.0, p.schedule_ref_radius_m)
        """(φ, r) of the last step: where the gains were scheduled (set_params)."""

    def _configure(self, p: ControllerParams) -> None:
        """The constants of ``p`` and the stages it selects; the dynamic state stays."""
        self._p = p
        self._gains = gain_table(p)
        self._filtered = p.release_rule == "filtered"
        self._schedule = GainSchedule(p, self._gains) if p.gain_schedule == "inertia" else None
        self._compensation = (
            p.fc_hat_n,
            p.b_hat_nspm,
            p.alpha_spm,
            p.kc,
            p.mass_kg,
            p.gravity_mps2,
        )
        switch = HybridSwitch(  # (9), its constants checked once
            p.delta, p.km_m, p.kb_linear_m, p.motor_torque_limit_nm, p.brake_torque_limit_nm[2]
        )
        self._switch = (
            switch.delta_n2,
            switch.km_m,
            switch.kb_m,
            switch.motor_limit_nm,
            switch.brake_limit_nm,
        )
        self._band_gain = p.inertia_band_gain if any(g > 0.0 for g in p.inertia_band_gain) else None
        self._needs_acceleration = (
            p.inertia_ff_gain > 0.0
            or self._band_gain is not None
            or p.free_speed_mps < FREE_SPEED_ALWAYS
            or any(t > 0.0 for t in p.fallback_tau_s)
        )
        self._inertia.configure(p)
        self._release.configure(p)
        self._observer.configure(p)
        self._ramp.configure(p)
        self._fallback.configure(p)

    # ------------------------------------------------------------------ state
    @property
    def stages(self) -> tuple[str, ...]:
        """The stages beyond the paper that run (docs/CONTROLLER.md's names); none with
        ``ControllerParams.paper()`` (the enable ramp only while it ramps)."""
        p = self._p
        selected = (
            ("inertia feed-forward", p.inertia_ff_gain > 0.0),
            ("static-friction assist", p.fs_hat_n > 0.0 and p.static_gain > 0.0),
            ("inertia band", self._band_gain is not None),
            ("gain schedule", self._schedule is not None),
            ("filtered release", self._filtered),
            ("free-mode gate", p.free_speed_mps < FREE_SPEED_ALWAYS),
            ("brake-gain observer", bool(self._observer.joints)),
            ("hysteresis compensation", self._hysteresis.active),
            ("open-loop fallback", bool(self._fallback.joints)),
            ("enable ramp", self._ramp.progress < 1.0),
        )
        return tuple(name for name, on in selected if on)

    @property
    def params(self) -> ControllerParams:
        """The active parameters."""
        return self._p

    @property
    def integrators(self) -> tuple[Vec3, Vec3]:
        """(I, S): the integral contributions ∫Kp·Ki·e dt and ∫Kis·e_s dt of (11.b) per joint
        (N·m, N·m, N)."""
        i, s = self._integral, self._saturation
        return (i[0], i[1], i[2]), (s[0], s[1], s[2])

    @property
    def free(self) -> tuple[bool, bool, bool]:
        """Free-mode flags of the last step (Sec. 3.2)."""
        return self._free[0], self._free[1], self._free[2]

    @property
    def brake_gains(self) -> Vec3:
        """The brake-gain observer's estimates ĝ per joint (1 = the table is right)."""
        g = self._observer.estimates
        return g[0], g[1], g[2]

    @property
    def fallback_weights(self) -> Vec3:
        """The open-loop fallback's weights w per joint (0 = the closed loop's command, 1 = the
        open loop's)."""
        w = self._fallback.weights
        return w[0], w[1], w[2]

    def reset_brake_gains(self) -> None:
        """Forget the brake-gain estimates (back to the table: ĝ = 1)."""
        self._observer.reset()

    @property
    def release_state(self) -> tuple[Vec3, tuple[bool, bool, bool]]:
        """("filtered" rule) the filtered force against the VE per joint (N) and the engaged
        flags (True = control on; a joint starts engaged)."""
        lp, engaged = self._release.filtered, self._release.engaged
        return (lp[0], lp[1], lp[2]), (engaged[0], engaged[1], engaged[2])

    def inertia_ratio(self, q: ArrayLike) -> Vec3:
        """Scheduling ratio ρ(q) per joint (linear: 1), :class:`~bam_control.band_modifiers.
        GainSchedule`; independent of ``gain_schedule`` (it is what "inertia" would use)."""
        _, ph, r = _vec3(q, "q")
        return GainSchedule(self._p, self._gains).ratio(ph, r)

    def scheduled_gains(self, q: ArrayLike) -> tuple[JointGains, JointGains, JointGains]:
        """(Kp, Kp·Ki, Kis, η) per joint at configuration q as this controller uses them (Table
        III when ``gain_schedule`` is "none")."""
        _, ph, r = _vec3(q, "q")
        return self._gains_at(ph, r)

    def _gains_at(self, ph: float, r: float) -> tuple[JointGains, JointGains, JointGains]:
        return self._schedule.gains_at(ph, r) if self._schedule is not None else self._gains

    def reset(self) -> None:
        """Zero the integrators of (11.b), the free-mode flags (Sec. 3.2), the differentiator of
        q̇ and the release filter."""
        self._integral = [0.0, 0.0, 0.0]
        self._saturation = [0.0, 0.0, 0.0]
        self._free = [False, False, False]
        self._last_error = [0.0, 0.0, 0.0]
        self._inertia.reset()
        self._release.reset()

    def restart(self) -> None:
        """The dynamic state as at start-up (a study's trial start, ``restart_after_s``):
        :meth:`reset`, the brake-gain estimates (ĝ = 1), the open-loop fallback's residuals, the
        inverse plays and the gain schedule's last radius; the enable ramp is the caller's
        (:meth:`start_ramp`)."""
        self.reset()
        self.reset_brake_gains()
        self._fallback.reset()
        self._hysteresis = BrakeHysteresis(self._p)
        self._last_phi_r = (0.0, self._p.schedule_ref_radius_m)

    def start_ramp(self) -> None:
        """Ramp brake and motor commands in from 0 over ``enable_ramp_s`` (call on enable): no
        bump is felt when compensation and force feedback come on. The integrators run as usual;
        only the actuator command is scaled."""
        self._ramp.start()

    @property
    def ramp(self) -> float:
        """Progress of the enable ramp in [0, 1] (1 = full commands)."""
        return self._ramp.progress

    def set_params(self, params: ControllerParams) -> None:
        """Switch to ``params`` without a jump in u (11.b).

        The integrators hold the contributions Kp·Ki∫e and Kis∫e_s, so changing Ki or Kis leaves
        u unchanged; a change of Kp is absorbed by adding (Kp_old − Kp_new)·e_last to I. Switching
        the mode resets the integrators."""
        if not isinstance(params, ControllerParams):
            raise TypeError("set_params needs a ControllerParams")
        old = self._p
        kp_old = [g.kp for g in self._gains_at(*self._last_phi_r)]
        self._configure(params)
        if params.brake_hysteresis_nm != old.brake_hysteresis_nm:
            self._hysteresis = BrakeHysteresis(params)
        if params.mode != old.mode:
            self.reset()
            return
        if params.release_rule != old.release_rule:
            self._release.reset()
        kp_new = [g.kp for g in self._gains_at(*self._last_phi_r)]
        for j in range(3):
            delta = (kp_old[j] - kp_new[j]) * self._last_error[j]
            if delta != 0.0 and not self._free[j]:
                self._integral[j], self._saturation[j] = add_unwinding(
                    self._integral[j], self._saturation[j], delta
                )

    # ------------------------------------------------------------------ step
    def step(
        self, dt: float, q: ArrayLike, qd: ArrayLike, f_u: ArrayLike, f_ve: ArrayLike | None
    ) -> ControllerOutput:
        """One control period: (10)/(11) per joint, (2)+(8)+(12) and (9) on the linear axis.

        dt: period (s, > 0); q: (θ rad, φ rad, r m); qd: (rad/s, rad/s, m/s); f_u: ATI force in
        ``bam_ft_sensor`` (N); f_ve: VE force in ``bam_base`` (N) or None (free motion).
        Raises ValueError on non-finite input or dt ≤ 0; the state is then unchanged."""
        return ControllerOutput(*self.step_lists(dt, q, qd, f_u, f_ve))

    def step_lists(
        self, dt: float, q: ArrayLike, qd: ArrayLike, f_u: ArrayLike, f_ve: ArrayLike | None
    ) -> StepResult:
        """:meth:`step` as a :class:`StepResult` of plain lists and floats (no arrays): the path
        of the controller node and the batch loop."""
        th, ph, r = _vec3(q, "q")
        qd_y, qd_p, qd_r = _vec3(qd, "qd")
        fux, fuy, fuz = _vec3(f_u, "f_u")
        if f_ve is None:
            fvx = fvy = fvz = 0.0
        else:
            fvx, fvy, fvz = _vec3(f_ve, "f_ve")
        dt = float(dt)
        if not controller_inputs_ok(dt, th, ph, r, qd_y, qd_p, qd_r, fux, fuy, fuz, fvx, fvy, fvz):
            self._raise_bad_input(dt, q, qd, f_u, f_ve)
        p = self._p

        cs = trig(th, ph)  # shared by the kinematics of this q
        ff = jt_times(th, ph, r, fvx, fvy, fvz, cs)  # τ_ve = Jᵀ f_ve, feed-forward of (10)
        tu = jt_a_times(ph, r, fux, fuy, fuz, cs)  # τ_u = Jᵀ A f_u, the user's joint efforts
        err = [ff[0] + tu[0], ff[1] + tu[1], ff[2] + tu[2]]
        self._last_error = err
        self._last_phi_r = (ph, r)

        if p.mode == "off":
            return self._open_loop(dt, ff, err)

        if f_ve is None:  # free motion: no brake from the controller, integrators reset
            self._integral = [0.0, 0.0, 0.0]
            self._saturation = [0.0, 0.0, 0.0]
            self._free = [True, True, True]
            if self._filtered:
                self._release.reset()
            u_app: Sequence[float] = _ZERO3
            u_raw: Sequence[float] = _ZERO3
        else:
            lever = lever_arms(ph, r, cs)
            speed = (abs(qd_y) * lever[0], abs(qd_p) * lever[1], abs(qd_r))
            u_app, u_raw = self._track(dt, (qd_y, qd_p, qd_r), ph, r, cs, ff, tu, err, speed, lever)

        # Linear axis: (2) + (8) + (12), the static-friction assist, then (9).
        fc, b, alpha, kc, m, g = self._compensation  # positional: a starred call is not specialized
        f_comp = compensation_force(qd_r, ph, u_app[2], fc, b, alpha, kc, m, g)
        if p.fs_hat_n > 0.0:
            f_comp += static_friction_assist(
                qd_r, fux, p.fs_hat_n, p.static_gain, p.static_speed_mps, p.static_band_n
            )
        delta, km, kb, motor_limit, brake_limit = self._switch
        motor, b2, motor_mode = hybrid_switch(f_comp, fux, delta, km, kb, motor_limit, brake_limit)
        # Actuator maps: the brake-gain estimates ĝ of this step divide the table torques ...
        l0, l1, l2 = p.brake_torque_limit_nm
        g0, g1, g2 = self._observer.estimates
        if g2 != 1.0:
            b2 /= g2
            b2 = l2 if l2 < b2 else b2  # min(b2, limit), as below
        observer = self._observer
        if f_ve is not None and observer.joints:  # ... and learn from its error for the next
            effort = (abs(u_app[0]), abs(u_app[1]), 0.0 if motor_mode else abs(f_comp))
            observer.observe(dt, ff, err, effort, speed, lever, self._free)
        b0 = p.kb_yaw * abs(u_app[0]) / g0
        b0 = l0 if l0 < b0 else b0
        b1 = p.kb_pitch * abs(u_app[1]) / g1
        b1 = l1 if l1 < b1 else b1
        if self._hysteresis.active:
            b0, b1, b2 = self._hysteresis.apply(b0, b1, b2)
        free = self._free
        fallback = self._fallback
        if fallback.joints and f_ve is not None:  # this step's weights, then this step's residual
            open_loop = open_loop_brakes(self._p, ff)
            gated = fallback.gate(dt, ff, free)
            b0, b1, b2, motor = fallback.blend([b0, b1, b2, motor], open_loop, gated)
            effort = (abs(u_app[0]), abs(u_app[1]), 0.0 if motor_mode else abs(f_comp))
            fallback.observe(dt, ff, err, effort, self._inertia_effort, lever, gated)
        elif fallback.joints:  # no VE: free space for the entry clocks
            fallback.gate(dt, (0.0, 0.0, 0.0), free)
        actuator = self._ramp.apply(dt, b0, b1, b2, motor)
        return _result(
            StepResult,
            (actuator, u_app, u_raw, err, (free[0], free[1], free[2]), motor_mode, f_comp),
        )

    def _open_loop(self, dt: float, ff: Vec3, err: list[float]) -> StepResult:
        """Mode "off" (Sec. 4.1): brake_i = Kb_i·|τ_ve,i| within the limits, nothing else."""
        self.reset()
        self._last_error = err
        b0, b1, b2 = open_loop_brakes(self._p, ff)
        return StepResult(
            self._ramp.apply(dt, b0, b1, b2, 0.0), ff, ff, err, (False, False, False), False, 0.0
        )

    def _track(
        self,
        dt: float,
        qd: Vec3,
        ph: float,
        r: float,
        cs: Trig,
        ff: Vec3,
        tu: Vec3,
        err: list[float],
        speed: Vec3,
        lever: Vec3,
    ) -> tuple[list[float], list[float]]:
        """(10)/(11) per joint with the selected stages: gains (schedule), feed-forward (inertia),
        release (paper test or filtered rule, behind the gate), band (paper or inertia band).
        Returns (applied u, raw u); updates I, S and the free flags."""
        p = self._p
        gains = self._schedule.gains_at(ph, r) if self._schedule is not None else self._gains
        filtered = self._filtered
        if filtered:
            self._release.step(dt, ff, tu, lever)
        fwd: Sequence[float] = ff
        inertia_eff: Sequence[float] = _ZERO3
        if self._needs_acceleration:
            inertia_qdd = self._inertia.update(dt, qd, ph, r, cs)
            if p.inertia_ff_gain > 0.0:
                fwd = inertia_feed_forward(ff, inertia_qdd, p.inertia_ff_gain)
            inertia_eff = inertia_efforts(qd, inertia_qdd)
        self._inertia_effort = inertia_eff
        gate, threshold, band_gain = p.free_speed_mps, p.free_threshold, self._band_gain
        band_on = band_gain is not None
        integral, saturation, free = self._integral, self._saturation, self._free
        engaged = self._release.engaged
        u_app, u_raw = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        for j in range(3):
            kp, kp_ki, kis, eta = gains[j]
            u_app[j], u_raw[j], free[j], integral[j], saturation[j] = track_joint(
                dt, kp, kp_ki, kis, eta, fwd[j], err[j], tu[j], speed[j], inertia_eff[j],
                gate, threshold, filtered, engaged[j], band_on,
                band_gain[j] if band_gain is not None else 0.0,
                integral[j], saturation[j],
            )  # fmt: skip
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
