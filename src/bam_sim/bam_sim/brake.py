"""Magnetic-particle ("MR") brake model: programmable friction that can only dissipate.

Paper section 3: the B15 brakes are not linear in current, show hysteresis and respond in
~15-25 ms. The model per brake, all torques at the brake shaft (N·m):

1. saturation: ``c = min(command, max_torque)`` (commands are validated ≥ 0 by the plant);
2. hysteresis: a play (backlash) operator of full width ``h``,
   ``y ← clip(y, max(c − h/2, 2c − max_torque), c + h/2)``, then ``0 ≤ y ≤ max_torque``. A rising
   command gives a torque h/2 below it, a falling one h/2 above it (remanence: h/2 after release),
   so rising and falling curves differ by h; the loop closes at saturation (full command gives
   full torque). The operator is rate independent and therefore evaluated once per command;
3. lag: first-order, exactly discretized, ``L ← L + (y − L)(1 − exp(−Δt/τ))``;
4. capacity: ``min(residual_drag + L, max_torque)`` — the torque the brake holds at rest and
   applies against the velocity when slipping. The sign is decided by the plant's friction
   solver, never here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bam_sim.params import BrakeParams

__all__ = ["BrakeBank"]


class BrakeBank:
    """The three brakes (yaw, pitch, linear), stepped with an explicit Δt (s)."""

    def __init__(self, params: BrakeParams) -> None:
        self.params = params
        self._half_width = 0.5 * params.hysteresis_Nm
        self._max = params.max_torque_Nm
        self._drag = params.residual_drag_Nm
        self._tau = params.time_constant_s
        self._command = [0.0, 0.0, 0.0]  # saturated command c (N·m)
        self._play = [0.0, 0.0, 0.0]  # hysteresis output y (N·m)
        self._level = [0.0, 0.0, 0.0]  # lagged torque L (N·m)
        self._alpha_h = -1.0
        self._alpha = 0.0

    def reset(self) -> None:
        """All brakes released, no remanence."""
        self._command = [0.0, 0.0, 0.0]
        self._play = [0.0, 0.0, 0.0]
        self._level = [0.0, 0.0, 0.0]

    def set_command(self, cmd_yaw_Nm: float, cmd_pitch_Nm: float, cmd_linear_Nm: float) -> None:
        """Apply new commanded torques (N·m, ≥ 0, already validated): saturation and hysteresis."""
        hw, mx = self._half_width, self._max
        play = self._play
        c0 = cmd_yaw_Nm if cmd_yaw_Nm < mx else mx
        c1 = cmd_pitch_Nm if cmd_pitch_Nm < mx else mx
        c2 = cmd_linear_Nm if cmd_linear_Nm < mx else mx
        self._command = [c0, c1, c2]
        # play operator per brake (unrolled for speed); the loop closes at saturation
        for i, c in ((0, c0), (1, c1), (2, c2)):
            y = play[i]
            lower = c - hw
            sat = 2.0 * c - mx
            if sat > lower:
                lower = sat
            if y < lower:
                y = lower
            elif y > c + hw:
                y = c + hw
            if y < 0.0:
                y = 0.0
            play[i] = y if y < mx else mx

    def advance(self, dt_s: float) -> tuple[float, float, float]:
        """Advance the lag by ``dt_s`` (s); return the three capacities (N·m, brake shaft)."""
        if dt_s != self._alpha_h:
            self._alpha_h = dt_s
            self._alpha = 1.0 - math.exp(-dt_s / self._tau)
        a = self._alpha
        lv, py = self._level, self._play
        lv[0] += (py[0] - lv[0]) * a
        lv[1] += (py[1] - lv[1]) * a
        lv[2] += (py[2] - lv[2]) * a
        d, mx = self._drag, self._max
        return min(d + lv[0], mx), min(d + lv[1], mx), min(d + lv[2], mx)

    def capacities_Nm(self) -> NDArray[np.float64]:
        """Friction capacities of the three brakes at their shafts (N·m), shape (3,)."""
        return np.array([min(self._drag + lv, self._max) for lv in self._level])

    def commands_Nm(self) -> NDArray[np.float64]:
        """The saturated commands the coil amplifiers regulate to (N·m), shape (3,)."""
        return np.array(self._command)

    def coil_currents_A(self) -> NDArray[np.float64]:
        """Coil currents (A): the current-regulated amplifier follows the saturated command
        through the assumed torque-per-amp (the magnetic lag and hysteresis are downstream)."""
        return np.array(self._command) / self.params.torque_per_amp_NmpA
