"""The interaction controller's period as one law of tuples, for the batch engine's kernel.

:func:`controller_period` is :meth:`InteractionController.step_lists
<bam_control.interaction_controller.InteractionController.step_lists>` on a parameter tuple P
(:func:`controller_kernel_params`) and a state tuple S (:func:`controller_kernel_state`): the
paper's law (10)-(12), (9) and every stage of docs/CONTROLLER.md, mode "off" (Sec. 4.1) and free
motion (``has_ve`` False), bit for bit. Its arithmetic is the laws the classes call
(:func:`~bam_control.controller_laws.track_joint`, :func:`~bam_control.force_tracking.
track`, :func:`~bam_control.friction.compensation_force`, :func:`~bam_control.hybrid_switch.
hybrid_switch`, the stages' per-joint laws); the order of the calls is step_lists' own, and
test/control/test_controller_kernel.py checks the two against each other. Stages that are off
cost a flag test in P. After a kernel run, :func:`controller_load_kernel_state` writes S back so
the controller object is as after the same steps through step_lists.

The law takes finite inputs and dt > 0 (:func:`controller_inputs_ok`, the test step_lists makes
before it raises ValueError): a caller with a non-finite sample stops and lets the classes
handle it. Only :class:`InteractionController` itself is expressed (a subclass or another
controller type: :class:`KernelUnsupported`).

S (nested tuples, floats and bools only)::

    (I, S_sat, free, last_error, last_phi_r, inertia_effort,
     filter_started, filter_x, filter_xd,
     release_direction, release_filtered, release_dwell, release_engaged,
     brake_gains, play_direction, play_extreme, ramp_progress,
     fallback_residuals, fallback_weights, fallback_entry_clocks)
"""

from __future__ import annotations

import math
from typing import Any

from bam_control.actuator_maps import BrakeHysteresis, brake_gain_update, ramp_step
from bam_control.band_modifiers import schedule_ratio, scheduled_gains
from bam_control.brake_hysteresis import inverse_play
from bam_control.controller_laws import controller_inputs_ok, track_joint
from bam_control.feed_forward import (
    differentiator_step,
    inertia_efforts,
    inertia_feed_forward_joint,
)
from bam_control.friction import compensation_force, static_friction_assist
from bam_control.hybrid_switch import hybrid_switch
from bam_control.interaction_controller import InteractionController
from bam_control.kernel import law
from bam_control.kinematics import joint_inertias_cos, jt_a_times_cos, jt_times_trig
from bam_control.open_loop_fallback import (
    fallback_blend,
    fallback_entry,
    fallback_update,
    open_loop_brake_torques,
)
from bam_control.release_policy import filtered_release_joint

__all__ = [
    "KernelUnsupported",
    "controller_inputs_ok",
    "controller_kernel_params",
    "controller_kernel_state",
    "controller_load_kernel_state",
    "controller_period",
]

_Z3 = (0.0, 0.0, 0.0)
_F3 = (False, False, False)
_T3 = (True, True, True)


class KernelUnsupported(ValueError):  # noqa: N818 (the batch engine's name)
    """The controller (its type or configuration) cannot run in the compiled kernel."""


def _f3(x: Any) -> tuple[float, float, float]:
    return float(x[0]), float(x[1]), float(x[2])


def _b3(x: Any) -> tuple[bool, bool, bool]:
    return bool(x[0]), bool(x[1]), bool(x[2])


def controller_kernel_params(controller: Any) -> tuple[Any, ...]:
    """P of ``controller``: its constants and the flags of the stages it runs (module
    docstring). Raises :class:`KernelUnsupported` for anything but an InteractionController."""
    if type(controller) is not InteractionController:
        raise KernelUnsupported(
            f"the controller kernel expresses InteractionController only, not "
            f"{type(controller).__name__}"
        )
    c = controller
    p = c.params
    gains = tuple((float(g[0]), float(g[1]), float(g[2]), float(g[3])) for g in c._gains)
    sched = c._schedule
    if sched is not None:
        ref_y, ref_p, _ = sched._reference
        est = sched._estimates
        lo, hi = sched._clamp
        schedule = (ref_y, ref_p, est[0], est[1], est[2], est[3], lo, hi)
    else:
        schedule = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    band = c._band_gain
    inertia = c._inertia
    release = c._release
    observer = c._observer
    fallback = c._fallback
    plays = c._hysteresis.plays
    return (
        p.mode == "off",
        (gains[0], gains[1], gains[2]),
        bool(c._filtered),
        sched is not None,
        tuple(float(x) for x in schedule),
        tuple(float(x) for x in c._compensation),
        tuple(float(x) for x in c._switch),
        band is not None,
        _f3(band) if band is not None else _Z3,
        bool(c._needs_acceleration),
        float(p.inertia_ff_gain),
        tuple(float(x) for x in inertia._estimates),
        float(inertia._omega),
        float(p.free_speed_mps),
        float(p.free_threshold),
        (
            float(p.fs_hat_n),
            float(p.static_gain),
            float(p.static_speed_mps),
            float(p.static_band_n),
        ),
        _f3(p.brake_torque_limit_nm),
        (float(p.kb_yaw), float(p.kb_pitch), float(p.kb_linear_m)),
        bool(observer.joints),
        _f3(observer._tau_s),
        (
            float(observer._min_speed),
            float(observer._floor_n),
            float(observer._range[0]),
            float(observer._range[1]),
        ),
        bool(c._hysteresis.active),
        _f3([play.width_nm for play in plays]),
        _f3([play.limit_nm for play in plays]),
        float(c._ramp.duration_s),
        tuple(float(x) for x in (*release._params, release._dwell_s)),
        bool(fallback.joints),
        _f3(fallback._tau_s),
        (
            float(fallback._floor_n),
            float(fallback._onset),
            float(fallback._full),
            float(fallback._entry_s),
            float(fallback._entry_after_s),
        ),
    )


def controller_kernel_state(controller: InteractionController) -> tuple[Any, ...]:
    """S of ``controller``: its dynamic state as the tuple :func:`controller_period` steps."""
    c = controller
    filt = c._inertia._filter
    release = c._release
    plays = c._hysteresis.plays
    last_phi, last_r = c._last_phi_r
    return (
        _f3(c._integral),
        _f3(c._saturation),
        _b3(c._free),
        _f3(c._last_error),
        (float(last_phi), float(last_r)),
        _f3(c._inertia_effort),
        filt is not None,
        _f3([s[0] for s in filt]) if filt is not None else _Z3,
        _f3([s[1] for s in filt]) if filt is not None else _Z3,
        _f3(release._direction),
        _f3(release.filtered),
        _f3(release.dwell),
        _b3(release.engaged),
        _f3(c._observer.estimates),
        _f3([play.direction for play in plays]),
        _f3([play.extreme_nm for play in plays]),
        float(c._ramp.progress),
        _f3(c._fallback.residuals),
        _f3(c._fallback.weights),
        _f3(c._fallback.entry_clock_s),
    )


def controller_load_kernel_state(controller: InteractionController, state: tuple[Any, ...]) -> None:
    """Write S back into ``controller``: after it, the object is as after the same periods
    through :meth:`~bam_control.interaction_controller.InteractionController.step_lists`."""
    (
        integral, saturation, free, last_error, last_phi_r, inertia_effort, started, filt_x,
        filt_xd, rel_dir, rel_lp, rel_dwell, rel_engaged, gains, play_dir, play_ext, ramp,
        residuals, weights, entry_clock,
    ) = state  # fmt: skip
    c = controller
    c._integral = [float(x) for x in integral]
    c._saturation = [float(x) for x in saturation]
    c._free = [bool(x) for x in free]
    c._last_error = [float(x) for x in last_error]
    c._last_phi_r = (float(last_phi_r[0]), float(last_phi_r[1]))
    c._inertia_effort = _f3(inertia_effort)
    c._inertia._filter = (
        [[float(filt_x[j]), float(filt_xd[j])] for j in range(3)] if started else None
    )
    release = c._release
    release._direction = [float(x) for x in rel_dir]
    release.filtered = [float(x) for x in rel_lp]
    release.dwell = [float(x) for x in rel_dwell]
    release.engaged = [bool(x) for x in rel_engaged]
    c._observer.estimates = [float(x) for x in gains]
    hysteresis = BrakeHysteresis(c.params)
    for j, play in enumerate(hysteresis.plays):
        play.direction, play.extreme_nm = float(play_dir[j]), float(play_ext[j])
    c._hysteresis = hysteresis
    c._ramp.progress = float(ramp)
    c._fallback.residuals = [float(x) for x in residuals]
    c._fallback.weights = [float(x) for x in weights]
    c._fallback.entry_clock_s = [float(x) for x in entry_clock]


@law(inline=True)
def controller_period(
    P: Any,
    S: Any,
    dt: float,
    q0: float,
    q1: float,
    q2: float,
    qd0: float,
    qd1: float,
    qd2: float,
    fu0: float,
    fu1: float,
    fu2: float,
    fve0: float,
    fve1: float,
    fve2: float,
    has_ve: bool,
) -> Any:
    """One control period of InteractionController.step_lists on (P, S) (module docstring):
    dt (s), q = (θ rad, φ rad, r m), q̇ (rad/s, rad/s, m/s), f_u (N, sensor frame), f_ve (N, base
    frame; ignored when ``has_ve`` is False: free motion). Returns (S, brake yaw, pitch, linear,
    motor (N·m), u (N·m, N·m, N), free flags, motor_mode)."""
    (
        mode_off, gains, filtered, schedule_on, schedule, compensation, switch, band_on, band_gain,
        needs_acc, ff_gain, inertia_est, omega, gate, threshold, static, limits, kb,
        observer_on, observer_tau, observer_k, hysteresis_on, play_width, play_limit, ramp_s,
        release_k, fallback_on, fallback_tau, fallback_k,
    ) = P  # fmt: skip
    (
        integ, sat, free, last_error, last_phi_r, inertia_eff, started, filt_x, filt_xd,
        rel_dir, rel_lp, rel_dwell, rel_engaged, g_est, play_dir, play_ext, ramp, fb_res, fb_w,
        fb_entry,
    ) = S  # fmt: skip
    if not has_ve:
        fve0 = 0.0
        fve1 = 0.0
        fve2 = 0.0
    th, ph, r = q0, q1, q2
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    ff0, ff1, ff2 = jt_times_trig(ct, st, cp, sp, r, fve0, fve1, fve2)
    tu0, tu1, tu2 = jt_a_times_cos(cp, r, fu0, fu1, fu2)
    e0, e1, e2 = ff0 + tu0, ff1 + tu1, ff2 + tu2
    last_error = (e0, e1, e2)
    last_phi_r = (ph, r)
    l0, l1, l2 = limits

    if mode_off:  # (Sec. 4.1): reset, brakes at Kb·|τ_ve|, motor 0
        b0, b1, b2 = open_loop_brake_torques(kb[0], kb[1], kb[2], l0, l1, l2, ff0, ff1, ff2)
        ramp, a0, a1, a2, a3 = ramp_step(ramp_s, ramp, dt, b0, b1, b2, 0.0)
        S = (
            _Z3, _Z3, _F3, last_error, last_phi_r, inertia_eff, False, filt_x, filt_xd,
            _Z3, _Z3, _Z3, _T3, g_est, play_dir, play_ext, ramp, fb_res, fb_w, fb_entry,
        )  # fmt: skip
        return S, a0, a1, a2, a3, ff0, ff1, ff2, False, False, False, False

    lev0, lev1, lev2 = r * cp, r, 1.0
    sp0, sp1, sp2 = 0.0, 0.0, 0.0
    if not has_ve:  # free motion: no brake from the controller, integrators reset
        integ = _Z3
        sat = _Z3
        free = _T3
        if filtered:
            rel_dir, rel_lp, rel_dwell, rel_engaged = _Z3, _Z3, _Z3, _T3
        u0, u1, u2 = 0.0, 0.0, 0.0
    else:
        sp0, sp1, sp2 = abs(qd0) * lev0, abs(qd1) * lev1, abs(qd2)
        # the gains: Table III, or scheduled by the inertia ratio
        if schedule_on:
            ref_y, ref_p, i0, i1, m_s, m_s2, lo, hi = schedule
            i_y, i_p, _ = joint_inertias_cos(cp, r, i0, i1, m_s, m_s2)
            rho0, rho1, rho2 = schedule_ratio(ref_y, ref_p, i_y, i_p, lo, hi)
            g0k = scheduled_gains(gains[0][0], gains[0][1], gains[0][2], rho0)
            g1k = scheduled_gains(gains[1][0], gains[1][1], gains[1][2], rho1)
            g2k = scheduled_gains(gains[2][0], gains[2][1], gains[2][2], rho2)
        else:
            g0k = (gains[0][0], gains[0][1], gains[0][2])
            g1k = (gains[1][0], gains[1][1], gains[1][2])
            g2k = (gains[2][0], gains[2][1], gains[2][2])
        if filtered:
            tau_r, lo_r, hi_r, dwell_r = release_k
            a = dt / (tau_r + dt)
            d0, lp0, dw0, en0 = filtered_release_joint(
                a, lo_r, hi_r, dwell_r, dt, ff0, tu0, lev0,
                rel_dir[0], rel_lp[0], rel_dwell[0], rel_engaged[0],
            )  # fmt: skip
            d1, lp1, dw1, en1 = filtered_release_joint(
                a, lo_r, hi_r, dwell_r, dt, ff1, tu1, lev1,
                rel_dir[1], rel_lp[1], rel_dwell[1], rel_engaged[1],
            )  # fmt: skip
            d2, lp2, dw2, en2 = filtered_release_joint(
                a, lo_r, hi_r, dwell_r, dt, ff2, tu2, lev2,
                rel_dir[2], rel_lp[2], rel_dwell[2], rel_engaged[2],
            )  # fmt: skip
            rel_dir, rel_lp, rel_dwell = (d0, d1, d2), (lp0, lp1, lp2), (dw0, dw1, dw2)
            rel_engaged = (en0, en1, en2)
        fw0, fw1, fw2 = ff0, ff1, ff2
        ie0, ie1, ie2 = 0.0, 0.0, 0.0
        if needs_acc:  # M̂ q̈ of the state-variable differentiator
            if not started:
                filt_x = (qd0, qd1, qd2)
                filt_xd = _Z3
                started = True
            else:
                k1, k2 = omega * omega * dt, 2.0 * omega * dt
                x0, xd0 = differentiator_step(k1, k2, dt, filt_x[0], filt_xd[0], qd0)
                x1, xd1 = differentiator_step(k1, k2, dt, filt_x[1], filt_xd[1], qd1)
                x2, xd2 = differentiator_step(k1, k2, dt, filt_x[2], filt_xd[2], qd2)
                filt_x, filt_xd = (x0, x1, x2), (xd0, xd1, xd2)
            in0, in1, in2 = joint_inertias_cos(
                cp, r, inertia_est[0], inertia_est[1], inertia_est[2], inertia_est[3]
            )
            m0, m1, m2 = in0 * filt_xd[0], in1 * filt_xd[1], in2 * filt_xd[2]
            if ff_gain > 0.0:
                fw0 = inertia_feed_forward_joint(ff0, m0, ff_gain)
                fw1 = inertia_feed_forward_joint(ff1, m1, ff_gain)
                fw2 = inertia_feed_forward_joint(ff2, m2, ff_gain)
            ie0, ie1, ie2 = inertia_efforts((qd0, qd1, qd2), (m0, m1, m2))
        inertia_eff = (ie0, ie1, ie2)
        u0, _, fr0, i0n, s0n = track_joint(
            dt, g0k[0], g0k[1], g0k[2], gains[0][3], fw0, e0, tu0, sp0, ie0,
            gate, threshold, filtered, rel_engaged[0], band_on, band_gain[0], integ[0], sat[0],
        )  # fmt: skip
        u1, _, fr1, i1n, s1n = track_joint(
            dt, g1k[0], g1k[1], g1k[2], gains[1][3], fw1, e1, tu1, sp1, ie1,
            gate, threshold, filtered, rel_engaged[1], band_on, band_gain[1], integ[1], sat[1],
        )  # fmt: skip
        u2, _, fr2, i2n, s2n = track_joint(
            dt, g2k[0], g2k[1], g2k[2], gains[2][3], fw2, e2, tu2, sp2, ie2,
            gate, threshold, filtered, rel_engaged[2], band_on, band_gain[2], integ[2], sat[2],
        )  # fmt: skip
        integ, sat, free = (i0n, i1n, i2n), (s0n, s1n, s2n), (fr0, fr1, fr2)

    # Linear axis: (2) + (8) + (12), the static-friction assist, then (9).
    fc, b, alpha, kc, m, g = compensation
    f_comp = compensation_force(qd2, ph, u2, fc, b, alpha, kc, m, g)
    fs_hat, static_gain, static_speed, static_band = static
    if fs_hat > 0.0:
        f_comp += static_friction_assist(qd2, fu0, fs_hat, static_gain, static_speed, static_band)
    motor, b2, motor_mode = hybrid_switch(
        f_comp, fu0, switch[0], switch[1], switch[2], switch[3], switch[4]
    )
    # Actuator maps: this step's ĝ divide the table torques, then learn for the next
    g0, g1, g2 = g_est
    if g2 != 1.0:
        b2 /= g2
        b2 = l2 if l2 < b2 else b2
    eff0, eff1 = abs(u0), abs(u1)
    eff2 = 0.0 if motor_mode else abs(f_comp)
    if has_ve and observer_on:
        min_speed, floor_n, lo_g, hi_g = observer_k
        n0, n1, n2 = g0, g1, g2
        if observer_tau[0] > 0.0:
            n0 = brake_gain_update(
                dt, observer_tau[0], min_speed, floor_n, lo_g, hi_g,
                ff0, e0, eff0, sp0, lev0, free[0], g0,
            )  # fmt: skip
        if observer_tau[1] > 0.0:
            n1 = brake_gain_update(
                dt, observer_tau[1], min_speed, floor_n, lo_g, hi_g,
                ff1, e1, eff1, sp1, lev1, free[1], g1,
            )  # fmt: skip
        if observer_tau[2] > 0.0:
            n2 = brake_gain_update(
                dt, observer_tau[2], min_speed, floor_n, lo_g, hi_g,
                ff2, e2, eff2, sp2, lev2, free[2], g2,
            )  # fmt: skip
        g_est = (n0, n1, n2)
    b0 = kb[0] * abs(u0) / g0
    b0 = l0 if l0 < b0 else b0
    b1 = kb[1] * abs(u1) / g1
    b1 = l1 if l1 < b1 else b1
    if hysteresis_on:
        pd0, pd1, pd2 = play_dir
        pe0, pe1, pe2 = play_ext
        if play_width[0] > 0.0:
            pd0, pe0, b0 = inverse_play(play_width[0], play_limit[0], pd0, pe0, b0)
        if play_width[1] > 0.0:
            pd1, pe1, b1 = inverse_play(play_width[1], play_limit[1], pd1, pe1, b1)
        if play_width[2] > 0.0:
            pd2, pe2, b2 = inverse_play(play_width[2], play_limit[2], pd2, pe2, b2)
        play_dir, play_ext = (pd0, pd1, pd2), (pe0, pe1, pe2)
    if fallback_on and has_ve:  # this step's weights, then this step's residual
        floor_f, onset, full, entry_s, after_s = fallback_k
        ew0, ew1, ew2 = fb_entry
        gf0, gf1, gf2 = free
        if fallback_tau[0] > 0.0:
            ew0, gf0 = fallback_entry(dt, entry_s, after_s, ff0, gf0, ew0)
        if fallback_tau[1] > 0.0:
            ew1, gf1 = fallback_entry(dt, entry_s, after_s, ff1, gf1, ew1)
        if fallback_tau[2] > 0.0:
            ew2, gf2 = fallback_entry(dt, entry_s, after_s, ff2, gf2, ew2)
        fb_entry = (ew0, ew1, ew2)
        o0, o1, o2 = open_loop_brake_torques(kb[0], kb[1], kb[2], l0, l1, l2, ff0, ff1, ff2)
        b0, b1, b2, motor = fallback_blend(
            fb_w[0], fb_w[1], fb_w[2], gf0, gf1, gf2, b0, b1, b2, motor, o0, o1, o2
        )
        span = full - onset
        r0, r1, r2 = fb_res
        w0, w1, w2 = fb_w
        if fallback_tau[0] > 0.0:
            r0, w0 = fallback_update(
                dt, fallback_tau[0], floor_f, onset, span,
                ff0, e0, eff0, inertia_eff[0], lev0, gf0, r0, w0,
            )  # fmt: skip
        if fallback_tau[1] > 0.0:
            r1, w1 = fallback_update(
                dt, fallback_tau[1], floor_f, onset, span,
                ff1, e1, eff1, inertia_eff[1], lev1, gf1, r1, w1,
            )  # fmt: skip
        if fallback_tau[2] > 0.0:
            r2, w2 = fallback_update(
                dt, fallback_tau[2], floor_f, onset, span,
                ff2, e2, eff2, inertia_eff[2], lev2, gf2, r2, w2,
            )  # fmt: skip
        fb_res, fb_w = (r0, r1, r2), (w0, w1, w2)
    elif fallback_on:  # no VE: free space for the entry clocks
        entry_s, after_s = fallback_k[3], fallback_k[4]
        ew0, ew1, ew2 = fb_entry
        if fallback_tau[0] > 0.0:
            ew0, _ = fallback_entry(dt, entry_s, after_s, 0.0, free[0], ew0)
        if fallback_tau[1] > 0.0:
            ew1, _ = fallback_entry(dt, entry_s, after_s, 0.0, free[1], ew1)
        if fallback_tau[2] > 0.0:
            ew2, _ = fallback_entry(dt, entry_s, after_s, 0.0, free[2], ew2)
        fb_entry = (ew0, ew1, ew2)
    ramp, a0, a1, a2, a3 = ramp_step(ramp_s, ramp, dt, b0, b1, b2, motor)
    S = (
        integ, sat, free, last_error, last_phi_r, inertia_eff, started, filt_x, filt_xd,
        rel_dir, rel_lp, rel_dwell, rel_engaged, g_est, play_dir, play_ext, ramp, fb_res, fb_w,
        fb_entry,
    )  # fmt: skip
    return S, a0, a1, a2, a3, u0, u1, u2, free[0], free[1], free[2], motor_mode
