"""Candidate (a), the plant: :meth:`bam_sim.plant.SimulatedBAM._substeps` as one plain function
over floats, compiled with numba's ``@njit`` when numba is importable, else run as it is.

What it covers: the physics substep loop (plant docstring steps 1-4: impulses, the joints'
implicit friction/brake/end-stop solve, works, drift, energy cap). What it does not: the
per-period Python of ``SimulatedBAM.step`` (input checks, ``BrakeBank.set_current``'s hysteresis
and static curve), the noise's block draws (the normals are handed in), the sensors.

The joints' solvers are *the* functions of :mod:`bam_sim.joint_friction` and the kinematics the
one formula ``bam_control.kinematics._at`` (Aᵀ f), compiled with ``numba.njit(function)``: no
second implementation of a law. The loop body is today's ``_substeps`` body with the object's
attributes packed into two float64 arrays (``STATE``, ``CONST``); trig/M(q) are written inline
because ``kinematics.trig`` dispatches on Python types (numba cannot type that) — two lines.

``install(plant)`` swaps a plant's ``_substeps`` for this kernel (a bench-only patch), so the
batch closed loop runs unchanged around it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from compiled_controller import compile_with

from bam_control.kinematics import _at
from bam_sim.joint_friction import (
    linear_karnopp,
    revolute_karnopp,
    solve_linear_joint,
    solve_revolute_joint,
)

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # the pure-Python fallback: the same function, interpreted
    numba = None
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "install", "substeps"]


def _jit(fn: Any, enabled: bool, **deps: Any) -> Any:
    return compile_with(fn, enabled, **deps)


# STATE (19): th ph r vth vph vr motor_tau lv0 lv1 lv2 noise_w, works (8):
#   brakes friction motor gravity balance hand stops num
# CONST (31): see _pack_const


def _make_kernel(jit: bool) -> Any:
    at = _jit(_at, jit)
    lk = _jit(linear_karnopp, jit)
    srj = _jit(solve_revolute_joint, jit, revolute_karnopp=_jit(revolute_karnopp, jit))
    slj = _jit(solve_linear_joint, jit, linear_karnopp=lk)
    cos, sin, sqrt = math.cos, math.sin, math.sqrt

    def substeps(n, h, st, c, fx, fy, fz, tau_cmd, xi, noise_a, noise_b, brake_lag):
        th, ph, r, vth, vph, vr = st[0], st[1], st[2], st[3], st[4], st[5]
        motor_tau, lv0, lv1, lv2, w = st[6], st[7], st[8], st[9], st[10]
        w_brakes, w_friction, w_motor, w_gravity = st[11], st[12], st[13], st[14]
        w_balance, w_hand, w_stops, w_num = st[15], st[16], st[17], st[18]
        m_grip, kb0, kb1, kb2, fc0, fc1, fc_lin = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
        b0, b1, b2, lo0, lo1, lo2, hi0, hi1, hi2 = (
            c[7],
            c[8],
            c[9],
            c[10],
            c[11],
            c[12],
            c[13],
            c[14],
            c[15],
        )
        k0, k1, k2, d0, d1, d2 = c[16], c[17], c[18], c[19], c[20], c[21]
        mg, gmu0, gmu1, kappa, km, half_alpha, static_ratio = (
            c[22],
            c[23],
            c[24],
            c[25],
            c[26],
            c[27],
            c[28],
        )
        motor_alpha, drag = c[29], c[30]
        tg0, tg1, tg2 = c[31], c[32], c[33]
        i0, i1, i2, i3 = c[34], c[35], c[36], c[37]
        neg_mg, neg_gmu1 = -mg, -gmu1
        hb0, hb1, hb2 = h * b0, h * b1, h * b2
        ct, sn, cos_ph, sin_ph = cos(th), sin(th), cos(ph), sin(ph)
        mr2 = i2 * r * r
        Mth, Mph, Mr = i0 + mr2 * cos_ph * cos_ph, i1 + mr2, i3
        for s in range(n):
            ke_start = 0.5 * (Mth * vth * vth + Mph * vph * vph + Mr * vr * vr)
            motor_tau += (tau_cmd - motor_tau) * motor_alpha
            f_motor = motor_tau / km
            lv0 += (tg0 - lv0) * brake_lag
            lv1 += (tg1 - lv1) * brake_lag
            lv2 += (tg2 - lv2) * brake_lag
            brake0 = (drag + lv0) / kb0
            brake1 = (drag + lv1) / kb1
            brake2 = (drag + lv2) / kb2
            w = noise_a * w + noise_b * xi[s]
            coulomb_lin = fc_lin + w
            if coulomb_lin < 0.0:
                coulomb_lin = 0.0
            f_r, f_theta, f_phi = at(ct, sn, cos_ph, sin_ph, fx, fy, fz)
            hand0, hand1, hand2 = r * cos_ph * f_theta, r * f_phi, f_r
            grav2 = neg_mg * sin_ph
            bal1 = -(gmu0 + gmu1 * r) * cos_ph - kappa * ph
            bal2 = neg_gmu1 * sin_ph
            dT1 = -(m_grip * r * r) * cos_ph * sin_ph * vth * vth
            dT2 = m_grip * r * (cos_ph * cos_ph * vth * vth + vph * vph)
            cap0 = fc0 + brake0
            imp0 = Mth * vth + h * hand0
            hc = h * cap0
            if imp0 > hc:
                v0, f0 = (imp0 - hc) / (Mth + hb0), -cap0
            elif imp0 < -hc:
                v0, f0 = (imp0 + hc) / (Mth + hb0), cap0
            else:
                v0, f0 = 0.0, -imp0 / h
            stop0 = 0.0
            q_end = th + h * v0
            if q_end < lo0 or q_end > hi0:
                v0, f0, stop0 = srj(Mth, imp0, h, b0, cap0, th, lo0, hi0, k0, d0)
            cap1 = fc1 + brake1
            imp1 = Mph * vph + h * (hand1 + bal1 + dT1)
            hc = h * cap1
            if imp1 > hc:
                v1, f1 = (imp1 - hc) / (Mph + hb1), -cap1
            elif imp1 < -hc:
                v1, f1 = (imp1 + hc) / (Mph + hb1), cap1
            else:
                v1, f1 = 0.0, -imp1 / h
            stop1 = 0.0
            q_end = ph + h * v1
            if q_end < lo1 or q_end > hi1:
                v1, f1, stop1 = srj(Mph, imp1, h, b1, cap1, ph, lo1, hi1, k1, d1)
            imp2 = Mr * vr + h * (hand2 + grav2 + bal2 + f_motor + dT2)
            v2, f2, fb2 = lk(imp2, Mr + hb2, h, coulomb_lin, brake2, half_alpha, vr, static_ratio)
            stop2 = 0.0
            q_end = r + h * v2
            if q_end < lo2 or q_end > hi2:
                v2, f2, fb2, stop2 = slj(
                    Mr, imp2, h, b2, coulomb_lin, brake2, half_alpha, vr, static_ratio, r, lo2,
                    hi2, k2, d2,
                )  # fmt: skip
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
            p0, p1, p2 = Mth * v0, Mph * v1, Mr * v2
            th += dq0
            ph += dq1
            r += dq2
            ct, sn, cos_ph, sin_ph = cos(th), sin(th), cos(ph), sin(ph)
            mr2 = i2 * r * r
            Mth, Mph, Mr = i0 + mr2 * cos_ph * cos_ph, i1 + mr2, i3
            v0, v1, v2 = p0 / Mth, p1 / Mph, p2 / Mr
            ke_end = 0.5 * (p0 * v0 + p1 * v1 + p2 * v2)
            allowed = ke_start + wb + wf + wm + wg + wbal + wh + ws
            if ke_end > allowed:
                scale = sqrt(allowed / ke_end) if allowed > 0.0 else 0.0
                v0 *= scale
                v1 *= scale
                v2 *= scale
                ke_end = 0.5 * (Mth * v0 * v0 + Mph * v1 * v1 + Mr * v2 * v2)
            w_num += ke_end - allowed
            vth, vph, vr = v0, v1, v2
        st[0], st[1], st[2], st[3], st[4], st[5] = th, ph, r, vth, vph, vr
        st[6], st[7], st[8], st[9], st[10] = motor_tau, lv0, lv1, lv2, w
        st[11], st[12], st[13], st[14] = w_brakes, w_friction, w_motor, w_gravity
        st[15], st[16], st[17], st[18] = w_balance, w_hand, w_stops, w_num
        st[19], st[20], st[21], st[22] = ct, sn, cos_ph, sin_ph

    return _jit(substeps, jit)


substeps = _make_kernel(True)
"""The compiled kernel (numba), or the interpreted function when numba is missing."""
substeps_py = _make_kernel(False)
"""The same function, never compiled (the fallback)."""


def install(plant: Any, kernel: Any = substeps) -> None:
    """Replace ``plant._substeps`` (a :class:`bam_sim.plant.SimulatedBAM`) by ``kernel``: the
    object's state is packed into arrays around one kernel call per control period."""
    st = np.zeros(23)
    c = np.zeros(38)
    p = plant
    c[0] = p._mm
    c[1:4], c[4:7], c[7:10] = p._kb, p._fc, p._b
    c[10:13], c[13:16], c[16:19], c[19:22] = p._lo, p._hi, p._ks, p._ds
    c[22:29] = (p._mg, p._gmu0, p._gmu1, p._kappa, p._km, p._half_alpha, p._static_ratio)
    c[34:38] = p._inertia
    brakes = p._brakes
    drag = brakes.params.residual_drag_Nm
    noise = p._noise
    xi = np.zeros(64)  # n ≤ 64 substeps per period

    def _substeps(n: int, h: float, fx: float, fy: float, fz: float, tau_cmd: float) -> None:
        st[0:3] = p._q
        st[3:6] = p._v
        st[6] = p._motor_tau
        st[7:10] = brakes.levels_Nm
        st[10] = noise.value
        st[11:19] = (
            p._w_brakes, p._w_friction, p._w_motor, p._w_gravity, p._w_balance, p._w_hand,
            p._w_stops, p._w_num,
        )  # fmt: skip
        c[29], c[30] = p._motor_alpha, drag
        c[31:34] = brakes.targets_Nm
        brake_lag = brakes.lag_factor(h)
        if h != noise._dt:  # BandLimitedNoise.advance's coefficients, the same arithmetic
            noise._dt = h
            noise._a = math.exp(-2.0 * math.pi * noise.cutoff_hz * h)
            noise._b = noise.std * math.sqrt(1.0 - noise._a * noise._a)
        for s in range(n):  # the noise's k-th normal, its block refills as advance() does
            if noise._idx >= len(noise._buf):
                noise._buf = noise._rng.standard_normal(4096).tolist()
                noise._idx = 0
            xi[s] = noise._buf[noise._idx]
            noise._idx += 1
        kernel(n, h, st, c, fx, fy, fz, tau_cmd, xi, noise._a, noise._b, brake_lag)
        v = st.tolist()
        p._q, p._v, p._cs = v[0:3], v[3:6], (v[19], v[20], v[21], v[22])
        p._motor_tau = v[6]
        lv = brakes.levels_Nm
        lv[0], lv[1], lv[2] = v[7], v[8], v[9]
        noise.value = v[10]
        (
            p._w_brakes, p._w_friction, p._w_motor, p._w_gravity, p._w_balance, p._w_hand,
            p._w_stops, p._w_num,
        ) = v[11:19]  # fmt: skip

    plant._substeps = _substeps


def _replay(n, nsub, h, st, c, fh, tau, tg, xi, noise_a, noise_b, brake_lag, out):
    """``n`` periods of the kernel inside compiled code (no crossing per period): the plant's
    arithmetic alone, on recorded inputs (hand force (n, 3), motor command (n,), brake targets
    (n, 3), normals (n, nsub)); the state after each period into ``out`` (n, 23)."""
    for k in range(n):
        c[31], c[32], c[33] = tg[k, 0], tg[k, 1], tg[k, 2]
        substeps(
            nsub, h, st, c, fh[k, 0], fh[k, 1], fh[k, 2], tau[k], xi[k], noise_a, noise_b, brake_lag
        )
        out[k, :] = st


replay = numba.njit(cache=True)(_replay) if HAVE_NUMBA else _replay
"""The whole period loop compiled (numba) — what a one-call-per-trial engine would cost for the
plant's substeps."""


def pack(plant: Any) -> tuple[Any, Any]:
    """(STATE, CONST) arrays of a plant, as :func:`install`'s wrapper fills them."""
    p = plant
    st, c = np.zeros(23), np.zeros(38)
    c[0] = p._mm
    c[1:4], c[4:7], c[7:10] = p._kb, p._fc, p._b
    c[10:13], c[13:16], c[16:19], c[19:22] = p._lo, p._hi, p._ks, p._ds
    c[22:29] = (p._mg, p._gmu0, p._gmu1, p._kappa, p._km, p._half_alpha, p._static_ratio)
    c[34:38] = p._inertia
    c[30] = p._brakes.params.residual_drag_Nm
    st[0:3], st[3:6], st[6], st[7:10], st[10] = (
        p._q,
        p._v,
        p._motor_tau,
        p._brakes.levels_Nm,
        p._noise.value,
    )
    return st, c
