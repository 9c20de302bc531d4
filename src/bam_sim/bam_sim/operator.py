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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_control.kinematics import grip_position, jacobian_times, trig
from bam_sim.params import OperatorParams, TrajectoryParams

__all__ = ["Operator", "TargetTrajectory", "TrajectorySchedule"]

_AXIS_INDEX = {"yaw": 0, "pitch": 1, "linear": 2}
_CHUNK = 4096


class TargetTrajectory:
    """Sinusoidal target along one joint axis about a centre configuration.

    Phase ψ(t) = 2π ∫ f, with a raised-cosine frequency sweep
    ``f(t) = f̄ − (Δf/2) cos(2π t / T_s)`` between ``frequency_hz`` (t = 0) and ``sweep_to_hz``
    (t = T_s/2); a pure sinusoid when both are equal. Defined for all t (also t < 0).
    """

    def __init__(self, params: TrajectoryParams) -> None:
        self.params = params
        self._axis = _AXIS_INDEX[params.axis]
        self._fbar = 0.5 * (params.frequency_hz + params.sweep_to_hz)
        self._half_df = 0.5 * (params.sweep_to_hz - params.frequency_hz)
        self._ws = 2.0 * math.pi / params.sweep_period_s

    def frequency_hz(self, t: float) -> float:
        """Instantaneous frequency f(t) (Hz)."""
        return self._fbar - self._half_df * math.cos(self._ws * t)

    def phase_rad(self, t: float) -> float:
        """Phase ψ(t) (rad)."""
        return 2.0 * math.pi * (self._fbar * t - self._half_df / self._ws * math.sin(self._ws * t))

    def _joint(self, t: float) -> tuple[list[float], list[float]]:
        psi = self.phase_rad(t)
        a = self.params.amplitude
        q = list(self.params.centre)
        qd = [0.0, 0.0, 0.0]
        q[self._axis] += a * math.sin(psi)
        qd[self._axis] = a * math.cos(psi) * 2.0 * math.pi * self.frequency_hz(t)
        return q, qd

    def joint_position(self, t: float) -> NDArray[np.float64]:
        """Target configuration (rad, rad, m) at t (s)."""
        return np.array(self._joint(t)[0])

    def joint_velocity(self, t: float) -> NDArray[np.float64]:
        """Target joint velocity (rad/s, rad/s, m/s) at t (s)."""
        return np.array(self._joint(t)[1])

    def _cartesian(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(target grip position p (m), velocity ṗ = J q̇ (m/s)) in ``bam_base`` at t (s)."""
        (th, ph, r), (vth, vph, vr) = self._joint(t)
        cs = trig(th, ph)
        return grip_position(th, ph, r, cs), jacobian_times(th, ph, r, vth, vph, vr, cs)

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


def tremor_chunk(xi: list[list[float]], last: list[float], a: float, b: float) -> list[float]:
    """The tremor's first-order low-pass w_k = a·w_(k-1) + b·ξ_k over a chunk of (x, y, z)
    normals ``xi`` from the last grid point ``last`` (N): the grid points, flat (N)."""
    y0, y1, y2 = last
    out: list[float] = []
    for x0, x1, x2 in xi:
        y0 = b * x0 + a * y0
        y1 = b * x1 + a * y1
        y2 = b * x2 + a * y2
        out += (y0, y1, y2)
    return out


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
        t = t - self._t0
        k = math.floor(t / self.params.tremor_sample_s)
        k = 3 * k if k > 0 else 0
        while k >= len(self._tremor):
            self._tremor.extend(
                tremor_chunk(
                    self._rng.standard_normal((_CHUNK, 3)).tolist(),
                    self._tremor[-3:],
                    self._a,
                    self._b,
                )
            )
        return self._tremor[k : k + 3]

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
        k, d = p.stiffness_Npm, p.damping_Nspm
        fx = k * (xx - px) + d * (ux - vx) + tx
        fy = k * (xy - py) + d * (uy - vy) + ty
        fz = k * (xz - pz) + d * (uz - vz) + tz
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > p.max_force_N:
            scale = p.max_force_N / norm
            fx, fy, fz = fx * scale, fy * scale, fz * scale
        return fx, fy, fz
