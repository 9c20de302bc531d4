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
joint's friction sits in it too, which ``fallback_onset`` lies above). After construction and
:meth:`OpenLoopFallback.reset` it starts at R_0 = s·R_full (``fallback_start`` s in [0, 1]) and
w at its clamp: s = 1 (the default) is w = 1, the open loop's command (a brake has to show that
it renders before the loop may move its command); s = 0 is no evidence, w = 0 (the loop's
command until a bad brake shows). The commands are::

    w'_i = 0 if joint i is free this step (Sec. 3.2) or in its entry window, else w_i
    brake_i ← (1 − w'_i)·brake_i + w'_i·min(Kb_i·|τ_ve,i|, limit_i)    motor ← (1 − w'_r)·motor

(after the inverse plays, before the enable ramp): w = 1 is mode "off"'s command exactly. The
weight used in a step is the one from before that step's update. A joint in free mode keeps the
loop's own released brake (and the linear axis its motor): the user is leaving the VE there, and
the open loop's Kb·|τ_ve| would hold on to the hand; its R and w stay as they were. Each brake
stays between its two commands, both in [0, limit], and the motor is only scaled down, so the
fallback can neither raise the motor's command nor make the device active.

Entry window (``fallback_entry_s`` T_e > 0): for T_e after each entry on a joint, a contact
(τ_ve,i ≠ 0) after free space (τ_ve,i = 0, or no VE, for at least ``fallback_entry_after_s``
T_a), the joint is treated as free by the two laws above: the loop's own command, R and w
unchanged. At w = 1 the entry of a wall is otherwise rendered by Kb·|τ_ve|, small while the
penetration is, where the loop's τ_ve + Kp·e answers the push at once: the hand goes deeper and
the light contact that follows takes longer to leave (docs/CONTROLLER.md). A field that acts
from the first motion (viscous, Coulomb: τ_ve = 0 only while the arm is still) has no entry, and
neither has a session's start in contact: there the loop's first high commands would set the
remanence of a brake whose hysteresis is too wide, which the open loop's start avoids.
"""

from __future__ import annotations

from collections.abc import Sequence

from bam_control.kernel import law
from bam_control.params import ControllerParams

__all__ = [
    "OpenLoopFallback",
    "fallback_blend",
    "fallback_entry",
    "fallback_update",
    "open_loop_brake_torques",
    "open_loop_brakes",
]

Vec3 = tuple[float, float, float]


def open_loop_brakes(params: ControllerParams, feed_forward: Vec3) -> Vec3:
    """The open loop's brake torques Kb_i·|τ_ve,i| (Sec. 4.1), each within its limit (N·m):
    mode "off"'s command and the fallback's target."""
    p, ff = params, feed_forward
    l0, l1, l2 = p.brake_torque_limit_nm
    return open_loop_brake_torques(
        p.kb_yaw, p.kb_pitch, p.kb_linear_m, l0, l1, l2, ff[0], ff[1], ff[2]
    )


@law
def open_loop_brake_torques(
    kb_yaw: float,
    kb_pitch: float,
    kb_linear_m: float,
    l0: float,
    l1: float,
    l2: float,
    f0: float,
    f1: float,
    f2: float,
) -> Vec3:
    """:func:`open_loop_brakes` on plain floats: Kb_i·|τ_ve,i| within the limits l_i (N·m)."""
    b0 = kb_yaw * abs(f0)  # each min(b, limit)
    b0 = l0 if l0 < b0 else b0
    b1 = kb_pitch * abs(f1)
    b1 = l1 if l1 < b1 else b1
    b2 = kb_linear_m * abs(f2)
    b2 = l2 if l2 < b2 else b2
    return b0, b1, b2


class OpenLoopFallback:
    """The residual R_i and the fallback weight w_i per joint (module docstring); joints with
    ``fallback_tau_s`` 0 keep w = 0 (the paper)."""

    __slots__ = (
        "_entry_after_s",
        "_entry_s",
        "_floor_n",
        "_full",
        "_onset",
        "_start",
        "_tau_s",
        "entry_clock_s",
        "joints",
        "residuals",
        "weights",
    )

    def __init__(self, params: ControllerParams) -> None:
        self.residuals = [0.0, 0.0, 0.0]
        """R_i: the low-passed relative excess of rendered over asked resistance (≥ 0)."""
        self.weights = [0.0, 0.0, 0.0]
        """w_i in [0, 1]: 0 = the closed loop's command, 1 = the open loop's."""
        self.entry_clock_s = [0.0, 0.0, 0.0]
        """Per joint, > 0: what is left of its entry window (s); ≤ 0: minus the time it has been
        in free space (s); 0 in contact (module docstring, :func:`fallback_entry`)."""
        self.configure(params)
        self.reset()

    def configure(self, params: ControllerParams) -> None:
        """Take ``params``' fallback settings; R and w stay (joints turned off go to 0)."""
        self._tau_s = params.fallback_tau_s
        self._floor_n = params.fallback_floor_n
        self._onset = params.fallback_onset
        self._full = params.fallback_full
        self._start = params.fallback_start
        self._entry_s = params.fallback_entry_s
        self._entry_after_s = params.fallback_entry_after_s
        self.joints = tuple(j for j, t in enumerate(params.fallback_tau_s) if t > 0.0)
        """The joints that may fall back (T_f > 0); empty: the stage is off."""
        for j in range(3):
            if j not in self.joints:
                self.residuals[j] = self.weights[j] = self.entry_clock_s[j] = 0.0

    def reset(self) -> None:
        """A brake not yet seen to render: R = s·R_full (``fallback_start`` s) and its weight
        clamp((R − R_on)/(R_full − R_on), 0, 1) on the joints that fall back (s = 1: R_full,
        w = 1)."""
        r = self._start * self._full
        w = (r - self._onset) / (self._full - self._onset)
        w = 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
        self.entry_clock_s = [0.0, 0.0, 0.0]  # not in free space: no entry before some is seen
        self.residuals = [r if j in self.joints else 0.0 for j in range(3)]
        self.weights = [w if j in self.joints else 0.0 for j in range(3)]

    def gate(self, dt: float, feed_forward: Vec3, free: list[bool]) -> list[bool]:
        """This step's flags for :meth:`blend` and :meth:`observe`: ``free`` or in an entry
        window; advances the entry clocks by ``dt`` (s) for the τ_ve ``feed_forward`` (N·m, N·m,
        N; all 0 for a step without a VE)."""
        gated = list(free)
        clock = self.entry_clock_s
        for j in self.joints:
            clock[j], gated[j] = fallback_entry(
                dt, self._entry_s, self._entry_after_s, feed_forward[j], free[j], clock[j]
            )
        return gated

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
        res, weights = self.residuals, self.weights
        for j in self.joints:
            res[j], weights[j] = fallback_update(
                dt, self._tau_s[j], self._floor_n, self._onset, span,
                feed_forward[j], error[j], effort[j], inertia[j], lever[j], free[j],
                res[j], weights[j],
            )  # fmt: skip

    def blend(self, command: list[float], open_loop: Vec3, free: list[bool]) -> list[float]:
        """(brake yaw, pitch, linear, motor) moved by w towards the open loop's brakes
        ``open_loop`` (N·m, each in [0, limit]) and a motor at 0; each brake stays between its
        two commands (no rounding past either), w = 1 gives the open loop's exactly; a joint
        whose ``free`` flag of this step is set keeps its command (weight 0)."""
        w = self.weights
        return list(
            fallback_blend(
                w[0], w[1], w[2], free[0], free[1], free[2],
                command[0], command[1], command[2], command[3],
                open_loop[0], open_loop[1], open_loop[2],
            )
        )  # fmt: skip


@law
def fallback_update(
    dt: float,
    tau_s: float,
    floor_n: float,
    onset: float,
    span: float,
    feed_forward: float,
    error: float,
    effort: float,
    inertia: float,
    lever: float,
    free: bool,
    residual: float,
    weight: float,
) -> tuple[float, float]:
    """One falling-back joint's step of :meth:`OpenLoopFallback.observe` over ``dt`` (s): T_f
    (s, > 0), F_floor (N), R_on, R_full − R_on, τ_ve and e (N·m or N), the closed loop's effort
    b, the inertia effort ι, the lever arm, the free flag and (R, w); returns the new (R, w),
    unchanged when the joint is not observed this step (module docstring)."""
    f, mag = feed_forward, abs(feed_forward)
    b = effort + weight * (mag - effort)  # what the blended command asks
    if f == 0.0 or b <= 0.0 or free:
        return residual, weight
    felt = mag - (error if f > 0.0 else -error)
    excess = felt + inertia - b
    rho = excess / (mag + lever * floor_n) if excess > 0.0 else 0.0
    r = residual + dt / (tau_s + dt) * (rho - residual)
    w = (r - onset) / span
    return r, 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)


@law
def fallback_entry(
    dt: float, entry_s: float, after_s: float, feed_forward: float, free: bool, clock: float
) -> tuple[float, bool]:
    """One falling-back joint's entry window over ``dt`` (s): T_e and T_a (s), τ_ve (N·m or N),
    the free flag and the joint's entry clock (s; > 0 what is left of a window, ≤ 0 minus the
    time in free space); returns (the clock after this step, the flag for
    :func:`fallback_blend` and :func:`fallback_update`: free or in the window). A step with
    τ_ve ≠ 0 after at least T_a of τ_ve = 0 starts a window of T_e, this step included (module
    docstring)."""
    if feed_forward == 0.0:
        return (clock - dt if clock <= 0.0 else -dt), free
    if clock > 0.0:
        clock = clock - dt
        return (clock if clock > 0.0 else 0.0), True
    if clock < 0.0 and clock <= -after_s and entry_s > 0.0:
        clock = entry_s - dt
        return (clock if clock > 0.0 else 0.0), True
    return 0.0, free


@law
def fallback_blend(
    w0: float,
    w1: float,
    w2: float,
    free0: bool,
    free1: bool,
    free2: bool,
    b0: float,
    b1: float,
    b2: float,
    motor: float,
    o0: float,
    o1: float,
    o2: float,
) -> tuple[float, float, float, float]:
    """:meth:`OpenLoopFallback.blend` on plain floats: the brakes b_i (N·m) moved by w_i towards
    the open loop's o_i, each kept between the two, and the motor (N·m) scaled by 1 − w_r; a
    joint free this step (flag ``free_i``, Sec. 3.2) has weight 0: its brake (and on the linear
    axis the motor) as the loop commands."""
    if free0:
        w0 = 0.0
    if free1:
        w1 = 0.0
    if free2:
        w2 = 0.0
    return (
        _blend_brake(w0, b0, o0),
        _blend_brake(w1, b1, o1),
        _blend_brake(w2, b2, o2),
        motor * (1.0 - w2) if w2 > 0.0 else motor,
    )


@law
def _blend_brake(w: float, b: float, o: float) -> float:
    """One brake of :func:`fallback_blend`: (1 − w) b + w o within [min(b, o), max(b, o)]."""
    if w > 0.0:
        c = (1.0 - w) * b + w * o
        lo, hi = (b, o) if b < o else (o, b)
        return lo if c < lo else (hi if c > hi else c)
    return b
