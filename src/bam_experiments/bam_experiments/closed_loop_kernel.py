"""The whole closed loop of :func:`bam_experiments.closed_loop.run_closed_loop` as one compiled
kernel (the batch engine, :mod:`bam_control.kernel`): every control period, for all n periods,
inside one loop over the laws, the rows written into preallocated arrays.

One period of :func:`closed_loop_periods` is the lockstep graph of ``run_closed_loop``::

    driver cycle   command freshness / limits (command_fresh, command_in_limits) → guard_filter
                   → sim_period (SimBackend.apply, advance, read) → ls_velocity_update
    f_ve           ve_force at t = (k + 1)·dt on the measured state (the VE's force_xyz)
    controller     controller_period at the assembler's lockstep dt (step_dt; InteractionController)
    gate           command_admission of the command just computed (DriverCore.admit_command)
    record         true state, hand force (sim_record), energy (sim_energy) every energy_every

The laws are those the classes call (DriverCore, PassivityGuard, VelocityEstimator, the VEs,
SimBackend, InteractionController), so the Trace is the Python loop's, bit for bit; the objects
are left as the Python loop leaves them (the ``*_load_kernel_state`` functions). Batch conditions
only (:func:`kernel_plan` says None otherwise and the caller runs the Python loop): no tare, no
fault, the built-in VEs and controller, a plant the plant kernel expresses. A non-finite sample
(which the Python loop would latch as a fault) or a refused command makes the kernel stop with
a status the caller answers by running the Python loop from the start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.controller_kernel import (
    KernelUnsupported,
    controller_inputs_ok,
    controller_kernel_params,
    controller_kernel_state,
    controller_load_kernel_state,
    controller_period,
)
from bam_control.interaction_controller import InteractionController
from bam_control.kernel import compiled
from bam_control.params import ControllerParams
from bam_control.sample_assembler import step_dt
from bam_driver.driver_laws import (
    ADMIT_OK,
    DriverKernelUnsupported,
    command_admission,
    command_fresh,
    command_in_limits,
    driver_kernel_params,
    driver_kernel_state,
    driver_load_kernel_state,
)
from bam_driver.driver_params import DriverParams
from bam_driver.guard_laws import guard_filter
from bam_driver.velocity import ls_velocity_update
from bam_experiments.closed_loop import Trace, run_objects, trace_from_rows
from bam_sim.params import SimParams
from bam_sim.plant_kernel import (
    SimKernelUnsupportedError,
    sim_energy,
    sim_kernel_params,
    sim_kernel_state,
    sim_load_kernel_state,
    sim_period,
    sim_record,
)
from bam_virtual_env.ve_kernel import VE_NONE, VeKernelUnsupported, ve_force, ve_kernel_params

__all__ = [
    "COLUMNS",
    "STATUS_NON_FINITE",
    "STATUS_OK",
    "STATUS_REFUSED",
    "KernelPlan",
    "closed_loop_periods",
    "kernel_plan",
    "run_closed_loop_kernel",
    "run_kernel_plan",
]

STATUS_OK, STATUS_NON_FINITE, STATUS_REFUSED = 0, 1, 2
"""What :func:`closed_loop_periods` returns first: all periods run; stopped at a non-finite
sample (the Python loop latches a fault there); stopped at a command the gate refused."""

COLUMNS: dict[str, tuple[int, int]] = {}
"""(first column, width) of each Trace array in the kernel's float record: the array of field
(c, w) is the C-order (n, w) block ``record[n·c : n·(c + w)]``, handed to the Trace as it is
(a view, no copy)."""
_c = 0
for _name, _width in (
    ("t", 1),
    ("q", 3),
    ("qd", 3),
    ("q_meas", 3),
    ("qd_meas", 3),
    ("f_u", 3),
    ("f_ve", 3),
    ("f_hand", 3),
    ("u", 3),
    ("actuator", 4),
    ("applied", 4),
):
    COLUMNS[_name] = (_c, _width)
    _c += _width
N_COLUMNS = _c
_ACTUATOR = COLUMNS["actuator"][0]
_APPLIED = COLUMNS["applied"][0]
N_ENERGY = 10
"""Energy columns (Trace.ENERGY_COLUMNS); the kernel's energy rows hold t first."""


def closed_loop_periods(
    k_start: int,
    k_stop: int,
    n: int,
    dt: float,
    dt_ns: int,
    energy_every: int,
    dp: Any,
    ds: Any,
    weights: NDArray[np.float64],
    buf: NDArray[np.float64],
    sp: Any,
    ss: Any,
    vp: Any,
    has_controller: bool,
    cp: Any,
    cs: Any,
    carry: Any,
    record: NDArray[np.float64],
    flags: NDArray[np.bool_],
    energy: NDArray[np.float64],
) -> Any:
    """Periods k_start ≤ k < k_stop of the closed loop (module docstring), recorded into the
    flat ``record`` (:data:`COLUMNS`), ``flags`` (the (n, 3) free flags, then the n motor_mode
    flags, flat) and ``energy`` (flat: the m energy rows' t, then their (m, 10) values).

    ``dp``/``ds``: driver_kernel_params/state; ``weights``/``buf``: the velocity estimator's
    arrays (stepped in place); ``sp``/``ss``: sim_kernel_params/state; ``vp``: ve_kernel_params;
    ``cp``/``cs``: controller_kernel_params/state; without a controller (``has_controller``
    False: all-zero efforts) those of a stand-in default controller, never stepped, so that runs
    with and without one share one compiled signature; ``carry``: (command (4, N·m), its stamp
    ns, energy row, last measurement (position, force, torque, currents, saturated)). Returns
    (status, k reached, ds, ss, cs, carry). The loop the batch engine compiles
    (:func:`bam_control.kernel.compiled`)."""
    timeout_ns, tol_ns, blim, mlim, safe, ddt, ft_tared, window, vmax, gp = dp
    was_fresh, g_rdot, g_phi, g_push, speed_ok, vel_i, vel_count, gs, counts, gate = ds
    cycles, stale, trips, rejected, ft_sat, guard_clamped = counts
    n_commands, n_late = gate
    cmd, stamp, e_row, last = carry
    c0, c1, c2, c3 = cmd
    has_ve = vp[0] != VE_NONE
    n_energy = len(energy) // (N_ENERGY + 1)
    k = k_start
    while k < k_stop:
        now = k * dt_ns
        # ---- DriverCore.cycle_lists: the command's freshness and limits, the guard
        cycles += 1
        fresh = command_fresh(timeout_ns, now, stamp)
        if not fresh:
            stale += 1
            if was_fresh:
                trips += 1
        was_fresh = fresh
        a0, a1, a2, a3 = safe
        if fresh:
            if command_in_limits(blim, mlim, c0, c1, c2, c3):
                a0, a1, a2, a3 = c0, c1, c2, c3
            else:
                rejected += 1
        before = gs[1]
        gs, motor = guard_filter(gp, gs, ddt, a3, g_rdot, g_phi, g_push)
        if gs[1] != before:
            guard_clamped += 1
        if motor != a3:
            a3 = motor
        # ---- SimBackend.apply / advance / read
        ss, e0, e1, e2, fx, fy, fz, tx, ty, tz, sat, u0, u1, u2, u3 = sim_period(
            sp, ss, a0, a1, a2, a3, ddt
        )
        total = ((0.0 + e0 + e1 + e2) + (0.0 + fx + fy + fz) + (0.0 + tx + ty + tz)) + (
            0.0 + u0 + u1 + u2 + u3
        )
        if total - total != 0.0:
            counts = (cycles, stale, trips, rejected, ft_sat, guard_clamped)
            ds = (was_fresh, g_rdot, g_phi, g_push, speed_ok, vel_i, vel_count, gs, counts, gate)
            return STATUS_NON_FINITE, k, ds, ss, cs, (cmd, stamp, e_row, last)
        vel_i, vel_count, v0, v1, v2 = ls_velocity_update(
            weights, buf, window, vel_i, vel_count, e0, e1, e2
        )
        g_rdot = v2
        g_phi = e1
        speed_ok = abs(v0) <= vmax[0] and abs(v1) <= vmax[1] and abs(v2) <= vmax[2]
        if sat:
            ft_sat += 1
        g_push = fx if ft_tared and not sat else 0.0
        last = ((e0, e1, e2), (fx, fy, fz), (tx, ty, tz), (u0, u1, u2, u3), sat)
        # ---- the VE, the controller (SampleAssembler's lockstep step)
        t = (k + 1) * dt
        f0, f1, f2 = 0.0, 0.0, 0.0
        if has_ve:
            f0, f1, f2 = ve_force(vp, t, e0, e1, e2, v0, v1, v2)
        s_dt = step_dt(now, now - dt_ns, k > 0, dt)
        if has_controller:
            if not controller_inputs_ok(s_dt, e0, e1, e2, v0, v1, v2, fx, fy, fz, f0, f1, f2):
                # step_lists raises here: the Python loop says so
                counts = (cycles, stale, trips, rejected, ft_sat, guard_clamped)
                ds = (
                    was_fresh,
                    g_rdot,
                    g_phi,
                    g_push,
                    speed_ok,
                    vel_i,
                    vel_count,
                    gs,
                    counts,
                    gate,
                )
                return STATUS_NON_FINITE, k, ds, ss, cs, (cmd, stamp, e_row, last)
            cs, c0, c1, c2, c3, w0, w1, w2, fr0, fr1, fr2, mm = controller_period(
                cp, cs, s_dt, e0, e1, e2, v0, v1, v2, fx, fy, fz, f0, f1, f2, has_ve
            )
        else:
            c0, c1, c2, c3 = 0.0, 0.0, 0.0, 0.0
            w0, w1, w2 = 0.0, 0.0, 0.0
            fr0, fr1, fr2, mm = False, False, False, False
        # ---- DriverCore.admit_command of the sample just published
        if command_admission(tol_ns, timeout_ns, now, now) != ADMIT_OK:
            counts = (cycles, stale, trips, rejected, ft_sat, guard_clamped)
            ds = (was_fresh, g_rdot, g_phi, g_push, speed_ok, vel_i, vel_count, gs, counts, gate)
            return STATUS_REFUSED, k, ds, ss, cs, (cmd, stamp, e_row, last)
        n_commands += 1
        gate = (n_commands, n_late)
        cmd = (c0, c1, c2, c3)
        stamp = now
        # ---- the row
        q0, q1, q2, qd0, qd1, qd2, h0, h1, h2 = sim_record(sp, ss)
        record[k] = t
        j = n + 3 * k  # q, then the 3-wide fields after it, each an (n, 3) block
        record[j], record[j + 1], record[j + 2] = q0, q1, q2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = qd0, qd1, qd2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = e0, e1, e2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = v0, v1, v2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = fx, fy, fz
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = f0, f1, f2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = h0, h1, h2
        j += 3 * n
        record[j], record[j + 1], record[j + 2] = w0, w1, w2
        j = _ACTUATOR * n + 4 * k
        record[j], record[j + 1], record[j + 2], record[j + 3] = c0, c1, c2, c3
        j = _APPLIED * n + 4 * k
        record[j], record[j + 1], record[j + 2], record[j + 3] = a0, a1, a2, a3
        j = 3 * k
        flags[j], flags[j + 1], flags[j + 2], flags[3 * n + k] = fr0, fr1, fr2, mm
        if k % energy_every == 0 or k == n - 1:
            en = sim_energy(sp, ss)
            energy[e_row] = t
            j = n_energy + N_ENERGY * e_row
            energy[j], energy[j + 1], energy[j + 2], energy[j + 3] = en[0], en[1], en[2], en[3]
            energy[j + 4], energy[j + 5], energy[j + 6] = en[4], en[5], en[6]
            energy[j + 7], energy[j + 8], energy[j + 9] = en[7], en[8], en[9]
            e_row += 1
        k += 1
    counts = (cycles, stale, trips, rejected, ft_sat, guard_clamped)
    ds = (was_fresh, g_rdot, g_phi, g_push, speed_ok, vel_i, vel_count, gs, counts, gate)
    return STATUS_OK, k, ds, ss, cs, (cmd, stamp, e_row, last)


@dataclass
class KernelPlan:
    """The objects of one run and their kernel parameters/state (:func:`kernel_plan`)."""

    backend: Any
    core: Any
    controller: Any
    n: int
    dt: float
    dt_ns: int
    energy_every: int
    dp: Any
    ds: Any
    sp: Any
    ss: Any
    vp: Any
    cp: Any
    cs: Any

    @property
    def has_controller(self) -> bool:
        """Whether the run has a controller (else cp/cs are a stand-in's, never stepped)."""
        return self.controller is not None


def kernel_plan(
    backend: Any, core: Any, ve: Any, controller: Any, n: int, energy_every: int
) -> KernelPlan | None:
    """The kernel's parameters and state for a run over ``backend`` (a fresh SimBackend) and
    ``core`` (its DriverCore), or None when a component cannot run in the kernel (a custom VE or
    controller, a plant configuration the plant kernel does not express, a tare: each
    component's ``*KernelUnsupported``)."""
    try:
        dp, ds = driver_kernel_params(core), driver_kernel_state(core)
        sp = sim_kernel_params(backend)
        ss = sim_kernel_state(backend, n, core.params.dt_s)
        vp = ve_kernel_params(ve)
        # without a controller, a default one's params and state stand in (never stepped)
        ctl = controller if controller is not None else InteractionController(ControllerParams())
        cp, cs = controller_kernel_params(ctl), controller_kernel_state(ctl)
    except (
        DriverKernelUnsupported,
        SimKernelUnsupportedError,
        VeKernelUnsupported,
        KernelUnsupported,
    ):
        return None
    dt = core.params.dt_s
    return KernelPlan(
        backend, core, controller, n, dt, round(dt * 1e9), energy_every, dp, ds, sp, ss, vp, cp, cs
    )


def energy_rows(n: int, energy_every: int) -> int:
    """How many energy rows a run of n periods records: k % energy_every == 0 or the last."""
    return len(range(0, n, energy_every)) + (1 if (n - 1) % energy_every != 0 else 0)


def run_kernel_plan(
    plan: KernelPlan,
    progress: Callable[[float], None] | None = None,
    load_backend: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]] | None:
    """Run all periods of ``plan`` through the compiled :func:`closed_loop_periods` (about 10
    calls when ``progress`` is given, the state carried between them) and write the stepped
    state back into the objects: (record, flags, energy), or None when the kernel stopped
    (a non-finite sample, a refused command: the caller runs the Python loop instead).
    ``load_backend`` False leaves the backend as the pre-draw left it (its generators advanced,
    its plant at the start): for a caller that drops it, which saves the plant's write-back
    (~5 ms of a 37.8 s trial, mostly the tremor grid made a list again)."""
    p = plan
    n = p.n
    record = np.zeros(n * N_COLUMNS)
    flags = np.zeros(4 * n, dtype=np.bool_)
    energy = np.zeros(energy_rows(n, p.energy_every) * (N_ENERGY + 1))
    vel = p.core.velocity_estimator
    z3 = (0.0, 0.0, 0.0)
    carry: Any = ((0.0, 0.0, 0.0, 0.0), 0, 0, (z3, z3, z3, (0.0, 0.0, 0.0, 0.0), False))
    kernel = compiled(closed_loop_periods)
    chunk = n if progress is None else max(1, -(-n // 10))
    ds, ss, cs = p.ds, p.ss, p.cs
    k = 0
    while k < n:
        stop = min(n, k + chunk)
        status, k, ds, ss, cs, carry = kernel(
            k, stop, n, p.dt, p.dt_ns, p.energy_every, p.dp, ds, vel.weights, vel.buf,
            p.sp, ss, p.vp, p.has_controller, p.cp, cs, carry, record, flags, energy,
        )  # fmt: skip
        if status != STATUS_OK:
            return None
        if progress is not None:
            progress(k / n)
    if load_backend:
        sim_load_kernel_state(p.backend, ss)
    pos, force, torque, cur, sat = carry[3]
    driver_load_kernel_state(p.core, ds, ([*pos], [*force], [*torque], [*cur], bool(sat)))
    if p.controller is not None:
        controller_load_kernel_state(p.controller, cs)
    return record, flags, energy


def run_closed_loop_kernel(
    sim: SimParams,
    duration_s: float,
    seed: int,
    ve: Any = None,
    controller: Any = None,
    driver: DriverParams | None = None,
    energy_every: int = 10,
    operator_enabled: bool = True,
    progress: Callable[[float], None] | None = None,
) -> Trace | None:
    """:func:`bam_experiments.closed_loop.run_closed_loop` through the kernel (same arguments,
    the same Trace bit for bit), or None when the configuration is not the kernel's or the
    kernel stopped (the caller then runs the Python loop). Compiled when
    :func:`bam_control.kernel.engine` is "numba", else the same loop interpreted."""
    backend, core, n = run_objects(sim, duration_s, seed, driver, operator_enabled)
    plan = kernel_plan(backend, core, ve, controller, n, energy_every)
    if plan is None:
        return None
    out = run_kernel_plan(plan, progress, load_backend=False)  # the backend is dropped here
    if out is None:
        return None
    record, flags, energy = out
    n, m = plan.n, len(energy) // (N_ENERGY + 1)
    cols = {name: record[n * c : n * (c + w)].reshape(n, w) for name, (c, w) in COLUMNS.items()}
    return trace_from_rows(
        cols.pop("t").reshape(n),
        cols,
        flags[: 3 * n].reshape(n, 3),
        flags[3 * n :],
        energy[:m],
        energy[m:].reshape(m, N_ENERGY),
        ve is not None,
        core,
    )


def compile_kernel() -> float:
    """Compile the kernel into the cache, or load it from there (the first batch run after a
    law's source changes waits for this otherwise): a 3-period run of the default plant without
    a controller, whose signature every run shares. Returns the seconds it took."""
    import time

    from bam_sim.params import load_sim_params

    t0 = time.perf_counter()
    if run_closed_loop_kernel(load_sim_params(), 0.003, 0) is None:
        raise RuntimeError("the default plant did not run in the batch kernel")
    return time.perf_counter() - t0
