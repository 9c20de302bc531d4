"""Open-loop fallback: a brake's command starts at the paper's open loop and moves to the force
loop's only while the brake renders what it is asked — no ROS import. Beyond the paper;
docs/CONTROLLER.md, "Open-loop fallback".

The force loop (10)/(11) moves the brake command well away from the open loop's Kb·|τ_ve| (Sec.
4.1). That only pays while the brake follows its command. A brake whose hysteresis is wider than
the inverse play assumes keeps its torque after a high command (remanence): from the first
strokes after enable on, the loop's excursions are felt as more resistance than the open loop's
steady current gives, and the closed loop ends up worse than the open loop.

Brake-rendering residual, per joint i, each step the joint is engaged with τ_ve,i ≠ 0 and a brake
effort b_i > 0 asked (b_i = |u_i| after the band, joint units, moved by this step's w_i towards
|τ_ve,i| as the command is: b_i + w_i (|τ_ve,i| − b_i)): the resistance the user feels is
s_i = |τ_ve,i| − e_i·sign(τ_ve,i) (the F/T's share along the VE, e of (10)); the arm's inertia
effort ι_i (:func:`bam_control.feed_forward.inertia_efforts`: +M̂|q̈| decelerating, −M̂|q̈|
accelerating) turns it into the resistance the device rendered, s_i + ι_i, so::

    ρ_i = max(0, s_i + ι_i − b_i) / (|τ_ve,i| + l_i·F_floor)        (lever l_i, F_floor in N)
    R_i ← R_i + a (ρ_i − R_i),  a = Δt / (T_f + Δt)
    w_i = clamp((R_i − R_on) / (R_full − R_on), 0, 1)

R_i is the low-passed excess of the rendered over the asked resistance, relative to the VE's (the
joint's friction sits in it too, which ``fallback_onset`` lies above). It starts at R_full
(w = 1: the open loop's command) after construction and :meth:`OpenLoopFallback.reset`: a brake
has to show that it renders before the loop may move its command. The commands are::

    brake_i ← (1 − w_i)·brake_i + w_i·min(Kb_i·|τ_ve,i|, limit_i)      motor ← (1 − w_r)·motor

(after the inverse plays, before the enable ramp): w = 1 is mode "off"'s command exactly. The
weight used in a step is the one from before that step's update. Each brake stays between its two
commands, both in [0, limit], and the motor is only scaled down, so the fallback can neither raise
the motor's command nor make the device active.
"""

from __future__ import annotations

from collections.abc import Sequence

from bam_control.params import ControllerParams

__all__ = ["OpenLoopFallback", "open_loop_brakes"]

Vec3 = tuple[float, float, float]


def open_loop_brakes(params: ControllerParams, feed_forward: Vec3) -> Vec3:
    """The open loop's brake torques Kb_i·|τ_ve,i| (Sec. 4.1), each within its limit (N·m):
    mode "off"'s command and the fallback's target."""
    p, ff = params, feed_forward
    l0, l1, l2 = p.brake_torque_limit_nm
    b0 = p.kb_yaw * abs(ff[0])  # each min(b, limit)
    b0 = l0 if l0 < b0 else b0
    b1 = p.kb_pitch * abs(ff[1])
    b1 = l1 if l1 < b1 else b1
    b2 = p.kb_linear_m * abs(ff[2])
    b2 = l2 if l2 < b2 else b2
    return b0, b1, b2


class OpenLoopFallback:
    """The residual R_i and the fallback weight w_i per joint (module docstring); joints with
    ``fallback_tau_s`` 0 keep w = 0 (the paper)."""

    __slots__ = ("_floor_n", "_full", "_onset", "_tau_s", "joints", "residuals", "weights")

    def __init__(self, params: ControllerParams) -> None:
        self.residuals = [0.0, 0.0, 0.0]
        """R_i: the low-passed relative excess of rendered over asked resistance (≥ 0)."""
        self.weights = [0.0, 0.0, 0.0]
        """w_i in [0, 1]: 0 = the closed loop's command, 1 = the open loop's."""
        self.configure(params)
        self.reset()

    def configure(self, params: ControllerParams) -> None:
        """Take ``params``' fallback settings; R and w stay (joints turned off go to 0)."""
        self._tau_s = params.fallback_tau_s
        self._floor_n = params.fallback_floor_n
        self._onset = params.fallback_onset
        self._full = params.fallback_full
        self.joints = tuple(j for j, t in enumerate(params.fallback_tau_s) if t > 0.0)
        """The joints that may fall back (T_f > 0); empty: the stage is off."""
        for j in range(3):
            if j not in self.joints:
                self.residuals[j] = self.weights[j] = 0.0

    def reset(self) -> None:
        """A brake not yet seen to render: R = R_full and w = 1 on the joints that fall back."""
        self.residuals = [self._full if j in self.joints else 0.0 for j in range(3)]
        self.weights = [1.0 if j in self.joints else 0.0 for j in range(3)]

    def observe(
        self,
        dt: float,
        feed_forward: Vec3,
        error: list[float],
        effort: Vec3,
        inertia: Sequence[float],
        lever: Vec3,
        free: list[bool],
    ) -> None:
        """One step over ``dt`` (s), after :meth:`blend`: τ_ve and e (N·m, N·m, N), the closed
        loop's efforts b meant to be rendered and the inertia efforts ι (joint units), the lever
        arms (m; linear 1), the free flags."""
        span = self._full - self._onset
        for j in self.joints:
            f, mag = feed_forward[j], abs(feed_forward[j])
            b = effort[j] + self.weights[j] * (mag - effort[j])  # what the blended command asks
            if f == 0.0 or b <= 0.0 or free[j]:
                continue
            felt = mag - (error[j] if f > 0.0 else -error[j])
            excess = felt + inertia[j] - b
            rho = excess / (mag + lever[j] * self._floor_n) if excess > 0.0 else 0.0
            r = self.residuals[j] + dt / (self._tau_s[j] + dt) * (rho - self.residuals[j])
            self.residuals[j] = r
            w = (r - self._onset) / span
            self.weights[j] = 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)

    def blend(self, command: list[float], open_loop: Vec3) -> list[float]:
        """(brake yaw, pitch, linear, motor) moved by w towards the open loop's brakes
        ``open_loop`` (N·m, each in [0, limit]) and a motor at 0; each brake stays between its
        two commands (no rounding past either), w = 1 gives the open loop's exactly."""
        out = list(command)
        for j in range(3):
            w = self.weights[j]
            if w > 0.0:
                b, o = out[j], open_loop[j]
                c = (1.0 - w) * b + w * o
                lo, hi = (b, o) if b < o else (o, b)
                out[j] = lo if c < lo else (hi if c > hi else c)
        if self.weights[2] > 0.0:
            out[3] *= 1.0 - self.weights[2]
        return out
