"""Candidate (a), the controller: one period of the paper's law (ControllerParams.paper(): (10),
(11), free mode, (12), (9), the brake maps), compiled with numba when importable.

Covers: the law of :meth:`InteractionController.step_lists` with ``ControllerParams.paper()``
(no stage beyond the paper). Not covered: the default controller's five stages
(static-friction assist, inertia band, free-mode gate, brake-gain observer, hysteresis
compensation), the enable ramp while ramping, input checks.

One implementation: ``force_tracking.track``, ``paper_band`` and ``add_unwinding`` are compiled
from their own code objects (:func:`compile_with` rebinds their globals to the compiled
callees); ``kinematics._at`` likewise. Written inline because they dispatch on Python types
(numba cannot type ``type(x) is float``): the sigmoid of (2) and the gravity hold of (8), two
lines (F̂ = kc F̂c tanh(α ṙ/2) + b̂ ṙ; m g sin φ).
"""

from __future__ import annotations

import math
import types
from typing import Any

import numpy as np

from bam_control import force_tracking, kinematics
from bam_control.band_modifiers import gain_table
from bam_control.params import ControllerParams

try:
    import numba

    HAVE_NUMBA = True
except ImportError:
    numba = None
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "PaperLaw", "compile_with"]


def compile_with(fn: Any, jit: bool, **deps: Any) -> Any:
    """``fn``'s own code with the globals ``deps`` rebound (their compiled versions), compiled
    with ``numba.njit`` (or returned as is when ``jit`` is False or numba is missing)."""
    if not (jit and HAVE_NUMBA):
        return fn
    g = {**fn.__globals__, **deps}
    clone = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    return numba.njit(cache=True)(clone)


def _make_kernel(jit: bool) -> Any:
    unwind = compile_with(force_tracking.add_unwinding, jit)
    track = compile_with(force_tracking.track, jit, add_unwinding=unwind)
    band = compile_with(force_tracking.paper_band, jit)
    at = compile_with(kinematics._at, jit)
    cos, sin, tanh = math.cos, math.sin, math.tanh

    def law(dt, q, qd, fu, fve, gains, k, state, out):
        """state: I(3), S(3); out: actuator(4), u(3), free(3), motor_mode, f_comp."""
        th, ph, r = q[0], q[1], q[2]
        ct, st, cp, sp = cos(th), sin(th), cos(ph), sin(ph)
        f_r, f_t, f_p = at(ct, st, cp, sp, fve[0], fve[1], fve[2])
        ff0, ff1, ff2 = r * cp * f_t, r * f_p, f_r  # Jᵀ f_ve
        tu0, tu1, tu2 = r * cp * fu[1], r * fu[2], fu[0]  # Jᵀ A f_u
        ff = (ff0, ff1, ff2)
        tu = (tu0, tu1, tu2)
        threshold = k[0]
        ua = [0.0, 0.0, 0.0]
        for j in range(3):
            kp, kp_ki, kis, eta = gains[j, 0], gains[j, 1], gains[j, 2], gains[j, 3]
            f = ff[j]
            e = ff[j] + tu[j]
            u = f + kp * e + state[j] + state[3 + j]
            if u * tu[j] >= threshold:
                out[7 + j] = 1.0
                state[j] = 0.0
                state[3 + j] = 0.0
                continue
            out[7 + j] = 0.0
            lower, upper = band(abs(f), eta)
            ua[j], state[j], state[3 + j] = track(
                u, f, e, state[j], state[3 + j], kp_ki, kis, lower, upper, dt
            )
        fc, b, alpha, kc, m, g = k[1], k[2], k[3], k[4], k[5], k[6]
        f_comp = (kc * fc) * tanh(0.5 * alpha * qd[2]) + b * qd[2] + m * g * sin(ph) + ua[2]
        delta, km, kbl, mlim, blim = k[7], k[8], k[9], k[10], k[11]
        if f_comp * fu[0] >= delta:
            tau = km * f_comp
            motor = mlim if tau > mlim else -mlim if tau < -mlim else tau
            b2 = 0.0
            mm = 1.0
        else:
            tb = kbl * abs(f_comp)
            b2 = tb if tb < blim else blim
            motor = 0.0
            mm = 0.0
        l0, l1 = k[12], k[13]
        b0 = k[15] * abs(ua[0]) / 1.0
        b0 = l0 if l0 < b0 else b0
        b1 = k[16] * abs(ua[1]) / 1.0
        b1 = l1 if l1 < b1 else b1
        out[0], out[1], out[2], out[3] = b0, b1, b2, motor
        out[4], out[5], out[6] = ua[0], ua[1], ua[2]
        out[10], out[11] = mm, f_comp

    return law if not (jit and HAVE_NUMBA) else numba.njit(cache=True)(law)


_KERNELS: dict[bool, Any] = {}


def kernel(jit: bool) -> Any:
    """The law, compiled once per process (``jit``) or interpreted."""
    if jit not in _KERNELS:
        _KERNELS[jit] = _make_kernel(jit)
    return _KERNELS[jit]


class PaperLaw:
    """The paper's controller as a kernel over float64 arrays (state I, S kept here)."""

    def __init__(self, p: ControllerParams, jit: bool = True) -> None:
        if p.mode != "on":
            raise ValueError("the prototype covers mode on")
        self.gains = np.array([tuple(g) for g in gain_table(p)], dtype=float)
        self.k = np.array(
            (p.free_threshold, *(p.fc_hat, p.b_hat, p.alpha, p.kc, p.mass_kg, p.gravity_mps2),
             p.delta, p.km_m, p.kb_linear_m, p.motor_torque_limit_nm, p.brake_torque_limit_nm[2],
             *p.brake_torque_limit_nm, p.kb_yaw, p.kb_pitch),
            dtype=float,
        )  # fmt: skip
        self.state = np.zeros(6)
        self.out = np.zeros(12)
        self._law = kernel(jit)
        self._q, self._qd, self._fu, self._fve = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)

    def step(self, dt: float, q: Any, qd: Any, fu: Any, fve: Any) -> list[float]:
        """One period from lists of floats; returns the actuator command (4,) as a list."""
        self._q[:], self._qd[:], self._fu[:], self._fve[:] = q, qd, fu, fve
        self._law(
            dt, self._q, self._qd, self._fu, self._fve, self.gains, self.k, self.state, self.out
        )
        return self.out[:4].tolist()


def _replay(law, n, dt, q, qd, fu, fve, gains, k, state, out, act):
    """``n`` periods of ``law`` inside compiled code on recorded inputs ((n, 3) each); the
    actuator command of each period into ``act`` (n, 4)."""
    for i in range(n):
        law(dt[i], q[i], qd[i], fu[i], fve[i], gains, k, state, out)
        act[i, :] = out[:4]


replay = numba.njit(cache=True)(_replay) if HAVE_NUMBA else _replay
"""The period loop compiled too (numba; ``law`` = ``kernel(True)``): the law's arithmetic alone."""
