"""The simulated human operator and the target trajectory it tracks (paper section 4.1).

The paper's trials: a sinusoidal target is shown as an oscillating dot, the user moves the grip to
match it (pitch arc at r = 0.76 m in Fig. 4, or the linear axis); the friction identification
(section 2.2) moves the linear joint "back and forth ... at varying speeds".

Operator model (assumed; confirm against recorded trials). The hand is a Cartesian spring-damper
about an equilibrium point, the equilibrium-point view of arm control, with bounded force::

    f = sat_F( K (x_t(t − d) − p) + D (v_t(t − d) − ṗ) + tremor(t) )

``x_t, v_t``: target position/velocity; ``d``: visual reaction delay (the equilibrium point follows
what the operator saw d seconds ago; the arm's own stiffness and damping act without delay, which
keeps the delayed loop stable); ``sat_F``: the force vector is scaled down to norm ≤ max_force_N.
The axes off the target's axis are held by the same stiffness. The tremor is band-limited noise
(first-order low-pass of white noise, per axis), generated on a fixed time grid from the seed so it
is a function of t alone (any call pattern gives the same force for the same arguments).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.kernel import law
from bam_control.kinematics import _a
from bam_sim.params import OperatorParams, TrajectoryParams

__all__ = [
    "AXIS_INDEX",
    "TREMOR_CHUNK",
    "Operator",
    "TargetTrajectory",
    "TrajectorySchedule",
    "hand_force",
    "target_cartesian",
    "target_frequency",
    "target_joint",
    "target_phase",
    "tremor_index",
    "tremor_lowpass",
]

AXIS_INDEX = {"yaw": 0, "pitch": 1, "linear": 2}
"""The joint a trajectory moves, by its ``axis`` name."""
TREMOR_CHUNK = 4096
"""Tremor grid points (of three axes) generated at once."""


@law
def target_frequency(t: float, fbar_hz: float, half_df_hz: float, ws_radps: float) -> float:
    """Instantaneous frequency f(t) = f̄ − (Δf/2) cos(ω_s t) (Hz) of :class:`TargetTrajectory`
    (mean ``fbar_hz``, half sweep ``half_df_hz``, sweep angular rate ``ws_radps`` = 2π/T_s)."""
    return fbar_hz - half_df_hz * math.cos(ws_radps * t)


@law
def target_phase(t: float, fbar_hz: float, half_df_hz: float, ws_radps: float) -> float:
    """Phase ψ(t) = 2π ∫ f (rad) of :func:`target_frequency`."""
    return 2.0 * math.pi * (fbar_hz * t - half_df_hz / ws_radps * math.sin(ws_radps * t))


@law
def target_joint(
    t: float,
    fbar_hz: float,
    half_df_hz: float,
    ws_radps: float,
    amplitude: float,
    axis: int,
    c0: float,
    c1: float,
    c2: float,
) -> tuple[float, float, float, float, float, float]:
    """(target q (rad, rad, m), q̇ (rad/s, rad/s, m/s)) at t (s): the sinusoid of
    :class:`TargetTrajectory` of ``amplitude`` (rad or m) along joint ``axis`` about the centre
    (``c0``, ``c1``, ``c2``); the frequency arguments as :func:`target_frequency`'s."""
    psi = target_phase(t, fbar_hz, half_df_hz, ws_radps)
    s = amplitude * math.sin(psi)
    v = (
        amplitude
        * math.cos(psi)
        * 2.0
        * math.pi
        * target_frequency(t, fbar_hz, half_df_hz, ws_radps)
    )
    th, ph, r = c0, c1, c2
    vth = vph = vr = 0.0
    if axis == 0:
        th += s
        vth = v
    elif axis == 1:
        ph += s
        vph = v
    else:
        r += s
        vr = v
    return th, ph, r, vth, vph, vr


@law
def target_cartesian(
    t: float,
    fbar_hz: float,
    half_df_hz: float,
    ws_radps: float,
    amplitude: float,
    axis: int,
    c0: float,
    c1: float,
    c2: float,
) -> tuple[float, float, float, float, float, float]:
    """(target grip position p (m), velocity ṗ = J q̇ (m/s)) in ``bam_base`` at t (s) of
    :func:`target_joint` (same arguments)."""
    th, ph, r, vth, vph, vr = target_joint(
        t, fbar_hz, half_df_hz, ws_radps, amplitude, axis, c0, c1, c2
    )
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    px, py, pz = _a(ct, st, cp, sp, r, 0.0, 0.0)
    ux, uy, uz = _a(ct, st, cp, sp, vr, r * cp * vth, r * vph)
    return px, py, pz, ux, uy, uz


@law
def tremor_index(t: float, t0_s: float, sample_s: float) -> int:
    """Index of the tremor grid point (x at 3k) held at t (s), the grid from ``t0_s`` (s) in steps
    of ``sample_s`` (s); 0 before the grid."""
    k = math.floor((t - t0_s) / sample_s)
    return 3 * k if k > 0 else 0


@law
def hand_force(
    xx: float,
    xy: float,
    xz: float,
    ux: float,
    uy: float,
    uz: float,
    px: float,
    py: float,
    pz: float,
    vx: float,
    vy: float,
    vz: float,
    tx: float,
    ty: float,
    tz: float,
    k_npm: float,
    d_nspm: float,
    max_force_n: float,
) -> tuple[float, float, float]:
    """The operator model's hand force (N, ``bam_base``; module docstring): the spring-damper
    ``k_npm``, ``d_nspm`` from the grip (``px``.. m, ``vx``.. m/s) to the delayed target (``xx``..
    m, ``ux``.. m/s) plus the tremor (``tx``.. N), scaled down to norm ≤ ``max_force_n``."""
    fx = k_npm * (xx - px) + d_nspm * (ux - vx) + tx
    fy = k_npm * (xy - py) + d_nspm * (uy - vy) + ty
    fz = k_npm * (xz - pz) + d_nspm * (uz - vz) + tz
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if norm > max_force_n:
        scale = max_force_n / norm
        fx, fy, fz = fx * scale, fy * scale, fz * scale
    return fx, fy, fz


class TargetTrajectory:
    """Sinusoidal target along one joint axis about a centre configuration.

    Phase ψ(t) = 2π ∫ f, with a raised-cosine frequency sweep
    ``f(t) = f̄ − (Δf/2) cos(2π t / T_s)`` between ``frequency_hz`` (t = 0) and ``sweep_to_hz``
    (t = T_s/2); a pure sinusoid when both are equal. Defined for all t (also t < 0).
    """

    def __init__(self, params: TrajectoryParams) -> None:
        self.params = params
        self._axis = AXIS_INDEX[params.axis]
        self._fbar = 0.5 * (params.frequency_hz + params.sweep_to_hz)
        self._half_df = 0.5 * (params.sweep_to_hz - params.frequency_hz)
        self._ws = 2.0 * math.pi / params.sweep_period_s

    def frequency_hz(self, t: float) -> float:
        """Instantaneous frequency f(t) (Hz; :func:`target_frequency`)."""
        return target_frequency(t, self._fbar, self._half_df, self._ws)

    def phase_rad(self, t: float) -> float:
        """Phase ψ(t) (rad; :func:`target_phase`)."""
        return target_phase(t, self._fbar, self._half_df, self._ws)

    def _law_args(self) -> tuple[float, float, float, float, int, float, float, float]:
        """The arguments after t of :func:`target_joint` and :func:`target_cartesian`."""
        c0, c1, c2 = self.params.centre
        return self._fbar, self._half_df, self._ws, self.params.amplitude, self._axis, c0, c1, c2

    def _joint(self, t: float) -> tuple[list[float], list[float]]:
        th, ph, r, vth, vph, vr = target_joint(t, *self._law_args())
        return [th, ph, r], [vth, vph, vr]

    def joint_position(self, t: float) -> NDArray[np.float64]:
        """Target configuration (rad, rad, m) at t (s)."""
        return np.array(self._joint(t)[0])

    def joint_velocity(self, t: float) -> NDArray[np.float64]:
        """Target joint velocity (rad/s, rad/s, m/s) at t (s)."""
        return np.array(self._joint(t)[1])

    def _cartesian(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(target grip position p (m), velocity ṗ = J q̇ (m/s)) in ``bam_base`` at t (s)
        (:func:`target_cartesian`)."""
        px, py, pz, ux, uy, uz = target_cartesian(t, *self._law_args())
        return (px, py, pz), (ux, uy, uz)

    def position(self, t: float) -> NDArray[np.float64]:
        """Target grip position in ``bam_base`` (m) at t (s)."""
        return np.array(self._cartesian(t)[0])

    def velocity(self, t: float) -> NDArray[np.float64]:
        """Target grip velocity in ``bam_base`` (m/s) at t (s)."""
        return np.array(self._cartesian(t)[1])


class TrajectorySchedule:
    """Trajectories in force from given times on (s): each holds from its ``from_s`` to the next
    one's, in its own time ``t − from_s`` (its phase starts at its switch), like the dot a study
    changes between trials (:mod:`bam_msgs_py.target_switch`). With one entry from 0 it is that
    trajectory, value for value. Same interface as :class:`TargetTrajectory`."""

    def __init__(self, first: TargetTrajectory, from_s: float = 0.0) -> None:
        self._entries: list[tuple[float, TargetTrajectory]] = [(float(from_s), first)]

    @property
    def params(self) -> TrajectoryParams:
        """The parameters of the latest trajectory scheduled."""
        return self._entries[-1][1].params

    @property
    def switches(self) -> list[float]:
        """The times (s) from which each trajectory holds, in order."""
        return [f for f, _ in self._entries]

    def switch(self, trajectory: TargetTrajectory, from_s: float) -> None:
        """Follow ``trajectory`` from ``from_s`` (s) on; a later switch already scheduled at or
        after it is dropped (the newest request wins)."""
        kept = [(f, tr) for f, tr in self._entries if f < from_s]
        self._entries = (
            [*kept, (float(from_s), trajectory)] if kept else [(float(from_s), trajectory)]
        )

    def at(self, t: float) -> tuple[TargetTrajectory, float]:
        """The trajectory in force at ``t`` (s) and its own time there (s); before the first
        switch, the first one."""
        entries = self._entries
        if len(entries) == 1:
            f, tr = entries[0]
            return tr, t - f
        chosen = entries[0]
        for e in entries:
            if e[0] <= t:
                chosen = e
            else:
                break
        return chosen[1], t - chosen[0]

    def _cartesian(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        tr, lt = self.at(t)
        return tr._cartesian(lt)

    def joint_position(self, t: float) -> NDArray[np.float64]:
        """Target configuration (rad, rad, m) at t (s)."""
        tr, lt = self.at(t)
        return tr.joint_position(lt)

    def joint_velocity(self, t: float) -> NDArray[np.float64]:
        """Target joint velocity (rad/s, rad/s, m/s) at t (s)."""
        tr, lt = self.at(t)
        return tr.joint_velocity(lt)

    def position(self, t: float) -> NDArray[np.float64]:
        """Target grip position in ``bam_base`` (m) at t (s)."""
        tr, lt = self.at(t)
        return tr.position(lt)

    def velocity(self, t: float) -> NDArray[np.float64]:
        """Target grip velocity in ``bam_base`` (m/s) at t (s)."""
        tr, lt = self.at(t)
        return tr.velocity(lt)


@law
def tremor_lowpass(w: Any, start: int, stop: int, a: float, b: float) -> None:
    """The tremor's first-order low-pass w_k = a·w_(k-1) + b·ξ_k, in place on the flat (x, y,
    z) grid ``w`` (a list or a float64 array): ``w[start:stop]`` holds the normals ξ on entry
    and the grid points (N) on return, continuing from the point at ``w[start - 3 : start]``."""
    for i in range(start, stop):
        w[i] = b * w[i] + a * w[i - 3]


class Operator:
    """Human hand pushing at the grip: ``force(t, p_grip, v_grip) -> f_hand_base`` (N)."""

    def __init__(
        self,
        params: OperatorParams,
        trajectory: TargetTrajectory | TrajectorySchedule,
        seed: int,
    ) -> None:
        self.params = params
        self.trajectory = trajectory
        a = math.exp(-2.0 * math.pi * params.tremor_cutoff_hz * params.tremor_sample_s)
        self._a = a
        self._b = params.tremor_std_N * math.sqrt(1.0 - a * a)
        self.reseed(seed)

    def reseed(self, seed: int, t0_s: float = 0.0) -> None:
        """Restart the tremor from ``seed`` with its time grid from ``t0_s`` (s) on, as a new
        operator's from t = 0 (a study's trial start: :meth:`bam_sim.backend.SimBackend.
        follow_target`)."""
        self._rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])
        self._t0 = float(t0_s)
        # the tremor samples, flat: (x, y, z) of grid point k at [3k, 3k + 3)
        self._tremor: list[float] = (
            self.params.tremor_std_N * self._rng.standard_normal(3)
        ).tolist()

    def _tremor_at(self, t: float) -> list[float]:
        k = tremor_index(t, self._t0, self.params.tremor_sample_s)
        while k >= len(self._tremor):
            self._extend_tremor()
        return self._tremor[k : k + 3]

    def _extend_tremor(self) -> None:
        """The next :data:`TREMOR_CHUNK` grid points of the tremor (the low-pass of the stream's
        next normals, continuing from the last point)."""
        start = len(self._tremor)
        self._tremor += self.tremor_normals().tolist()
        tremor_lowpass(self._tremor, start, len(self._tremor), self._a, self._b)

    def tremor_normals(self) -> NDArray[np.float64]:
        """The normals ξ of the next :data:`TREMOR_CHUNK` grid points, flat (x, y, z), from the
        tremor's generator (:meth:`_extend_tremor` filters them with :func:`tremor_lowpass`)."""
        return self._rng.standard_normal((TREMOR_CHUNK, 3)).ravel()

    def tremor(self, t: float) -> NDArray[np.float64]:
        """Tremor force (N, ``bam_base``) at t (s): zero-order hold on the tremor grid."""
        return np.array(self._tremor_at(t))

    def force(self, t: float, p_grip: ArrayLike, v_grip: ArrayLike) -> NDArray[np.float64]:
        """Hand force on the grip (N, ``bam_base``) at time t (s) for the grip position (m) and
        velocity (m/s); its norm never exceeds ``max_force_N``."""
        px, py, pz = (float(x) for x in np.asarray(p_grip, dtype=float).reshape(3).tolist())
        vx, vy, vz = (float(x) for x in np.asarray(v_grip, dtype=float).reshape(3).tolist())
        if not all(math.isfinite(x) for x in (t, px, py, pz, vx, vy, vz)):
            raise ValueError("t, p_grip and v_grip must be finite")
        return np.array(self._force_xyz(t, px, py, pz, vx, vy, vz))

    def _force_xyz(
        self, t: float, px: float, py: float, pz: float, vx: float, vy: float, vz: float
    ) -> tuple[float, float, float]:
        """:meth:`force` on plain, finite floats (the sim backend's fast path)."""
        p = self.params
        (xx, xy, xz), (ux, uy, uz) = self.trajectory._cartesian(t - p.reaction_delay_s)
        tx, ty, tz = self._tremor_at(t)
        return hand_force(
            xx, xy, xz, ux, uy, uz, px, py, pz, vx, vy, vz, tx, ty, tz,
            p.stiffness_Npm, p.damping_Nspm, p.max_force_N,
        )  # fmt: skip
