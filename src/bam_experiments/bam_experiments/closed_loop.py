"""Closed-loop batch simulation: plant + operator + VE + controller in lockstep at 1 kHz (no ROS).

Every control period (dt = 1 / DriverParams.rate_hz) of :func:`run_closed_loop` is one step of a
single-commander lockstep graph, through the same cores and policies as the live one::

    frame = core.cycle(now, command, stamp)          # DriverCore over SimBackend: apply the last
                                                     # command, step physics, read, estimate q̇
    f_ve  = ve.force(t, frame.position, frame.velocity)    # or None (no VE: free motion)
    step  = assembler: wrench, joint state, f_ve     # SampleAssembler, the driver's publish order
    out   = controller.step(step.dt_s, step.position, step.velocity, step.force, step.ve_force)
    core.admit_command(step.stamp_ns, now)           # DriverCore's command-stamp gate
    command, stamp = out.actuator, step.stamp_ns     # applied in the next cycle

The batch run therefore uses exactly the sensor pipeline of the ROS driver (DriverCore: quantized
encoders → least-squares velocity, tared F/T, command watchdog/validation) and the controller
node's sample assembly (:class:`bam_control.sample_assembler.SampleAssembler`: stamp match, dt).
``controller=None`` means "nothing commanded": all-zero efforts, as a disabled controller node
sends (the passive device of the Table I trial). A sample the assembler would not step once, or
a command the gate refuses, cannot happen in lockstep: it raises RuntimeError.

Speed: with numba (``bam_control.kernel.engine()`` "numba") the whole run is one compiled loop
over the laws these classes call (:mod:`bam_experiments.closed_loop_kernel`), the same Trace bit
for bit; the Python loop below (``BAM_ENGINE=python``, or what the kernel does not express)
evaluates the VE through its float form ``VirtualEnvironment.force_xyz`` (the law the VE node
renders), the controller and the driver core through their list fast paths.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.kernel import engine
from bam_control.kinematics import attitude_times, grip_position, jacobian_times, trig
from bam_control.sample_assembler import SampleAssembler
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.passivity_guard import GuardState
from bam_sim.backend import SimBackend
from bam_sim.params import SimParams

__all__ = ["Trace", "run_closed_loop", "run_objects", "trace_from_rows"]

FloatArray = NDArray[np.float64]
VeFn = Callable[[float, Sequence[float], Sequence[float]], Sequence[float]]


@dataclass
class Trace:
    """Arrays recorded by :func:`run_closed_loop`, one row per control period.

    t (s) measurement time; q, qd true joint state; q_meas (encoders), qd_meas (estimated);
    f_u (N, sensor frame, tared); f_u_base = A(q_meas) f_u (N, ``bam_base``); f_ve (N, base; zeros
    when there is no VE, see ``has_ve``); p, pd grip position/velocity from the measured state
    (m, m/s, base; pd = J(q_meas) qd_meas); f_hand (N, base) the operator's true force; u (joint
    effort), actuator (4,) command computed at that row (applied during the next period);
    applied (4,) the command the driver applied during the period that ended at t; free (3,) bool,
    motor_mode bool; energy_t and energy (rows every ``energy_every`` periods: kinetic, motor,
    brakes, friction, gravity, hand, end stops, numerical, balance (the pitch balancer residual's
    work), potential (its potential change + the end stops' stored energy), in J); counters of the
    DriverCore."""

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    q_meas: FloatArray
    qd_meas: FloatArray
    f_u: FloatArray
    f_u_base: FloatArray
    f_ve: FloatArray
    p: FloatArray
    pd: FloatArray
    f_hand: FloatArray
    u: FloatArray
    actuator: FloatArray
    applied: FloatArray
    free: NDArray[np.bool_]
    motor_mode: NDArray[np.bool_]
    energy_t: FloatArray
    energy: FloatArray
    has_ve: bool
    counters: dict[str, int] = field(default_factory=dict)
    guard: GuardState | None = None
    """The driver's passivity guard at the end of the run: its counters and energy account."""

    ENERGY_COLUMNS = (
        "kinetic",
        "motor",
        "brakes",
        "friction",
        "gravity",
        "hand",
        "end_stops",
        "numerical",
        "balance",
        "potential",
    )

    def window(self, t_start: float) -> NDArray[np.bool_]:
        """Boolean mask of rows with t ≥ t_start (s), e.g. after the settling interval."""
        return self.t >= t_start


def run_closed_loop(
    sim: SimParams,
    duration_s: float,
    seed: int,
    ve: Any = None,
    controller: Any = None,
    driver: DriverParams | None = None,
    energy_every: int = 10,
    operator_enabled: bool = True,
    progress: Callable[[float], None] | None = None,
) -> Trace:
    """Simulate ``duration_s`` seconds and record a :class:`Trace` (see the module docstring).

    ``sim``: plant, operator and trajectory; the plant starts at ``sim.trajectory.centre`` at
    rest. ``ve``: a VirtualEnvironment or None (free motion). ``controller``: an
    InteractionController (mode on/off) or None (actuators off). ``seed`` makes the run
    deterministic. ``progress(fraction)`` is called about 100 times (about 10 in the kernel).

    With the batch engine (:func:`bam_control.kernel.engine` "numba") a configuration every
    component's kernel expresses runs as one compiled kernel
    (:func:`bam_experiments.closed_loop_kernel.run_closed_loop_kernel`), the same Trace bit for
    bit; anything else (``BAM_ENGINE=python``, a custom VE or controller, a fault) runs the
    Python loop below."""
    if engine() == "numba":
        from bam_experiments.closed_loop_kernel import run_closed_loop_kernel

        trace = run_closed_loop_kernel(
            sim, duration_s, seed, ve, controller, driver, energy_every, operator_enabled, progress
        )
        if trace is not None:
            return trace
    return _run_python_loop(
        sim, duration_s, seed, ve, controller, driver, energy_every, operator_enabled, progress
    )


def _run_python_loop(
    sim: SimParams,
    duration_s: float,
    seed: int,
    ve: Any,
    controller: Any,
    driver: DriverParams | None,
    energy_every: int,
    operator_enabled: bool,
    progress: Callable[[float], None] | None,
) -> Trace:
    """The interpreted loop of :func:`run_closed_loop` (the module docstring)."""
    backend, core, n = run_objects(sim, duration_s, seed, driver, operator_enabled)
    dt = core.params.dt_s
    plant = backend.plant
    q_list, qd_list, hand_list = plant.q_list, plant.qd_list, backend.last_hand_list
    ve_fn = ve.force_xyz if ve is not None else None
    has_ve = ve_fn is not None
    # InteractionController and DriverCore over a SimBackend: their list fast paths (the same
    # values as step() / cycle(), without building and unpacking arrays every period)
    from bam_control.interaction_controller import InteractionController
    from bam_control.params import ControllerParams

    fast_ctl = type(controller) is InteractionController
    step: Any = (  # step_lists or the step() of another controller type
        (controller.step_lists if fast_ctl else controller.step) if controller is not None else None
    )
    cycle = core.cycle_lists
    admit = core.admit_command
    dt_ns = round(dt * 1e9)
    # The controller node's timeouts (a lockstep run never comes near them: same-sample sets).
    cp = controller.params if fast_ctl else ControllerParams()
    asm = SampleAssembler(cp.sensor_timeout_s, cp.ve_timeout_s, first_dt_s=dt)
    asm.ve_expected = has_ve
    on_wrench, on_joint_state, on_ve = asm.wrench, asm.joint_state, asm.ve_force

    # The recorded columns as flat lists of numbers, one extend per step (turned into (n, k) arrays
    # at the end): no row objects are kept, so the garbage collector has nothing to traverse
    # and the final conversion is one pass over plain floats.
    rows_t: list[float] = []
    cols: dict[str, list[Any]] = {
        k: []
        for k in (
            "q",
            "qd",
            "q_meas",
            "qd_meas",
            "f_u",
            "f_ve",
            "f_hand",
            "u",
            "actuator",
            "applied",
            "free",
        )
    }
    (
        c_q,
        c_qd,
        c_qm,
        c_qdm,
        c_fu,
        c_fve,
        c_fh,
        c_u,
        c_act,
        c_app,
        c_free,
    ) = (c.extend for c in cols.values())
    c_mm: list[bool] = []
    en_t: list[float] = []
    en: list[float] = []  # flat, len(Trace.ENERGY_COLUMNS) per row
    command: Any = np.zeros(4)
    stamp = 0
    zero3 = (0.0, 0.0, 0.0)
    zero4 = np.zeros(4)
    zero4_list = zero4.tolist()
    free_none = (False, False, False)
    tick = max(1, n // 100)
    for k in range(n):
        now = k * dt_ns
        qm, qdm, fu, _, _, _, applied, _, _ = cycle(now, command, stamp)
        t = (k + 1) * dt
        f_ve = ve_fn(t, qm, qdm) if ve_fn is not None else None
        on_wrench(now, fu, now)
        a = on_joint_state(now, qm, qdm, now)
        if has_ve:
            a = on_ve(now, f_ve, now)
        steps = a.steps
        if len(steps) != 1 or a.reset:
            raise RuntimeError(f"sample {now} ns did not assemble into one step: {a}")
        s_stamp, s_dt, s_q, s_qd, s_fu, s_fve, _ = steps[0]
        if fast_ctl:
            act, u, _, _, free, mm, _ = step(s_dt, s_q, s_qd, s_fu, s_fve)
            c_act(act)  # a fresh list every step
            c_u(u)
            c_free(free)
            c_mm.append(mm)
        elif step is not None:
            out = step(s_dt, s_q, s_qd, s_fu, s_fve)
            act = out.actuator
            c_act(act.tolist() if isinstance(act, np.ndarray) else list(act))
            c_u(out.u.tolist())
            c_free(out.free)
            c_mm.append(out.motor_mode)
        else:
            act = zero4
            c_act(zero4_list)
            c_u(zero3)
            c_free(free_none)
            c_mm.append(False)
        refused = admit(s_stamp, now)  # the sample just published
        if refused:
            raise RuntimeError(f"the command-stamp gate refused the command of {now} ns: {refused}")
        command, stamp = act, s_stamp
        rows_t.append(t)
        c_q(q_list())
        c_qd(qd_list())
        c_qm(qm)
        c_qdm(qdm)
        c_fu(fu)
        c_fve(f_ve if f_ve is not None else zero3)
        c_fh(hand_list())
        c_app(applied)
        if k % energy_every == 0 or k == n - 1:
            e = plant.energy()
            en_t.append(t)
            en.extend(
                (
                    e.kinetic_J,
                    e.work_motor_J,
                    e.work_brakes_J,
                    e.work_friction_J,
                    e.work_gravity_J,
                    e.work_hand_J,
                    e.work_end_stops_J,
                    e.work_numerical_J,
                    e.work_balance_J,
                    e.balance_potential_J + e.stop_potential_J,
                )
            )
        if progress is not None and k % tick == 0:
            progress(k / n)
    if progress is not None:
        progress(1.0)

    def arr(name: str, width: int = 3, dtype: Any = float) -> Any:
        """The flat column ``name`` as an (n, width) array."""
        return np.array(cols[name], dtype=dtype).reshape(n, width)

    return trace_from_rows(
        np.array(rows_t, dtype=float),
        {
            name: arr(name, 4 if name in ("actuator", "applied") else 3)
            for name in cols
            if name != "free"
        },
        arr("free", 3, bool),
        np.array(c_mm, dtype=bool),
        np.array(en_t, dtype=float),
        np.array(en, dtype=float).reshape(len(en_t), len(Trace.ENERGY_COLUMNS)),
        has_ve,
        core,
    )


def run_objects(
    sim: SimParams,
    duration_s: float,
    seed: int,
    driver: DriverParams | None,
    operator_enabled: bool,
) -> tuple[SimBackend, DriverCore, int]:
    """The fresh SimBackend and DriverCore of a run and its number of periods (ValueError below
    2 periods): both engines start from these."""
    dp = driver if driver is not None else DriverParams()
    n = round(duration_s / dp.dt_s)
    if n < 2:
        raise ValueError(f"duration_s must cover at least 2 periods, got {duration_s}")
    backend = SimBackend(sim, seed, operator_enabled=operator_enabled)
    return backend, DriverCore(backend, dp), n


def trace_from_rows(
    t: FloatArray,
    cols: dict[str, FloatArray],
    free: NDArray[np.bool_],
    motor_mode: NDArray[np.bool_],
    energy_t: FloatArray,
    energy: FloatArray,
    has_ve: bool,
    core: DriverCore,
) -> Trace:
    """The :class:`Trace` of a run from its recorded columns ((n, k) arrays by Trace field name:
    q, qd, q_meas, qd_meas, f_u, f_ve, f_hand, u, actuator, applied), the kinematics of the
    measured state computed over all rows at once, and the driver core's counters and guard."""
    q_meas, qd_meas, f_u = cols["q_meas"], cols["qd_meas"], cols["f_u"]
    th, ph, r = q_meas.T
    cs = trig(th, ph)  # once for the three products below
    return Trace(
        t=np.ascontiguousarray(t),
        q=np.ascontiguousarray(cols["q"]),
        qd=np.ascontiguousarray(cols["qd"]),
        q_meas=np.ascontiguousarray(q_meas),
        qd_meas=np.ascontiguousarray(qd_meas),
        f_u=np.ascontiguousarray(f_u),
        f_u_base=np.column_stack(attitude_times(th, ph, f_u[:, 0], f_u[:, 1], f_u[:, 2], cs=cs)),
        f_ve=np.ascontiguousarray(cols["f_ve"]),
        p=np.column_stack(grip_position(th, ph, r, cs=cs)),
        pd=np.column_stack(
            jacobian_times(th, ph, r, qd_meas[:, 0], qd_meas[:, 1], qd_meas[:, 2], cs=cs)
        ),
        f_hand=np.ascontiguousarray(cols["f_hand"]),
        u=np.ascontiguousarray(cols["u"]),
        actuator=np.ascontiguousarray(cols["actuator"]),
        applied=np.ascontiguousarray(cols["applied"]),
        free=np.ascontiguousarray(free),
        motor_mode=np.ascontiguousarray(motor_mode),
        energy_t=np.ascontiguousarray(energy_t),
        energy=np.ascontiguousarray(energy),
        has_ve=has_ve,
        counters=dict(core.counters),
        guard=replace(core.guard.state),
    )
