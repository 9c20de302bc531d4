"""Magnetic-particle ("MR") brake model: coil current in, friction-torque capacity out.

This is the simulator's *truth* of the three Placid B15 brakes (``config/sim.yaml``
``plant.brake``). The driver never sees it: it turns commanded torques into coil currents through
its own look-up table (:mod:`bam_driver.brake_lut`, ``config/driver.yaml`` ``brake_lut``), which
a lab measures on a slowly rising current sweep (:func:`bam_sim.brake_dynamometer.measure_lut`)
— right on average, wrong by the hysteresis, by each unit's deviation and by drift.

Paper section 3: "MR brakes do not have a pure linear relationship between input current and
output torque. They exhibit hysteresis and have a slow mechanical response time (~15-25 ms)";
hardware.md: the B15 is a magnetic-particle brake, torque roughly proportional to coil current,
hysteresis between rising and falling current, some drag at zero current. Per brake, all torques
at the brake shaft (N·m), currents in A:

1. **amplifier**: the current-regulated amplifier clamps the setpoint to
   ``[0, rated_current_A]``; that is the coil current reported on ``/bam/actuator_state``
   (the coil's electrical time constant, ~1 ms, is neglected beside the magnetic lag);
2. **magnetic hysteresis** on the current, a Prandtl–Ishlinskii operator: the magnetizing
   current ``x = (1/N) Σ_k y_k`` of N play (backlash) operators of half-widths
   ``r_k = k·h/(N+1)``, ``y_k ← clip(y_k, i − r_k, i + r_k)``, ``y_k ≥ 0``, with
   ``h = hysteresis_A`` and ``N = hysteresis_plays``. On a major loop the rising and falling
   branches are ``h`` apart in current; the remanence after a peak grows with the peak (small
   minor loops have little), so the branch a lab measures after cycling to rated current is
   not the one a small command sees. The operator is rate independent (evaluated once per
   command);
3. **static curve** (threshold, linear region, saturation)::

       s(x)   = w ln(1 + e^{(x − i_th)/w}) − w ln(1 + e^{−i_th/w})    (smooth threshold, s(0) = 0)
       T*(x)  = σ (T_sat − drag) tanh(k s(x) / (T_sat − drag))

   with i_th = ``threshold_current_A`` (little torque below it: the particles must chain),
   w = ``knee_width_A``, k = ``torque_per_amp_NmpA`` (the slope of the linear region),
   T_sat = ``saturation_torque_nm`` (the asymptote) and σ = ``torque_scale`` of this unit
   (unit-to-unit variation and drift: σ = 1 is the brake the table was measured on);
4. **lag**: first order, exactly discretized, ``L ← L + (T* − L)(1 − e^{−Δt/τ})``,
   τ = ``time_constant_s`` (15-25 ms);
5. **capacity** ``drag + L`` (≥ 0): the torque the brake holds at rest and applies against the
   slip when slipping. Hysteresis and lag act on this *capacity* only; the plant's friction
   solver gives it the sign that opposes the relative motion, so the brake only ever
   dissipates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.kernel import law
from bam_sim.params import BrakeParams

__all__ = [
    "BrakeBank",
    "brake_lag_factor",
    "brake_lag_step",
    "brake_set_current",
    "static_torque_nm",
]


def static_torque_nm(params: BrakeParams, x_a: float, scale: float = 1.0) -> float:
    """The static curve T*(x) (N·m, without the drag) of magnetizing current ``x_a`` (A) for a
    unit of torque scale ``scale`` (step 3 of the module docstring)."""
    w, th = params.knee_width_A, params.threshold_current_A
    span = params.saturation_torque_nm - params.residual_drag_nm
    return _curve(x_a - th, w, _softplus(-th, w), scale * span, params.torque_per_amp_NmpA / span)


@law
def _softplus(z: float, w: float) -> float:
    """w ln(1 + e^{z/w}) without overflow."""
    u = z / w
    return z + w * math.log1p(math.exp(-u)) if u > 0.0 else w * math.log1p(math.exp(u))


@law
def _curve(z: float, w: float, s0: float, span: float, k_span: float) -> float:
    """span · tanh(k_span · (softplus_w(z) − s0)): the static curve with z = x − i_th."""
    return span * math.tanh(k_span * (_softplus(z, w) - s0))


@law
def brake_set_current(
    i_a: float,
    current_a: float,
    target_nm: float,
    plays: Any,
    base: int,
    radii: Any,
    inv_n: float,
    imax_a: float,
    threshold_a: float,
    w: float,
    s0: float,
    span_nm: float,
    k_span: float,
) -> tuple[float, float]:
    """One brake's new current setpoint ``i_a`` (A, ≥ 0): steps 1-3 of the module docstring.

    The amplifier clamps it to ``imax_a``; an unchanged current changes nothing (the operator is
    rate independent), else the play outputs ``plays[base + k]`` (A, updated in place; a list or
    a 1-D float64 array) of half-widths ``radii[k]`` (A) follow it, and the static curve of their
    mean x (``inv_n`` = 1/N) gives the new target T*(x) (N·m). Returns (coil current A, target
    N·m), the given ones when nothing changed."""
    i = i_a
    if i > imax_a:
        i = imax_a
    if i == current_a:
        return current_a, target_nm
    x = 0.0
    for k in range(len(radii)):
        r = radii[k]
        y = plays[base + k]
        lo = i - r
        if y < lo:
            y = lo
        else:
            hi = i + r
            if y > hi:
                y = hi
        if y < 0.0:
            y = 0.0
        plays[base + k] = y
        x += y
    return i, _curve(x * inv_n - threshold_a, w, s0, span_nm, k_span)


@law
def brake_lag_step(level_nm: float, target_nm: float, factor: float) -> float:
    """One step of the lag (step 4): ``L + (T* − L)·factor`` (N·m), factor = 1 − e^{−Δt/τ}."""
    return level_nm + (target_nm - level_nm) * factor


@law
def brake_lag_factor(dt_s: float, tau_s: float) -> float:
    """1 − e^{−Δt/τ}: the fraction of the way to T* the lag covers in ``dt_s`` (s) (step 4)."""
    return 1.0 - math.exp(-dt_s / tau_s)


class BrakeBank:
    """The three brakes (yaw, pitch, linear) driven by coil currents (A), stepped with an
    explicit Δt (s). :meth:`set_current` (once per command) runs steps 1-3, :meth:`advance`
    (per physics substep) the lag; the plant runs :meth:`advance`'s arithmetic on its own
    locals over a control step (:meth:`lag_factor`, ``levels`` and ``targets``)."""

    def __init__(self, params: BrakeParams) -> None:
        self.params = params
        n = params.hysteresis_plays
        self._radii = [k * params.hysteresis_A / (n + 1) for k in range(1, n + 1)]
        self._inv_n = 1.0 / n
        self._imax = params.rated_current_A
        self._drag = params.residual_drag_nm
        self._tau = params.time_constant_s
        self._w = params.knee_width_A
        self._s0 = _softplus(-params.threshold_current_A, self._w)
        span = params.saturation_torque_nm - params.residual_drag_nm
        self._spans = [float(s) * span for s in params.torque_scale]
        self._k_span = params.torque_per_amp_NmpA / span
        self._alpha_h = -1.0
        self._alpha = 0.0
        self.reset()

    def reset(self) -> None:
        """All coils at 0 A, demagnetized (no remanence), no torque."""
        # Public lists, read-only outside the bank except levels_nm, which the plant steps on its
        # locals with advance()'s arithmetic and writes back.
        self.currents_A = [0.0, 0.0, 0.0]  # amplifier outputs, the clamped setpoints (A)
        self._plays = [0.0] * (3 * len(self._radii))  # play outputs y_k (A) of brake j at jN + k
        self.targets_nm = [0.0, 0.0, 0.0]  # T*(x) the lags tend to (N·m)
        self.levels_nm = [0.0, 0.0, 0.0]  # lagged torques L, capacity = drag + L (N·m)

    def set_current(self, i_yaw_A: float, i_pitch_A: float, i_linear_A: float) -> None:
        """New current setpoints (A, ≥ 0, validated by the plant): amplifier clamp, hysteresis
        and the static curve (steps 1-3, :func:`brake_set_current`)."""
        imax, radii, inv_n, n = self._imax, self._radii, self._inv_n, len(self._radii)
        w, s0, ks, spans = self._w, self._s0, self._k_span, self._spans
        th = self.params.threshold_current_A
        cur, target, plays = self.currents_A, self.targets_nm, self._plays
        cur[0], target[0] = brake_set_current(
            i_yaw_A, cur[0], target[0], plays, 0, radii, inv_n, imax, th, w, s0, spans[0], ks
        )
        cur[1], target[1] = brake_set_current(
            i_pitch_A, cur[1], target[1], plays, n, radii, inv_n, imax, th, w, s0, spans[1], ks
        )
        cur[2], target[2] = brake_set_current(
            i_linear_A, cur[2], target[2], plays, 2 * n, radii, inv_n, imax, th, w, s0, spans[2], ks
        )

    def magnetizing_currents_A(self) -> tuple[float, float, float]:
        """The hysteresis operator's outputs x (A) per brake."""
        n, ys = len(self._radii), self._plays
        return tuple(sum(ys[j * n : (j + 1) * n]) * self._inv_n for j in range(3))  # type: ignore[return-value]

    def lag_factor(self, dt_s: float) -> float:
        """1 − e^{−Δt/τ}: the fraction of the way to T* the lag covers in ``dt_s`` (s) (step 4,
        :func:`brake_lag_factor`; cached for the last Δt)."""
        if dt_s != self._alpha_h:
            self._alpha_h = dt_s
            self._alpha = brake_lag_factor(dt_s, self._tau)
        return self._alpha

    def advance(self, dt_s: float) -> tuple[float, float, float]:
        """Advance the lag by ``dt_s`` (s); return the three capacities (N·m, brake shaft)."""
        a = self.lag_factor(dt_s)
        lv, tg = self.levels_nm, self.targets_nm
        lv[0] = brake_lag_step(lv[0], tg[0], a)
        lv[1] = brake_lag_step(lv[1], tg[1], a)
        lv[2] = brake_lag_step(lv[2], tg[2], a)
        d = self._drag
        return d + lv[0], d + lv[1], d + lv[2]

    def capacities_nm(self) -> NDArray[np.float64]:
        """Friction capacities of the three brakes at their shafts (N·m), shape (3,)."""
        return np.array([self._drag + lv for lv in self.levels_nm])

    def coil_currents_A(self) -> NDArray[np.float64]:
        """Coil currents (A) the amplifiers regulate to (clamped setpoints), shape (3,)."""
        return np.array(self.currents_A)
