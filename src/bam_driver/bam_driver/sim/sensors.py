"""Simulated sensors: joint encoders and the ATI Mini45 force/torque sensor at the grip.

- Encoders: positions rounded to whole counts (2π / counts_per_rev rad on yaw and pitch, the
  linear resolution in m on r). Deterministic; no noise.
- F/T: ``f_u = Aᵀ f_hand`` (ARCHITECTURE.md: the force the hand applies on the grip in
  ``bam_ft_sensor``; A = [e_r | e_θ | e_φ]), the hand applies no torque, plus white Gaussian noise,
  quantized to the sensor resolution and clipped to the SI-290-10 ranges with a saturation flag
  (any component beyond its range). Zero bias (a tared sensor) is assumed.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bam_driver.sim.params import SensorParams

__all__ = ["Encoders", "ForceTorqueSensor", "attitude"]


def attitude(theta_rad: float, phi_rad: float) -> NDArray[np.float64]:
    """A(q) = [e_r | e_θ | e_φ] (sensor frame → base), ARCHITECTURE.md; the paper's A in (10).

    Private copy of ``bam_control.kinematics.attitude`` so that the simulator does not depend on
    the controller package (test/sim cross-checks both when bam_control is importable).
    """
    ct, st, cp, sp = math.cos(theta_rad), math.sin(theta_rad), math.cos(phi_rad), math.sin(phi_rad)
    return np.array(
        [
            [cp * ct, -st, -sp * ct],
            [cp * st, ct, -sp * st],
            [sp, 0.0, cp],
        ]
    )


class Encoders:
    """Quantizing joint encoders (yaw, pitch rad; linear m)."""

    def __init__(self, params: SensorParams) -> None:
        self.resolution = np.array(
            [
                2.0 * math.pi / params.encoder_counts_per_rev,
                2.0 * math.pi / params.encoder_counts_per_rev,
                params.encoder_linear_resolution_m,
            ]
        )
        """Size of one count (rad, rad, m)."""

    def read(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Quantized positions (rad, rad, m) of the true joint positions ``q``."""
        return np.round(q / self.resolution) * self.resolution


class ForceTorqueSensor:
    """ATI Mini45 model with seeded noise, quantization and range saturation."""

    def __init__(self, params: SensorParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._frange = np.array(params.ft_force_range_N)
        self._trange = np.array(params.ft_torque_range_Nm)

    def read(
        self, theta_rad: float, phi_rad: float, f_hand_base_N: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """(force in ``bam_ft_sensor`` (3,) N, torque (3,) N·m, saturated) for the hand force
        ``f_hand_base_N`` (N, ``bam_base``) at yaw/pitch (rad)."""
        p = self.params
        f = attitude(theta_rad, phi_rad).T @ f_hand_base_N
        noise = self._rng.standard_normal(6)
        f = f + p.ft_force_noise_std_N * noise[:3]
        t = p.ft_torque_noise_std_Nm * noise[3:]
        f = np.round(f / p.ft_force_resolution_N) * p.ft_force_resolution_N
        t = np.round(t / p.ft_torque_resolution_Nm) * p.ft_torque_resolution_Nm
        saturated = bool(np.any(np.abs(f) > self._frange) or np.any(np.abs(t) > self._trange))
        return np.clip(f, -self._frange, self._frange), np.clip(t, -self._trange, self._trange), \
            saturated
