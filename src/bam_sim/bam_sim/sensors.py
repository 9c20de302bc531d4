"""Simulated sensors: joint encoders and the ATI Mini45 force/torque sensor at the grip.

- Encoders: positions rounded to whole counts (2π / counts_per_rev rad on yaw and pitch, the
  linear resolution in m on r). Deterministic; no noise.
- F/T: ``f_u = Aᵀ f_hand`` (ARCHITECTURE.md: the force the hand applies on the grip in
  ``bam_ft_sensor``; A = [e_r | e_θ | e_φ], :func:`bam_control.kinematics.attitude_t_times`), the
  hand applies no torque, plus white Gaussian noise, quantized to the sensor resolution and clipped
  to the SI-290-10 ranges with a saturation flag (any component beyond its range). Zero bias (a
  tared sensor) is assumed.

Both work on plain floats (the simulated driver reads them every millisecond); the F/T noise is
drawn from the sensor's own generator in blocks, which gives the same numbers as drawing six at a
time.
"""

from __future__ import annotations

import math

import numpy as np

from bam_control.kinematics import Trig, attitude_t_times
from bam_sim.params import SensorParams

__all__ = ["Encoders", "ForceTorqueSensor"]

_NOISE_BLOCK = 1024
"""F/T noise samples (of six channels) drawn at once."""


class Encoders:
    """Quantizing joint encoders (yaw, pitch rad; linear m)."""

    def __init__(self, params: SensorParams) -> None:
        step = 2.0 * math.pi / params.encoder_counts_per_rev
        self.resolution = (step, step, params.encoder_linear_resolution_m)
        """Size of one count (rad, rad, m)."""

    def read(self, q: list[float]) -> list[float]:
        """Quantized positions (rad, rad, m) of the true joint positions ``q`` (three floats)."""
        r0, r1, r2 = self.resolution
        return [round(q[0] / r0) * r0, round(q[1] / r1) * r1, round(q[2] / r2) * r2]


class ForceTorqueSensor:
    """ATI Mini45 model with seeded noise, quantization and range saturation."""

    def __init__(self, params: SensorParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._noise: list[float] = []
        self._i = 0
        # the 1 kHz path's constants as plain floats
        self._std = (params.ft_force_noise_std_N, params.ft_torque_noise_std_nm)
        self._res = (params.ft_force_resolution_N, params.ft_torque_resolution_nm)
        self._range = (*params.ft_force_range_N, *params.ft_torque_range_nm)

    def read(
        self,
        theta_rad: float,
        phi_rad: float,
        fx_n: float,
        fy_n: float,
        fz_n: float,
        cs: Trig | None = None,
    ) -> tuple[list[float], list[float], bool]:
        """(force in ``bam_ft_sensor`` [3] N, torque [3] N·m, saturated) for the hand force
        (``fx_n``, ``fy_n``, ``fz_n``) (N, ``bam_base``) at yaw/pitch (rad); ``cs``: their
        :func:`~bam_control.kinematics.trig` when the caller has it."""
        f0, f1, f2 = attitude_t_times(theta_rad, phi_rad, fx_n, fy_n, fz_n, cs)
        i = self._i  # the next six noise samples (standard normal) of the current block
        n = self._noise
        if i + 6 > len(n):
            self._noise = n = self._rng.standard_normal((_NOISE_BLOCK, 6)).ravel().tolist()
            i = 0
        self._i = i + 6
        n0, n1, n2, n3, n4, n5 = n[i : i + 6]
        fs, ts = self._std
        fr, tr = self._res
        a0 = round((f0 + fs * n0) / fr) * fr
        a1 = round((f1 + fs * n1) / fr) * fr
        a2 = round((f2 + fs * n2) / fr) * fr
        m0 = round(ts * n3 / tr) * tr
        m1 = round(ts * n4 / tr) * tr
        m2 = round(ts * n5 / tr) * tr
        force, torque = [a0, a1, a2], [m0, m1, m2]
        lim = self._range
        saturated = (
            abs(a0) > lim[0]
            or abs(a1) > lim[1]
            or abs(a2) > lim[2]
            or abs(m0) > lim[3]
            or abs(m1) > lim[4]
            or abs(m2) > lim[5]
        )
        if saturated:  # clip every component to its range
            for values, base in ((force, 0), (torque, 3)):
                for k in range(3):
                    top = lim[base + k]
                    if abs(values[k]) > top:
                        values[k] = top if values[k] > 0.0 else -top
        return force, torque, saturated
