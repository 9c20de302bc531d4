"""Actuator maps: from the efforts the controller means to render to the torques it asks for — no
ROS import. All beyond the paper; docs/CONTROLLER.md, "Brake-gain observer", "Hysteresis
compensation" and "Enable ramp".

* :class:`BrakeGainObserver`: the fraction ĝ_i of its table torque each brake renders, learnt
  online; the brake torques are divided by it.
* :class:`BrakeHysteresis`: an inverse play per brake
  (:class:`bam_control.brake_hysteresis.InversePlay`).
* :class:`EnableRamp`: every command scaled by a smoothstep after enable.

Brakes only dissipate whatever their command, so none of these can make the device active.
"""

from __future__ import annotations

import math

from bam_control.brake_hysteresis import InversePlay
from bam_control.kernel import law
from bam_control.params import ControllerParams

__all__ = ["BrakeGainObserver", "BrakeHysteresis", "EnableRamp", "brake_gain_update", "ramp_step"]

Vec3 = tuple[float, float, float]


class BrakeGainObserver:
    """ĝ_i per joint, a normalized LMS step on the force error with the brake effort b_i as
    regressor, while the joint's brake is commanded (b_i > 0), the joint engaged with τ_ve,i ≠ 0
    and moving faster than ``brake_gain_min_speed_mps`` (Cartesian)::

        ln ĝ_i ← ln ĝ_i − (Δt / T_g) · clip(e_i·sign(τ_ve,i)·b_i / (b_i² + (s_i·F_floor)²), −1, 1)

    T_g = ``brake_gain_tau_s`` (0 = that joint off), F_floor = ``brake_gain_floor_n``, ĝ clamped
    to ``brake_gain_range``. ĝ belongs to the brake: only :meth:`reset` forgets it."""

    __slots__ = ("_floor_n", "_min_speed", "_range", "_tau_s", "estimates", "joints")

    def __init__(self, params: ControllerParams) -> None:
        self.estimates = [1.0, 1.0, 1.0]
        """ĝ per joint (1 = the table is right)."""
        self.configure(params)

    def configure(self, params: ControllerParams) -> None:
        """Take ``params``' observer settings; the estimates stay."""
        self._tau_s = params.brake_gain_tau_s
        self._min_speed = params.brake_gain_min_speed_mps
        self._floor_n = params.brake_gain_floor_n
        self._range = params.brake_gain_range
        self.joints = tuple(j for j, t in enumerate(params.brake_gain_tau_s) if t > 0.0)
        """The joints observed (T_g > 0); empty: the observer is off."""

    def reset(self) -> None:
        """Back to the table: ĝ = 1."""
        self.estimates = [1.0, 1.0, 1.0]

    def observe(
        self,
        dt: float,
        feed_forward: Vec3,
        error: list[float],
        effort: Vec3,
        speed: Vec3,
        lever: Vec3,
        free: list[bool],
    ) -> None:
        """One step over ``dt`` (s): τ_ve and e (N·m, N·m, N), the brake efforts b meant to be
        rendered (joint units), the Cartesian speeds (m/s), the lever arms, the free flags."""
        lo_g, hi_g = self._range
        est = self.estimates
        for j in self.joints:
            est[j] = brake_gain_update(
                dt, self._tau_s[j], self._min_speed, self._floor_n, lo_g, hi_g,
                feed_forward[j], error[j], effort[j], speed[j], lever[j], free[j], est[j],
            )  # fmt: skip


@law
def brake_gain_update(
    dt: float,
    tau_s: float,
    min_speed_mps: float,
    floor_n: float,
    lo_g: float,
    hi_g: float,
    feed_forward: float,
    error: float,
    effort: float,
    speed_mps: float,
    lever: float,
    free: bool,
    estimate: float,
) -> float:
    """One observed joint's step of :class:`BrakeGainObserver`: the new ĝ from ĝ (``estimate``)
    over ``dt`` (s) with T_g (s, > 0), the speed floor (m/s), F_floor (N), the range of ĝ, τ_ve
    and e (N·m or N), the brake effort b, the Cartesian speed (m/s), the lever arm and the free
    flag; ĝ unchanged when the joint is not observed this step."""
    f, b = feed_forward, effort
    if f == 0.0 or b <= 0.0 or free:
        return estimate
    if speed_mps < min_speed_mps:
        return estimate
    k = dt / tau_s
    floor = lever * floor_n
    rel = (error if f > 0.0 else -error) * b / (b * b + floor * floor)
    rel = -1.0 if rel < -1.0 else (1.0 if rel > 1.0 else rel)
    g = estimate * math.exp(-k * rel)
    return lo_g if g < lo_g else (hi_g if g > hi_g else g)


class BrakeHysteresis:
    """The three brakes' inverse plays of half-width ``brake_hysteresis_nm`` within
    ``brake_torque_limit_nm`` (yaw, pitch, linear); a play of width 0 is the identity on
    [0, limit] and is skipped."""

    __slots__ = ("_calls", "active", "plays")

    def __init__(self, params: ControllerParams) -> None:
        w, lim = params.brake_hysteresis_nm, params.brake_torque_limit_nm
        self.plays = tuple(InversePlay(w[j], lim[j]) for j in range(3))
        self._calls = tuple(play.__call__ if play.width_nm > 0.0 else None for play in self.plays)
        self.active = any(x > 0.0 for x in w)
        """False when every width is 0 (the map is the identity)."""

    def apply(self, b0: float, b1: float, b2: float) -> Vec3:
        """The commands for the desired brake torques (N·m at the brake shafts)."""
        h0, h1, h2 = self._calls  # the plays' bound __call__: cheaper than calling the play
        if h0 is not None:
            b0 = h0(b0)
        if h1 is not None:
            b1 = h1(b1)
        if h2 is not None:
            b2 = h2(b2)
        return b0, b1, b2


class EnableRamp:
    """After :meth:`start` the commands are scaled by the smoothstep g = ρ²(3 − 2ρ) of the elapsed
    fraction ρ of ``enable_ramp_s`` (0 = no ramp)."""

    __slots__ = ("duration_s", "progress")

    def __init__(self, params: ControllerParams) -> None:
        self.progress = 1.0
        """ρ in [0, 1] (1 = full commands)."""
        self.configure(params)

    def configure(self, params: ControllerParams) -> None:
        """Take ``params``' ramp time; a ramp under way goes on with it (ends at once for 0)."""
        self.duration_s = params.enable_ramp_s
        if self.duration_s <= 0.0:
            self.progress = 1.0

    def start(self) -> None:
        """Ramp in from 0 (no ramp when ``enable_ramp_s`` is 0)."""
        self.progress = 0.0 if self.duration_s > 0.0 else 1.0

    def apply(self, dt: float, b0: float, b1: float, b2: float, motor: float) -> list[float]:
        """(brake yaw, pitch, linear, motor) scaled after one more period ``dt`` (s)."""
        r = self.progress
        if r >= 1.0:
            return [b0, b1, b2, motor]
        self.progress, a0, a1, a2, a3 = ramp_step(self.duration_s, r, dt, b0, b1, b2, motor)
        return [a0, a1, a2, a3]


@law
def ramp_step(
    duration_s: float, progress: float, dt: float, b0: float, b1: float, b2: float, motor: float
) -> tuple[float, float, float, float, float]:
    """One period ``dt`` (s) of :class:`EnableRamp` at ρ = ``progress``: (ρ, brake yaw, pitch,
    linear, motor) with the commands (N·m) scaled by g = ρ²(3 − 2ρ) of the advanced ρ; the
    commands unchanged once ρ = 1."""
    r = progress
    if r >= 1.0:
        return r, b0, b1, b2, motor
    r += dt / duration_s
    if r > 1.0:  # min(1.0, r)
        r = 1.0
    g = r * r * (3.0 - 2.0 * r)
    return r, g * b0, g * b1, g * b2, g * motor
