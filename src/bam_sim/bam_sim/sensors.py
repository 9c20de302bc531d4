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

from bam_control.kernel import law
from bam_control.kinematics import Trig, _at, trig
from bam_sim.params import SensorParams

__all__ = ["NOISE_BLOCK", "Encoders", "ForceTorqueSensor", "encoder_counts", "ft_reading"]

NOISE_BLOCK = 1024
"""F/T noise samples (of six channels) drawn at once (``rng.standard_normal((NOISE_BLOCK, 6))``)."""


@law
def encoder_counts(
    q0: float, q1: float, q2: float, r0: float, r1: float, r2: float
) -> tuple[float, float, float]:
    """Positions (rad, rad, m) rounded to whole counts of sizes (``r0``, ``r1``, ``r2``)."""
    return round(q0 / r0) * r0, round(q1 / r1) * r1, round(q2 / r2) * r2


@law
def _clip(v: float, top: float) -> float:
    """``v`` clipped to ±``top`` (the sensor's range of that channel)."""
    if abs(v) > top:
        return top if v > 0.0 else -top
    return v


@law
def ft_reading(
    ct: float,
    st: float,
    cp: float,
    sp: float,
    fx_n: float,
    fy_n: float,
    fz_n: float,
    n0: float,
    n1: float,
    n2: float,
    n3: float,
    n4: float,
    n5: float,
    force_std_n: float,
    torque_std_nm: float,
    force_res_n: float,
    torque_res_nm: float,
    lim: tuple[float, float, float, float, float, float],
) -> tuple[float, float, float, float, float, float, bool]:
    """The F/T reading (force N, torque N·m in ``bam_ft_sensor``, saturated) of the hand force
    (``fx_n``, ``fy_n``, ``fz_n``) (N, ``bam_base``) at the configuration of trigonometry
    (``ct``, ``st``, ``cp``, ``sp``), with the six standard normals ``n0``..``n5``: f_u = Aᵀ f plus
    noise, quantized, clipped to the ranges ``lim`` (module docstring)."""
    f0, f1, f2 = _at(ct, st, cp, sp, fx_n, fy_n, fz_n)
    a0 = round((f0 + force_std_n * n0) / force_res_n) * force_res_n
    a1 = round((f1 + force_std_n * n1) / force_res_n) * force_res_n
    a2 = round((f2 + force_std_n * n2) / force_res_n) * force_res_n
    m0 = round(torque_std_nm * n3 / torque_res_nm) * torque_res_nm
    m1 = round(torque_std_nm * n4 / torque_res_nm) * torque_res_nm
    m2 = round(torque_std_nm * n5 / torque_res_nm) * torque_res_nm
    saturated = (
        abs(a0) > lim[0]
        or abs(a1) > lim[1]
        or abs(a2) > lim[2]
        or abs(m0) > lim[3]
        or abs(m1) > lim[4]
        or abs(m2) > lim[5]
    )
    if saturated:
        a0, a1, a2 = _clip(a0, lim[0]), _clip(a1, lim[1]), _clip(a2, lim[2])
        m0, m1, m2 = _clip(m0, lim[3]), _clip(m1, lim[4]), _clip(m2, lim[5])
    return a0, a1, a2, m0, m1, m2, saturated


class Encoders:
    """Quantizing joint encoders (yaw, pitch rad; linear m)."""

    def __init__(self, params: SensorParams) -> None:
        step = 2.0 * math.pi / params.encoder_counts_per_rev
        self.resolution = (step, step, params.encoder_linear_resolution_m)
        """Size of one count (rad, rad, m)."""

    def read(self, q: list[float]) -> list[float]:
        """Quantized positions (rad, rad, m) of the true joint positions ``q`` (three floats)."""
        r0, r1, r2 = self.resolution
        return list(encoder_counts(q[0], q[1], q[2], r0, r1, r2))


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
        i = self._i  # the next six noise samples (standard normal) of the current block
        n = self._noise
        if i + 6 > len(n):
            self._noise = n = self._rng.standard_normal((NOISE_BLOCK, 6)).ravel().tolist()
            i = 0
        self._i = i + 6
        n0, n1, n2, n3, n4, n5 = n[i : i + 6]
        ct, st, cp, sp = trig(theta_rad, phi_rad) if cs is None else cs
        fs, ts = self._std
        fr, tr = self._res
        a0, a1, a2, m0, m1, m2, saturated = ft_reading(
            ct, st, cp, sp, fx_n, fy_n, fz_n, n0, n1, n2, n3, n4, n5, fs, ts, fr, tr, self._range
        )
        return [a0, a1, a2], [m0, m1, m2], saturated
