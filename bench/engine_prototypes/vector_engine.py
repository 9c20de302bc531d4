"""Candidate (b): the plant substep and the paper's controller over N trials at once (numpy
arrays of shape (N,), one element per trial, per-trial plant and controller parameters).

Covers: :meth:`SimulatedBAM._substeps` (steps 1-4) given each trial's brake targets and
normals, and the paper's law (ControllerParams.paper()). Not covered: ``BrakeBank.set_current``
(hysteresis plays + static curve), the sensors, the operator, the VE, the driver core, the
default controller's five stages — each would need an array form too.

Reused as they are (already written for floats *and* arrays): kinematics ``trig``, ``jt_times``,
``jt_a_times``, ``joint_inertias``; ``force_tracking.paper_band``; ``friction.linear_axis_total``.
Second implementations (branches → masks, :func:`numpy.where`): the joints' Karnopp and end-stop
solves (joint_friction's four functions), ``force_tracking.track`` and ``add_unwinding``, the
switch (9), the energy cap. Trials that end early would be masked out (not prototyped).
"""

# ruff: noqa: E501, B023, E741  (prototype: long table lines; lambdas called in their loop turn)

from __future__ import annotations

from typing import Any

import numpy as np

from bam_control.force_tracking import paper_band
from bam_control.friction import linear_axis_total
from bam_control.kinematics import joint_inertias, jt_a_times, jt_times, trig
from bam_sim.joint_friction import STICK_VELOCITY_MPS

A = Any  # an (N,) float64 array
W = np.where


def revolute_karnopp(imp: A, K: A, h: float, C: A) -> tuple[A, A]:
    """joint_friction.revolute_karnopp over arrays."""
    hc = h * C
    up, dn = imp > hc, imp < -hc
    v = W(up, (imp - hc) / K, W(dn, (imp + hc) / K, 0.0))
    f = W(up, -C, W(dn, C, -imp / h))
    return v, f


def linear_karnopp(imp: A, K: A, h: float, Cs: A, Cb: A, a: A, v_prev: A, s: A) -> tuple[A, A, A]:
    """joint_friction.linear_karnopp over arrays (its Newton stopping rule per element)."""
    sv = STICK_VELOCITY_MPS
    big = np.abs(imp)
    hst = h * (s * Cs + Cb)
    stick0 = (big <= hst) & ((v_prev * imp <= 0.0) | ((-sv < v_prev) & (v_prev < sv)))
    hcs, hcb = h * Cs, h * Cb
    hcsa = hcs * a
    u = np.maximum((big - hst) / K, 0.0)
    active = big > hcb
    u = W(active, u, 0.0)
    run = active & ~stick0
    for _ in range(30):
        if not run.any():
            break
        th = np.tanh(a * u)
        g = K * u + hcs * th + hcb - big
        du = -g / (K + hcsa * (1.0 - th * th))
        u = W(run, u + du, u)
        run &= ~(du < 1e-15 * (1.0 + u))
    u = W(u < 0.0, 0.0, u)
    stick = stick0 | ((u < sv) & (big <= hst))
    fcoul = Cs * np.tanh(a * u)
    pos = imp > 0.0
    v = W(stick, 0.0, W(pos, u, -u))
    fc = W(stick, -imp / h, W(pos, -fcoul, fcoul))
    fb = W(stick, 0.0, W(pos, -Cb, Cb))
    return v, fc, fb


def _stop(q: A, lo: A, hi: A, k: A, d: A, h: float, v: A, solve: Any) -> tuple[A, ...]:
    """The end-stop branch of solve_*_joint: (use, results of the contact solve, stop force)."""
    qn = q + h * v
    below, above = qn < lo, qn > hi
    pen = W(below, lo - q, q - hi)
    F0 = W(below, k * pen, -k * pen)
    D = W(pen > 0.0, k * h + d, k * h)
    res = solve(h * F0, h * D)
    fs = F0 - D * res[0]
    use = (below & (fs >= 0.0)) | (above & (fs <= 0.0))
    return use, res, fs


def plant_substeps(n: int, h: float, S: dict[str, A], C: dict[str, A], u: dict[str, A]) -> None:
    """``n`` substeps of all trials in place on the state ``S``; ``C`` per-trial constants,
    ``u`` the period's inputs (fx fy fz tau_cmd targets tg0..2, xi (n, N), lag/noise factors)."""
    th, ph, r, vth, vph, vr = S["th"], S["ph"], S["r"], S["vth"], S["vph"], S["vr"]
    motor_tau, lv0, lv1, lv2, w = S["motor_tau"], S["lv0"], S["lv1"], S["lv2"], S["w"]
    fx, fy, fz, tau_cmd = u["fx"], u["fy"], u["fz"], u["tau_cmd"]
    tg0, tg1, tg2, xi = u["tg0"], u["tg1"], u["tg2"], u["xi"]
    lag, na, nb, ma = C["brake_lag"], C["noise_a"], C["noise_b"], C["motor_alpha"]
    b0, b1, b2 = C["b0"], C["b1"], C["b2"]
    drag = C["drag"]
    cs = trig(th, ph)
    Mth, Mph, Mr = joint_inertias(ph, r, C["i0"], C["i1"], C["i2"], C["i3"], cs)
    for s in range(n):
        _, _, cos_ph, sin_ph = cs
        ke_start = 0.5 * (Mth * vth * vth + Mph * vph * vph + Mr * vr * vr)
        motor_tau = motor_tau + (tau_cmd - motor_tau) * ma
        f_motor = motor_tau / C["km"]
        lv0 = lv0 + (tg0 - lv0) * lag
        lv1 = lv1 + (tg1 - lv1) * lag
        lv2 = lv2 + (tg2 - lv2) * lag
        brake0, brake1, brake2 = (
            (drag + lv0) / C["kb0"],
            (drag + lv1) / C["kb1"],
            (drag + lv2) / C["kb2"],
        )
        w = na * w + nb * xi[s]
        coulomb_lin = np.maximum(C["fc_lin"] + w, 0.0)
        hand0, hand1, hand2 = jt_times(th, ph, r, fx, fy, fz, cs)
        grav2 = -C["mg"] * sin_ph
        bal1 = -(C["gmu0"] + C["gmu1"] * r) * cos_ph - C["kappa"] * ph
        bal2 = -C["gmu1"] * sin_ph
        m_grip = C["i2"]
        dT1 = -(m_grip * r * r) * cos_ph * sin_ph * vth * vth
        dT2 = m_grip * r * (cos_ph * cos_ph * vth * vth + vph * vph)
        cap0 = C["fc0"] + brake0
        imp0 = Mth * vth + h * hand0
        K0 = Mth + h * b0
        v0, f0 = revolute_karnopp(imp0, K0, h, cap0)
        use, (vb, fb), fs = _stop(th, C["lo0"], C["hi0"], C["k0"], C["d0"], h, v0,
                                  lambda hF, hD: revolute_karnopp(imp0 + hF, K0 + hD, h, cap0))  # fmt: skip
        v0, f0, stop0 = W(use, vb, v0), W(use, fb, f0), W(use, fs, 0.0)
        cap1 = C["fc1"] + brake1
        imp1 = Mph * vph + h * (hand1 + bal1 + dT1)
        K1 = Mph + h * b1
        v1, f1 = revolute_karnopp(imp1, K1, h, cap1)
        use, (vb, fb), fs = _stop(ph, C["lo1"], C["hi1"], C["k1"], C["d1"], h, v1,
                                  lambda hF, hD: revolute_karnopp(imp1 + hF, K1 + hD, h, cap1))  # fmt: skip
        v1, f1, stop1 = W(use, vb, v1), W(use, fb, f1), W(use, fs, 0.0)
        imp2 = Mr * vr + h * (hand2 + grav2 + bal2 + f_motor + dT2)
        K2 = Mr + h * b2
        ha, sr = C["half_alpha"], C["static_ratio"]
        v2, f2, fb2 = linear_karnopp(imp2, K2, h, coulomb_lin, brake2, ha, vr, sr)
        qn = r + h * v2
        stop2 = np.zeros_like(v2)
        if ((qn < C["lo2"]) | (qn > C["hi2"])).any():
            use, (vb, fcb, fbb), fs = _stop(
                r, C["lo2"], C["hi2"], C["k2"], C["d2"], h, v2,
                lambda hF, hD: linear_karnopp(imp2 + hF, K2 + hD, h, coulomb_lin, brake2, ha, vr, sr),
            )  # fmt: skip
            v2, f2, fb2, stop2 = W(use, vb, v2), W(use, fcb, f2), W(use, fbb, fb2), W(use, fs, 0.0)
        dq0, dq1, dq2 = h * v0, h * v1, h * v2
        with np.errstate(divide="ignore", invalid="ignore"):
            sh0 = W(cap0 > 0.0, brake0 / cap0, 0.0)
            sh1 = W(cap1 > 0.0, brake1 / cap1, 0.0)
        m0, m1, m2 = dq0 != 0.0, dq1 != 0.0, dq2 != 0.0
        wb = 0.0 + W(m0, f0 * sh0 * dq0, 0.0) + W(m1, f1 * sh1 * dq1, 0.0) + W(m2, fb2 * dq2, 0.0)
        wf = (
            0.0
            + W(m0, (f0 * (1.0 - sh0) - b0 * v0) * dq0, 0.0)
            + W(m1, (f1 * (1.0 - sh1) - b1 * v1) * dq1, 0.0)
            + W(m2, (f2 - b2 * v2) * dq2, 0.0)
        )
        wm, wg = f_motor * dq2, grav2 * dq2
        wbal = bal1 * dq1 + bal2 * dq2
        wh = hand0 * dq0 + hand1 * dq1 + hand2 * dq2
        ws = stop0 * dq0 + stop1 * dq1 + stop2 * dq2
        S["w_brakes"] += wb
        S["w_friction"] += wf
        S["w_motor"] += wm
        S["w_gravity"] += wg
        S["w_balance"] += wbal
        S["w_hand"] += wh
        S["w_stops"] += ws
        p0, p1, p2 = Mth * v0, Mph * v1, Mr * v2
        th, ph, r = th + dq0, ph + dq1, r + dq2
        cs = trig(th, ph)
        Mth, Mph, Mr = joint_inertias(ph, r, C["i0"], C["i1"], C["i2"], C["i3"], cs)
        v0, v1, v2 = p0 / Mth, p1 / Mph, p2 / Mr
        ke_end = 0.5 * (p0 * v0 + p1 * v1 + p2 * v2)
        allowed = ke_start + wb + wf + wm + wg + wbal + wh + ws
        cap = ke_end > allowed
        if cap.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                scale = W(allowed > 0.0, np.sqrt(np.abs(allowed / ke_end)), 0.0)
            v0, v1, v2 = W(cap, v0 * scale, v0), W(cap, v1 * scale, v1), W(cap, v2 * scale, v2)
            ke_end = W(cap, 0.5 * (Mth * v0 * v0 + Mph * v1 * v1 + Mr * v2 * v2), ke_end)
        S["w_num"] += ke_end - allowed
        vth, vph, vr = v0, v1, v2
    S.update(th=th, ph=ph, r=r, vth=vth, vph=vph, vr=vr, motor_tau=motor_tau)
    S.update(lv0=lv0, lv1=lv1, lv2=lv2, w=w)


def _unwind(target: A, other: A, inc: A) -> tuple[A, A]:
    """force_tracking.add_unwinding over arrays."""
    opp = other * inc < 0.0
    small = np.abs(inc) <= np.abs(other)
    inc2 = W(opp & ~small, inc + other, inc)
    return W(opp & small, target, target + inc2), W(opp, W(small, other + inc, 0.0), other)


def _track(
    u: A, f: A, e: A, I: A, S: A, kp_ki: A, kis: A, lower: A, upper: A, dt: float
) -> tuple[A, A, A]:
    """force_tracking.track over arrays."""
    inc_i = kp_ki * e * dt
    nz = f != 0.0
    sgn = W(f > 0.0, 1.0, -1.0)
    s = u * sgn
    ua = W(s <= 0.0, 0.0, W(s < lower, sgn * lower, W(s > upper, sgn * upper, u)))
    inside = (lower <= s) & (s <= upper)
    d = inc_i * sgn
    rup, rlo = upper - s, s - lower
    inc_nz = W(
        d > 0.0,
        W(rup <= 0.0, 0.0, W(d > rup, sgn * rup, inc_i)),
        W(d < 0.0, W(rlo <= 0.0, 0.0, W(-d > rlo, -sgn * rlo, inc_i)), inc_i),
    )
    inc_z = W(inc_i * u >= 0.0, 0.0, W(np.abs(inc_i) > np.abs(u), -u, inc_i))
    ua = W(nz, ua, 0.0)
    inside = W(nz, inside, u == 0.0)
    inc = W(nz, inc_nz, inc_z)
    I2, S2 = _unwind(I, S, inc)
    m = inc != 0.0
    I, S = W(m, I2, I), W(m, S2, S)
    g = kis * dt
    inc_s = np.minimum(g, 1.0) * (f - u)  # min(g, 1): (g if g < 1 else 1)
    S2, I2 = _unwind(S, I, inc_s)
    return ua, W(inside, I, I2), W(inside, S, S2)


def paper_law(dt: float, q: A, qd: A, fu: A, fve: A, g: dict[str, A], st: dict[str, A]) -> A:
    """The paper's controller over trials: q, qd, fu, fve (3, N); returns the actuator (4, N)."""
    th, ph, r = q
    cs = trig(th, ph)
    ff = jt_times(th, ph, r, fve[0], fve[1], fve[2], cs)
    tu = jt_a_times(ph, r, fu[0], fu[1], fu[2], cs)
    ua = []
    for j in range(3):
        f, e = ff[j], ff[j] + tu[j]
        u = f + g["kp"][j] * e + st["I"][j] + st["S"][j]
        free = u * tu[j] >= g["threshold"]
        lower, upper = paper_band(np.abs(f), g["eta"][j])
        a, i_new, s_new = _track(
            u, f, e, st["I"][j], st["S"][j], g["kp_ki"][j], g["kis"][j], lower, upper, dt
        )
        ua.append(W(free, 0.0, a))
        st["I"][j] = W(free, 0.0, i_new)
        st["S"][j] = W(free, 0.0, s_new)
    f_comp = linear_axis_total(qd[2], ph, ua[2], *g["comp"])
    motor_mode = f_comp * fu[0] >= g["delta"]
    motor = np.clip(g["km"] * f_comp, -g["mlim"], g["mlim"])
    b2 = np.minimum(g["kbl"] * np.abs(f_comp), g["blim"])
    out = np.empty((4, len(th)))
    out[0] = np.minimum(g["kb_yaw"] * np.abs(ua[0]) / 1.0, g["l0"])
    out[1] = np.minimum(g["kb_pitch"] * np.abs(ua[1]) / 1.0, g["l1"])
    out[2] = W(motor_mode, 0.0, b2)
    out[3] = W(motor_mode, motor, 0.0)
    return out
