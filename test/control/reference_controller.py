"""A reference of one interaction-controller period with every stage, for the differential tests
(test support, not shipped).

Written from the paper (Sec. 3, eqs. 9-12), docs/ARCHITECTURE.md ("Coordinates", "Force sign
conventions") and docs/CONTROLLER.md, not from ``bam_control``'s code: plain numpy, the
matrices J and A built from their columns, Jᵀ A f_u as a product, the sigmoid of (1) in the
paper's exponential form, one joint at a time where the law is per joint. Only
:class:`~bam_control.params.ControllerParams` (the parameters) is shared. Speed is no concern.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bam_control.params import ControllerParams


def spherical(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(J, A) at q = (θ, φ, r): docs/ARCHITECTURE.md, "Coordinates"."""
    th, ph, r = q
    e_r = np.array([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)])
    e_th = np.array([-np.sin(th), np.cos(th), 0.0])
    e_ph = np.array([-np.sin(ph) * np.cos(th), -np.sin(ph) * np.sin(th), np.cos(ph)])
    jac = np.column_stack([r * np.cos(ph) * e_th, r * e_ph, e_r])
    att = np.column_stack([e_r, e_th, e_ph])
    return jac, att


def inertias(ph: float, r: float, i_yaw0: float, i_pitch0: float, m: float, m_lin: float):
    """Parallel-axis inertias (kg·m², kg·m², kg): I_θ0 + m (r cos φ)², I_φ0 + m r², m_lin."""
    return np.array([i_yaw0 + m * (r * np.cos(ph)) ** 2, i_pitch0 + m * r**2, m_lin])


def add_unwinding(target: np.ndarray, other: np.ndarray, j: int, inc: float) -> None:
    """target[j] += inc, unwinding other[j] first where it has the opposite sign (I·S ≥ 0)."""
    if other[j] * inc < 0.0:
        if abs(inc) <= abs(other[j]):
            other[j] += inc
            return
        inc += other[j]
        other[j] = 0.0
    target[j] += inc


@dataclass
class ReferenceState:
    """Everything a period changes."""

    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    saturation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    free: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=bool))
    filter_x: np.ndarray | None = None  # differentiator (x1, x2) per joint, (2, 3)
    release_y: np.ndarray = field(default_factory=lambda: np.zeros(3))
    release_sign: np.ndarray = field(default_factory=lambda: np.zeros(3))
    release_dwell: np.ndarray = field(default_factory=lambda: np.zeros(3))
    engaged: np.ndarray = field(default_factory=lambda: np.ones(3, dtype=bool))
    g_hat: np.ndarray = field(default_factory=lambda: np.ones(3))
    play_d: np.ndarray = field(default_factory=lambda: np.ones(3))
    play_extreme: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ramp: float = 1.0
    fallback_r: np.ndarray = field(default_factory=lambda: np.zeros(3))  # open-loop fallback R
    entry_clock: np.ndarray = field(default_factory=lambda: np.zeros(3))  # >0 window, <=0 -free


class ReferenceController:
    """The controller of docs/CONTROLLER.md, one :meth:`step` per period."""

    def __init__(self, params: ControllerParams) -> None:
        self.p = params
        self.s = ReferenceState()
        on = np.array(params.fallback_tau_s) > 0.0
        r0 = params.fallback_start * params.fallback_full  # 1: w = 1 until it renders
        self.s.fallback_r = np.where(on, r0, 0.0)

    def reset(self) -> None:
        """Integrators, free flags, differentiator and release filter (not ĝ, plays, ramp)."""
        s = self.s
        s.integral, s.saturation = np.zeros(3), np.zeros(3)
        s.free = np.zeros(3, dtype=bool)
        s.filter_x = None
        self._reset_release()

    def _reset_release(self) -> None:
        s = self.s
        s.release_y, s.release_sign, s.release_dwell = np.zeros(3), np.zeros(3), np.zeros(3)
        s.engaged = np.ones(3, dtype=bool)

    def start_ramp(self) -> None:
        self.s.ramp = 0.0 if self.p.enable_ramp_s > 0.0 else 1.0

    def _ramped(self, dt: float, act: np.ndarray) -> np.ndarray:
        if self.s.ramp < 1.0:
            self.s.ramp = min(1.0, self.s.ramp + dt / self.p.enable_ramp_s)
            rho = self.s.ramp
            act = act * (rho * rho * (3.0 - 2.0 * rho))
        return act

    def step(self, dt: float, q: Any, qd: Any, f_u: Any, f_ve: Any) -> dict[str, Any]:
        p, s = self.p, self.s
        q, qd, f_u = np.asarray(q, float), np.asarray(qd, float), np.asarray(f_u, float)
        _, ph, r = q
        jac, att = spherical(q)
        tau_ve = jac.T @ np.asarray(f_ve, float) if f_ve is not None else np.zeros(3)
        tau_u = jac.T @ att @ f_u
        e = tau_ve + tau_u
        limits = np.array(p.brake_torque_limit_nm)
        kb = np.array([p.kb_yaw, p.kb_pitch, p.kb_linear_m])

        if p.mode == "off":  # Sec. 4.1: open loop
            self.reset()
            brakes = np.minimum(kb * np.abs(tau_ve), limits)
            act = self._ramped(dt, np.append(brakes, 0.0))
            return dict(
                actuator=act,
                u=tau_ve,
                u_raw=tau_ve,
                error=e,
                free=(False,) * 3,
                motor_mode=False,
                f_comp=0.0,
            )

        u_app, u_raw = np.zeros(3), np.zeros(3)
        lever = np.array([r * np.cos(ph), r, 1.0])
        speed = np.abs(qd) * lever
        self.inertia_effort = np.zeros(3)
        if f_ve is None:  # free motion
            s.integral, s.saturation = np.zeros(3), np.zeros(3)
            s.free = np.ones(3, dtype=bool)
            if p.release_rule == "filtered":
                self._reset_release()
        else:
            u_app, u_raw = self._law(dt, ph, r, qd, tau_ve, tau_u, e, speed, lever)

        # (12) with the compensator (2) and the gravity hold (8), plus the static assist
        rdot, f_r = qd[2], f_u[0]
        sigmoid = 2.0 / (1.0 + np.exp(-p.alpha_spm * rdot)) - 1.0  # (1)
        f_comp = (
            p.kc * p.fc_hat_n * sigmoid
            + p.b_hat_nspm * rdot
            + p.mass_kg * p.gravity_mps2 * np.sin(ph)
        )
        f_comp += u_app[2]
        if p.fs_hat_n > 0.0 and p.static_gain > 0.0:
            push = np.clip(f_r / p.static_band_n, -1.0, 1.0)
            f_comp += (
                p.static_gain * p.fs_hat_n * push * max(0.0, 1.0 - abs(rdot) / p.static_speed_mps)
            )
        # (9)
        motor_mode = bool(f_comp * f_r >= p.delta)
        if motor_mode:
            motor = float(
                np.clip(p.km_m * f_comp, -p.motor_torque_limit_nm, p.motor_torque_limit_nm)
            )
            brake_lin = 0.0
        else:
            motor, brake_lin = 0.0, min(p.kb_linear_m * abs(f_comp), limits[2])
        # actuator maps: ĝ of this step, then its update, the inverse plays, the ramp
        g = s.g_hat.copy()
        brakes = np.array([kb[0] * abs(u_app[0]), kb[1] * abs(u_app[1]), brake_lin]) / g
        brakes = np.minimum(brakes, limits)
        if f_ve is not None:
            effort = np.array([abs(u_app[0]), abs(u_app[1]), 0.0 if motor_mode else abs(f_comp)])
            self._observe(dt, tau_ve, e, effort, speed, lever)
        brakes = np.array([self._play(j, brakes[j], limits[j]) for j in range(3)])
        falls_back = np.array(p.fallback_tau_s) > 0.0
        if f_ve is None and falls_back.any():  # no VE: free space for the entry clocks
            self._entry_clocks(dt, np.zeros(3))
        if f_ve is not None and falls_back.any():
            effort = np.array([abs(u_app[0]), abs(u_app[1]), 0.0 if motor_mode else abs(f_comp)])
            brakes, motor = self._fall_back(dt, tau_ve, e, effort, lever, brakes, motor, kb, limits)
        act = self._ramped(dt, np.append(brakes, motor))
        return dict(
            actuator=act,
            u=u_app,
            u_raw=u_raw,
            error=e,
            free=tuple(bool(x) for x in s.free),
            motor_mode=motor_mode,
            f_comp=float(f_comp),
        )

    def _law(self, dt, ph, r, qd, tau_ve, tau_u, e, speed, lever):
        """(10)/(11) per joint with the gains, feed-forward, release and band stages."""
        p, s = self.p, self.s
        kp, ki, kis = np.array(p.kp), np.array(p.ki), np.array(p.kis)
        kpki = kp * ki
        eta = np.array(p.eta)
        est = (p.schedule_yaw_inertia0_kgm2, p.schedule_pitch_inertia0_kgm2, p.schedule_mass_kg)
        if p.gain_schedule == "inertia":
            ref = inertias(0.0, p.schedule_ref_radius_m, *est, p.schedule_mass_kg)
            here = inertias(ph, r, *est, p.schedule_mass_kg)
            rho = np.clip(ref / here, p.schedule_ratio_min, p.schedule_ratio_max)
            rho[2] = 1.0
            kp, kpki, kis = kp * rho, kpki * rho, kis * np.maximum(1.0, rho)
        if p.release_rule == "filtered":
            self._release(dt, tau_ve, tau_u, lever)
        needs_qdd = (
            p.inertia_ff_gain > 0.0
            or any(x > 0.0 for x in p.inertia_band_gain)
            or p.free_speed_mps < 100.0
            or any(t > 0.0 for t in p.fallback_tau_s)
        )
        m_qdd = np.zeros(3)
        decelerating_effort = np.zeros(3)  # +|M̂q̈| decelerating, −|M̂q̈| otherwise
        if needs_qdd:
            if s.filter_x is None:
                s.filter_x = np.array([qd, np.zeros(3)])
            else:
                w = 2.0 * np.pi * p.derivative_filter_hz
                x1, x2 = s.filter_x
                x2 = x2 + w * w * dt * (qd - x1) - 2.0 * w * dt * x2
                x1 = x1 + dt * x2
                s.filter_x = np.array([x1, x2])
            m_qdd = inertias(ph, r, *est, p.mass_kg) * s.filter_x[1]
            decelerating_effort = np.where(m_qdd * qd < 0.0, np.abs(m_qdd), -np.abs(m_qdd))
        self.inertia_effort = decelerating_effort
        tau_ff = tau_ve.copy()
        if p.inertia_ff_gain > 0.0:
            with_inertia = tau_ve + p.inertia_ff_gain * m_qdd
            keep = (tau_ve != 0.0) & (with_inertia * tau_ve > 0.0)
            tau_ff = np.where(keep, with_inertia, 0.0)
        u_app, u_raw = np.zeros(3), np.zeros(3)
        for j in range(3):
            f = tau_ff[j]
            u = f + kp[j] * e[j] + s.integral[j] + s.saturation[j]  # (11.b)
            u_raw[j] = u
            rule = (
                (not s.engaged[j])
                if p.release_rule == "filtered"
                else u * tau_u[j] >= p.free_threshold
            )
            gate = speed[j] <= p.free_speed_mps or decelerating_effort[j] <= 0.0
            if rule and gate:  # free mode
                s.free[j] = True
                s.integral[j] = s.saturation[j] = 0.0
                continue
            s.free[j] = False
            inc = kpki[j] * e[j] * dt
            if f == 0.0:  # band {0}
                inside = u == 0.0
                if inc * u >= 0.0:
                    inc = 0.0
                elif abs(inc) > abs(u):
                    inc = -u
            else:
                mag = abs(f)
                lo, hi = eta[j] * mag, (1.0 + eta[j]) * mag
                widen = p.inertia_band_gain[j] * decelerating_effort[j]
                if widen > 0.0:
                    hi = (1.0 + eta[j]) * (mag + widen)
                elif widen < 0.0:
                    lo = eta[j] * max(0.0, mag + widen)
                sgn = np.sign(f)
                proj = u * sgn
                u_app[j] = 0.0 if proj <= 0.0 else sgn * np.clip(proj, lo, hi)
                inside = lo <= proj <= hi
                if inc * sgn > 0.0:
                    inc = sgn * min(inc * sgn, max(0.0, hi - proj))
                elif inc * sgn < 0.0:
                    inc = -sgn * min(-inc * sgn, max(0.0, proj - lo))
            add_unwinding(s.integral, s.saturation, j, inc)
            if not inside:
                add_unwinding(s.saturation, s.integral, j, min(1.0, kis[j] * dt) * (f - u))
        return u_app, u_raw

    def _release(self, dt, tau_ve, tau_u, lever) -> None:
        """The filtered release rule's state machine."""
        p, s = self.p, self.s
        s.release_sign = np.where(tau_ve != 0.0, np.sign(tau_ve), s.release_sign)
        arm = np.abs(lever)
        push = np.where(arm > 1e-9, -s.release_sign * tau_u / np.where(arm > 1e-9, arm, 1.0), 0.0)
        s.release_y = s.release_y + dt / (p.release_tau_s + dt) * (push - s.release_y)
        for j in range(3):
            if s.engaged[j]:
                if s.release_y[j] <= p.release_release_n:
                    s.release_dwell[j] += dt
                    if s.release_dwell[j] >= p.release_dwell_s - 1e-12:
                        s.engaged[j], s.release_dwell[j] = False, 0.0
                else:
                    s.release_dwell[j] = 0.0
            elif s.release_y[j] >= p.release_engage_n:
                s.engaged[j], s.release_dwell[j] = True, 0.0

    def _observe(self, dt, tau_ve, e, effort, speed, lever) -> None:
        """The brake-gain observer's update."""
        p, s = self.p, self.s
        lo, hi = p.brake_gain_range
        for j in range(3):
            tau, b = p.brake_gain_tau_s[j], effort[j]
            if tau <= 0.0 or tau_ve[j] == 0.0 or b <= 0.0 or s.free[j]:
                continue
            if speed[j] < p.brake_gain_min_speed_mps:
                continue
            floor = lever[j] * p.brake_gain_floor_n
            step = np.clip(e[j] * np.sign(tau_ve[j]) * b / (b * b + floor * floor), -1.0, 1.0)
            s.g_hat[j] = np.clip(s.g_hat[j] * np.exp(-dt / tau * step), lo, hi)

    def _play(self, j: int, b: float, limit: float) -> float:
        """The inverse play of brake j on the desired torque b."""
        s, w = self.s, self.p.brake_hysteresis_nm[j]
        eps = 0.25 * w
        if s.play_d[j] > 0.0:
            if b > s.play_extreme[j]:
                s.play_extreme[j] = b
            elif b < s.play_extreme[j] - eps:
                s.play_d[j], s.play_extreme[j] = -1.0, b
        elif b < s.play_extreme[j]:
            s.play_extreme[j] = b
        elif b > s.play_extreme[j] + eps:
            s.play_d[j], s.play_extreme[j] = 1.0, b
        return 0.0 if b <= 0.0 else float(np.clip(b + w * s.play_d[j], 0.0, limit))

    def _fallback_weights(self) -> np.ndarray:
        p = self.p
        w = (self.s.fallback_r - p.fallback_onset) / (p.fallback_full - p.fallback_onset)
        return np.where(np.array(p.fallback_tau_s) > 0.0, np.clip(w, 0.0, 1.0), 0.0)

    def _entry_clocks(self, dt: float, tau_ve: np.ndarray) -> np.ndarray:
        """Advance the entry clocks; returns which joints are in an entry window this step."""
        p, s = self.p, self.s
        on = np.array(p.fallback_tau_s) > 0.0
        window = np.zeros(3, dtype=bool)
        for j in np.flatnonzero(on):
            c = s.entry_clock[j]
            if tau_ve[j] == 0.0:  # free space: count it (a window ends)
                s.entry_clock[j] = c - dt if c <= 0.0 else -dt
            elif c > 0.0:  # in a window
                window[j], s.entry_clock[j] = True, max(c - dt, 0.0)
            elif c < 0.0 and -c >= p.fallback_entry_after_s and p.fallback_entry_s > 0.0:
                window[j], s.entry_clock[j] = True, max(p.fallback_entry_s - dt, 0.0)
            else:  # in contact, no window
                s.entry_clock[j] = 0.0
        return window

    def _fall_back(self, dt, tau_ve, e, effort, lever, brakes, motor, kb, limits):
        """The open-loop fallback: this step's weights blend the commands, then the residual
        learns from this step."""
        p, s = self.p, self.s
        window = self._entry_clocks(dt, np.asarray(tau_ve))
        held = s.free | window  # free or entering: the loop's own command, R not updated
        w = np.where(held, 0.0, self._fallback_weights())
        open_loop = np.minimum(kb * np.abs(tau_ve), limits)
        blended = np.clip(
            (1.0 - w) * brakes + w * open_loop,
            np.minimum(brakes, open_loop),
            np.maximum(brakes, open_loop),
        )
        brakes = np.where(w > 0.0, blended, brakes)
        motor = motor * (1.0 - w[2])
        for j in range(3):
            tau = p.fallback_tau_s[j]
            asked = effort[j] + w[j] * (abs(tau_ve[j]) - effort[j])
            if tau <= 0.0 or tau_ve[j] == 0.0 or asked <= 0.0 or held[j]:
                continue
            felt = abs(tau_ve[j]) - e[j] * np.sign(tau_ve[j])
            excess = felt + self.inertia_effort[j] - asked
            rho = max(0.0, excess) / (abs(tau_ve[j]) + lever[j] * p.fallback_floor_n)
            s.fallback_r[j] += dt / (tau + dt) * (rho - s.fallback_r[j])
        return brakes, motor
