"""The simulated BAM as the batch engine's kernel: :class:`~bam_sim.backend.SimBackend`'s
period ``apply(command); advance(dt); read()`` as one law over tuples (:mod:`bam_control.kernel`).

:func:`sim_kernel_params` packs a backend's constants, :func:`sim_kernel_state` its state and the
random numbers a run of ``n_periods`` consumes, :func:`sim_period` is one period (the very laws
the classes call: :func:`bam_driver.brake_lut.lut_current`, :func:`bam_sim.brake.
brake_set_current`, :func:`bam_sim.plant.plant_substeps`, :func:`bam_sim.operator.hand_force`,
:func:`bam_sim.sensors.ft_reading`, ...), :func:`sim_record` and :func:`sim_energy` what
``run_closed_loop`` records of the plant, and :func:`sim_load_kernel_state` writes a state back so
that the objects equal those of the same periods run through the classes.

Random streams. Each is drawn in Python with the calls the classes make, in their order, into a
float64 array the kernel reads with an index in the state: the friction noise w
(``rng.standard_normal(noise.BLOCK)``, n substeps' normals per period), the F/T noise
(``rng.standard_normal((sensors.NOISE_BLOCK, 6))``, six per period) and the operator's tremor
(its grid extended up to the run's last time as :meth:`~bam_sim.operator.Operator.
_extend_tremor` does, chunk by chunk: the chunks' normals drawn in Python, their low-pass
:func:`~bam_sim.operator.tremor_lowpass` compiled, since the Python loop over a trial's ~40,000
grid points took as long as the kernel's whole run). Each consumption per period is fixed by
dt, so :func:`sim_kernel_state` draws what the run needs (and a block ahead at most);
:func:`sim_load_kernel_state` keeps the blocks a Python run
would have drawn by then and puts the generators back to the state after them.

Batch conditions only: no pending trajectory switch, no ``hand_force_override``, one trajectory
from the start of the schedule (else :class:`SimKernelUnsupportedError`). A period the classes would
refuse (a non-finite motor command, dt, or hand force) or one whose pre-drawn numbers ran out
returns NaN encoders and the state unchanged: the caller reruns the run in Python.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from bam_control.kernel import compiled, law
from bam_driver.brake_lut import lut_current
from bam_sim.backend import SimBackend
from bam_sim.brake import brake_lag_factor, brake_set_current
from bam_sim.noise import BLOCK, ou_coefficients
from bam_sim.operator import (
    TREMOR_CHUNK,
    TargetTrajectory,
    hand_force,
    target_cartesian,
    tremor_index,
    tremor_lowpass,
)
from bam_sim.plant import (
    balance_potential,
    grip_state,
    kinetic_energy,
    motor_command,
    motor_lag_factor,
    plant_substeps,
    stop_potential,
    substep_count,
)
from bam_sim.sensors import NOISE_BLOCK, encoder_counts, ft_reading

__all__ = [
    "SimKernelUnsupportedError",
    "sim_energy",
    "sim_kernel_params",
    "sim_kernel_state",
    "sim_load_kernel_state",
    "sim_period",
    "sim_record",
]


class SimKernelUnsupportedError(ValueError):
    """The backend is in a state :func:`sim_period` does not model (run it in Python)."""


def sim_kernel_params(backend: SimBackend) -> tuple[Any, ...]:
    """The constants of ``backend`` for :func:`sim_period`: (plant constants
    (:data:`bam_sim.plant.PLANT_CONSTANTS`), brakes, brake table, sensors, operator, trajectory,
    plant limits). Raises :class:`SimKernelUnsupportedError` outside the batch conditions."""
    _check_supported(backend)
    plant = backend.plant
    p = plant.params
    brakes = plant._brakes
    bp = brakes.params
    s0, s1, s2 = brakes._spans
    brk = (
        np.array(brakes._radii, dtype=np.float64),
        float(brakes._inv_n),
        float(brakes._imax),
        float(bp.threshold_current_A),
        float(brakes._w),
        float(brakes._s0),
        float(s0),
        float(s1),
        float(s2),
        float(brakes._k_span),
        float(brakes._tau),
    )
    lut = backend.lut
    tab = (
        np.array(lut._t, dtype=np.float64),
        np.array(lut._c, dtype=np.float64),
        np.array(lut._slope, dtype=np.float64),
    )
    enc, ft = plant._encoders, plant._ft
    r0, r1, r2 = (float(x) for x in enc.resolution)
    lim = tuple(float(x) for x in ft._range)
    sens = (
        r0,
        r1,
        r2,
        float(ft._std[0]),
        float(ft._std[1]),
        float(ft._res[0]),
        float(ft._res[1]),
        (lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]),
    )
    op = backend.operator
    opp = op.params
    opr = (
        bool(backend.operator_enabled),
        float(opp.stiffness_Npm),
        float(opp.damping_Nspm),
        float(opp.max_force_N),
        float(opp.reaction_delay_s),
        float(opp.tremor_sample_s),
        float(op._t0),
    )
    from_s, tr = _trajectory(backend)
    c0, c1, c2 = (float(x) for x in tr.params.centre)
    trj = (
        float(from_s),
        float(tr._fbar),
        float(tr._half_df),
        float(tr._ws),
        float(tr.params.amplitude),
        int(tr._axis),
        c0,
        c1,
        c2,
    )
    noise = plant._noise
    misc = (
        float(p.max_substep_s),
        float(p.motor.torque_limit_nm),
        float(p.motor.electrical_time_constant_s),
        float(p.motor.torque_constant_NmpA),
        float(noise.std),
        float(noise.cutoff_hz),
        float(plant._vb0),
    )
    return (plant.constants, brk, tab, sens, opr, trj, misc)


def _check_supported(backend: SimBackend) -> None:
    if backend._closed:
        raise SimKernelUnsupportedError("the backend is closed")
    if backend._pending:
        raise SimKernelUnsupportedError("a trajectory switch is pending")
    if backend.hand_force_override is not None:
        raise SimKernelUnsupportedError("hand_force_override is set")
    _trajectory(backend)


def _trajectory(backend: SimBackend) -> tuple[float, TargetTrajectory]:
    """(from_s, the one trajectory) of the operator's schedule."""
    sched = backend.operator.trajectory
    if isinstance(sched, TargetTrajectory):
        return 0.0, sched
    entries = sched._entries
    if len(entries) != 1:
        raise SimKernelUnsupportedError("the trajectory schedule has switches")
    return entries[0]


@dataclass
class _Stream:
    """A pre-drawn stream: the unread rest of the class's block (``rest`` numbers), the blocks
    of ``block_len`` drawn after it and the generator's state after j of them (``states[j]``)."""

    rest: int
    block_len: int
    blocks: list[np.ndarray]
    states: list[Any]

    def blocks_used(self, consumed: int) -> int:
        """The blocks the class has drawn once ``consumed`` numbers are read (it draws a block
        when it needs a number and has none left)."""
        return 0 if consumed <= self.rest else -(-(consumed - self.rest) // self.block_len)

    def restore(self, consumed: int, old: list[float], old_idx: int) -> tuple[list[float], int]:
        """The class's (block, index) once ``consumed`` numbers are read; ``old``, ``old_idx``:
        its block and index when the stream was pre-drawn."""
        b = self.blocks_used(consumed)
        if b == 0:
            return old, old_idx + consumed
        return self.blocks[b - 1].tolist(), consumed - self.rest - (b - 1) * self.block_len


@dataclass
class _Draws:
    """What :func:`sim_load_kernel_state` needs to put a backend's streams where a Python run
    leaves them: the friction noise's and the F/T noise's pre-draws and the blocks they were in,
    the tremor's length before its extension and the generator's state after each chunk."""

    noise: _Stream
    noise_buf: list[float]
    noise_idx: int
    ft: _Stream
    ft_buf: list[float]
    ft_idx: int
    tremor_len0: int
    tremor_states: list[Any]


_DRAWS: weakref.WeakKeyDictionary[SimBackend, _Draws] = weakref.WeakKeyDictionary()


def _predraw(
    rng: np.random.Generator, rest: list[float], need: int, draw: Any
) -> tuple[np.ndarray, _Stream]:
    """The array of ``rest`` followed by as many blocks ``draw(rng)`` as ``need`` numbers take."""
    states = [rng.bit_generator.state]
    blocks: list[np.ndarray] = []
    have = len(rest)
    while have < need:
        b = draw(rng)
        blocks.append(b)
        have += len(b)
        states.append(rng.bit_generator.state)
    block_len = len(blocks[0]) if blocks else 1
    arr = np.concatenate([np.asarray(rest, dtype=np.float64), *blocks])
    return arr, _Stream(len(rest), block_len, blocks, states)


def _undo_predraw(backend: SimBackend) -> None:
    """The generators as before :func:`sim_kernel_state`'s last pre-draw, if one is pending
    (the objects' blocks, indices and tremor grid were never changed)."""
    d = _DRAWS.pop(backend, None)
    if d is None:
        return
    plant, op = backend.plant, backend.operator
    plant._noise._rng.bit_generator.state = d.noise.states[0]
    plant._ft._rng.bit_generator.state = d.ft.states[0]
    op._rng.bit_generator.state = d.tremor_states[0]


def sim_kernel_state(backend: SimBackend, n_periods: int, dt_s: float) -> tuple[Any, ...]:
    """The state of ``backend`` for :func:`sim_period`, with the random numbers ``n_periods``
    periods of ``dt_s`` (s) consume pre-drawn (module docstring). Raises
    :class:`SimKernelUnsupportedError` outside the batch conditions.

    The objects are left as they were but for their generators, which the pre-draw advanced:
    :func:`sim_load_kernel_state` of the state returned (or of one a kernel stepped from it)
    puts them where a Python run of as many periods leaves them; a second call before that
    first undoes the pending pre-draw (a kernel that stopped, a run never started)."""
    _check_supported(backend)
    _undo_predraw(backend)
    plant = backend.plant
    brakes = plant._brakes
    n_sub, _ = substep_count(dt_s, plant.params.max_substep_s)
    noise = plant._noise
    xi, s_noise = _predraw(
        noise._rng,
        noise._buf[noise._idx :],
        n_periods * n_sub,
        lambda rng: rng.standard_normal(BLOCK),
    )
    ft = plant._ft
    ftn, s_ft = _predraw(
        ft._rng,
        ft._noise[ft._i :],
        6 * n_periods,
        lambda rng: rng.standard_normal((NOISE_BLOCK, 6)).ravel(),
    )
    op = backend.operator
    len0 = len(op._tremor)
    t_states = [op._rng.bit_generator.state]
    normals: list[np.ndarray] = []
    if backend.operator_enabled:  # Operator._extend_tremor's chunks, filtered compiled
        t_end = plant._t + (n_periods + 1) * dt_s
        k_end = tremor_index(t_end, op._t0, op.params.tremor_sample_s)
        while k_end >= len0 + 3 * TREMOR_CHUNK * len(normals):
            normals.append(op.tremor_normals())
            t_states.append(op._rng.bit_generator.state)
    trem = np.concatenate([np.array(op._tremor, dtype=np.float64), *normals])
    if normals:
        compiled(tremor_lowpass)(trem, len0, len(trem), op._a, op._b)
    _DRAWS[backend] = _Draws(
        s_noise, noise._buf, noise._idx, s_ft, ft._noise, ft._i, len0, t_states
    )
    c = brakes.currents_A
    tg = brakes.targets_nm
    h = backend.last_hand_list()
    cmd = backend._cmd
    return (
        tuple(float(x) for x in plant.substep_state()),
        float(plant._t),
        (float(c[0]), float(c[1]), float(c[2]), float(tg[0]), float(tg[1]), float(tg[2])),
        np.array(brakes._plays, dtype=np.float64),
        (float(h[0]), float(h[1]), float(h[2])),
        (float(cmd[0]), float(cmd[1]), float(cmd[2]), float(cmd[3])),
        xi,
        0,
        ftn,
        0,
        trem,
        -1,
        -1.0,
        (0, 0.0, 0.0, 0.0, 0.0, 0.0),
    )


@law(inline=True)
def sim_period(
    P: Any, S: Any, cmd0: float, cmd1: float, cmd2: float, cmd3: float, dt: float
) -> Any:
    """One period of the simulated BAM: ``backend.apply([cmd0, cmd1, cmd2, cmd3])`` (brake shaft
    torques N·m through the table, motor N·m), ``backend.advance(dt)`` (s), ``backend.read()``.

    Returns (S, encoders (rad, rad, m), F/T force (N) and torque (N·m) in ``bam_ft_sensor``,
    saturated, coil currents (A) and the motor current (A)); NaN encoders and ``S`` itself when
    the classes would refuse the period or a pre-drawn stream ran out (module docstring)."""
    pp, brk, tab, sens, opr, trj, misc = P
    sub, t, br, plays, _, _, xi, xi_idx, ftn, ft_idx, trem, kmax, last_dt, per_dt = S
    max_sub, torque_limit, te, kt, noise_std, noise_cutoff, _ = misc
    radii, inv_n, imax, thr, w, s0, span0, span1, span2, k_span, tau = brk
    nan = math.nan
    bad = (S, nan, nan, nan, nan, nan, nan, nan, nan, nan, False, nan, nan, nan, nan)
    if not (0.0 < dt < math.inf) or cmd3 - cmd3 != 0.0:
        return bad
    if dt == last_dt:  # the substeps and lag factors of this dt, as the classes cache them
        n, h, noise_a, noise_b, motor_lag, brake_lag = per_dt
    else:
        n, h = substep_count(dt, max_sub)
        noise_a, noise_b = ou_coefficients(noise_std, noise_cutoff, h)
        motor_lag, brake_lag = motor_lag_factor(h, te), brake_lag_factor(h, tau)
        per_dt = (n, h, noise_a, noise_b, motor_lag, brake_lag)
    if xi_idx + n > len(xi) or ft_idx + 6 > len(ftn):
        return bad
    # apply: the brake table's currents
    t_tab, c_tab, s_tab = tab
    i0 = lut_current(t_tab, c_tab, s_tab, cmd0)
    i1 = lut_current(t_tab, c_tab, s_tab, cmd1)
    i2 = lut_current(t_tab, c_tab, s_tab, cmd2)
    # advance: the operator's hand force at the present state and time
    enabled, k_op, d_op, fmax, delay, sample_s, t0 = opr
    if enabled:
        th, ph, r, vth, vph, vr, ct, st, cp, sp = (
            sub[0], sub[1], sub[2], sub[3], sub[4], sub[5], sub[6], sub[7], sub[8], sub[9],
        )  # fmt: skip
        px, py, pz, vx, vy, vz = grip_state(th, ph, r, vth, vph, vr, ct, st, cp, sp)
        tot = t + px + py + pz + vx + vy + vz
        if tot - tot != 0.0:
            return bad
        from_s, fbar, half_df, ws, amp, axis, c0, c1, c2 = trj
        xx, xy, xz, ux, uy, uz = target_cartesian(
            t - delay - from_s, fbar, half_df, ws, amp, axis, c0, c1, c2
        )
        kt_idx = tremor_index(t, t0, sample_s)
        if kt_idx + 3 > len(trem):
            return bad
        if kt_idx > kmax:
            kmax = kt_idx
        fx, fy, fz = hand_force(
            xx, xy, xz, ux, uy, uz, px, py, pz, vx, vy, vz,
            trem[kt_idx], trem[kt_idx + 1], trem[kt_idx + 2], k_op, d_op, fmax,
        )  # fmt: skip
        tot = fx + fy + fz
        if tot - tot != 0.0:
            return bad
    else:
        fx = fy = fz = 0.0
    # the plant's step: the brakes' new currents, the motor's saturation, the substeps
    npl = len(radii)
    cur0, tg0 = brake_set_current(
        i0, br[0], br[3], plays, 0, radii, inv_n, imax, thr, w, s0, span0, k_span
    )
    cur1, tg1 = brake_set_current(
        i1, br[1], br[4], plays, npl, radii, inv_n, imax, thr, w, s0, span1, k_span
    )
    cur2, tg2 = brake_set_current(
        i2, br[2], br[5], plays, 2 * npl, radii, inv_n, imax, thr, w, s0, span2, k_span
    )
    tau_cmd = motor_command(cmd3, torque_limit)
    sub = plant_substeps(
        pp, sub, n, h, fx, fy, fz, tau_cmd, motor_lag, brake_lag,
        tg0, tg1, tg2, noise_a, noise_b, xi, xi_idx,
    )  # fmt: skip
    t += dt
    # read: encoders, F/T, currents
    r0, r1, r2, fs, ts, fr, tr, lim = sens
    e0, e1, e2 = encoder_counts(sub[0], sub[1], sub[2], r0, r1, r2)
    j = ft_idx
    a0, a1, a2, m0, m1, m2, saturated = ft_reading(
        sub[6], sub[7], sub[8], sub[9], fx, fy, fz,
        ftn[j], ftn[j + 1], ftn[j + 2], ftn[j + 3], ftn[j + 4], ftn[j + 5], fs, ts, fr, tr, lim,
    )  # fmt: skip
    S = (
        sub, t, (cur0, cur1, cur2, tg0, tg1, tg2), plays, (fx, fy, fz), (i0, i1, i2, cmd3),
        xi, xi_idx + n, ftn, ft_idx + 6, trem, kmax, dt, per_dt,
    )  # fmt: skip
    return (
        S, e0, e1, e2, a0, a1, a2, m0, m1, m2, saturated, cur0, cur1, cur2, sub[10] / kt,
    )  # fmt: skip


@law(inline=True)
def sim_record(
    P: Any, S: Any
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """(q (rad, rad, m), q̇ (rad/s, rad/s, m/s), the last hand force (N, ``bam_base``)): the true
    state the Trace records (``plant.q_list()``, ``qd_list()``, ``backend.last_hand_list()``)."""
    sub, hand = S[0], S[4]
    return sub[0], sub[1], sub[2], sub[3], sub[4], sub[5], hand[0], hand[1], hand[2]


@law(inline=True)
def sim_energy(
    P: Any, S: Any
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """The ten ``Trace.ENERGY_COLUMNS`` of ``plant.energy()`` (J): kinetic, the works of the
    motor, brakes, friction, gravity, hand, end stops and the numerical one, the balancer's, and
    the potential (balancer's change + the end stops' stored energy)."""
    pp, sub, vb0 = P[0], S[0], P[6][6]
    return (
        kinetic_energy(pp, sub), sub[17], sub[15], sub[16], sub[18], sub[20], sub[21], sub[22],
        sub[19], (balance_potential(pp, sub) - vb0) + stop_potential(pp, sub),
    )  # fmt: skip


def sim_load_kernel_state(backend: SimBackend, S: tuple[Any, ...]) -> None:
    """Write a :func:`sim_period` state back into ``backend`` (the plant, brakes, streams,
    operator, last command and hand force), as the same periods run through the classes leave
    them. ``S`` must come from :func:`sim_kernel_state` of this backend (and its periods)."""
    draws = _DRAWS.pop(backend)
    sub, t, br, plays, hand, cmd, _, xi_idx, _, ft_idx, trem, kmax, last_dt, _ = S
    plant = backend.plant
    brakes = plant._brakes
    plant.load_substep_state(tuple(float(x) for x in sub))
    plant._t = float(t)
    brakes.currents_A = [float(br[0]), float(br[1]), float(br[2])]
    brakes.targets_nm = [float(br[3]), float(br[4]), float(br[5])]
    brakes._plays = [float(x) for x in plays]
    if last_dt > 0.0:  # the per-dt caches as the last step left them
        dt = float(last_dt)
        p = plant.params
        n, h = substep_count(dt, p.max_substep_s)
        plant._step_dt, plant._step_nh, plant._step_p = dt, (n, h), p
        if h != plant._motor_h:
            plant._motor_h = h
            plant._motor_alpha = motor_lag_factor(h, p.motor.electrical_time_constant_s)
        brakes.lag_factor(h)
        plant._noise.coefficients(h)
        plant._fh = (float(hand[0]), float(hand[1]), float(hand[2]))
        if backend.operator_enabled:
            backend._hand = plant._fh
        else:
            backend._hand = np.zeros(3)
        backend._cmd = [float(cmd[0]), float(cmd[1]), float(cmd[2]), float(cmd[3])]
    noise = plant._noise
    s = draws.noise
    noise._buf, noise._idx = s.restore(int(xi_idx), draws.noise_buf, draws.noise_idx)
    noise._rng.bit_generator.state = s.states[s.blocks_used(int(xi_idx))]
    ft = plant._ft
    s = draws.ft
    ft._noise, ft._i = s.restore(int(ft_idx), draws.ft_buf, draws.ft_idx)
    ft._rng.bit_generator.state = s.states[s.blocks_used(int(ft_idx))]
    op = backend.operator
    len0, chunk = draws.tremor_len0, 3 * TREMOR_CHUNK
    k = int(kmax)
    used = 0 if k < len0 else -(-(k + 1 - len0) // chunk)
    op._tremor.extend(trem[len0 : len0 + used * chunk].tolist())
    op._rng.bit_generator.state = draws.tremor_states[used]
