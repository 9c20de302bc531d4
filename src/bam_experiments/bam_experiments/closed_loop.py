"""Closed-loop batch simulation: plant + operator + VE + controller in lockstep at 1 kHz (no ROS).

Every control period (dt = 1 / DriverParams.rate_hz) of :func:`run_closed_loop`::

    frame = core.cycle(now, command, stamp)          # DriverCore over SimBackend: apply the last
                                                     # command, step physics, read, estimate q̇
    f_ve  = ve.force(t, frame.position, frame.velocity)    # or None (no VE: free motion)
    out   = controller.step(dt, frame.position, frame.velocity, frame.force, f_ve)
    command = out.actuator                           # applied in the next cycle

The batch run therefore uses exactly the sensor pipeline of the ROS driver (DriverCore: quantized
encoders → least-squares velocity, tared F/T, command watchdog/validation). ``controller=None``
means "nothing commanded": the actuators stay off (the passive device of the Table I trial).

Speed: the VE is evaluated through its float form ``VirtualEnvironment.force_xyz`` (the law the
VE node renders), the controller and the driver core through their list fast paths.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.kinematics import attitude_times, grip_position, jacobian_times
from bam_driver.driver_core import DriverCore, DriverParams, SensorFrame
from bam_sim.backend import SimBackend
from bam_sim.params import SimParams

__all__ = ["Trace", "run_closed_loop"]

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
    deterministic. ``progress(fraction)`` is called about 100 times."""
    dp = driver if driver is not None else DriverParams()
    dt = dp.dt_s
    n = round(duration_s / dt)
    if n < 2:
        raise ValueError(f"duration_s must cover at least 2 periods, got {duration_s}")
    backend = SimBackend(sim, seed, operator_enabled=operator_enabled)
    core = DriverCore(backend, dp)
    plant = backend.plant
    ve_fn = ve.force_xyz if ve is not None else None
    has_ve = ve_fn is not None
    # InteractionController and DriverCore over a SimBackend: their list fast paths (the same
    # values as step() / cycle(), without building and unpacking arrays every period)
    from bam_control.interaction_controller import InteractionController

    fast_ctl = type(controller) is InteractionController
    step = (
        (controller.step_lists if fast_ctl else controller.step) if controller is not None else None
    )
    cycle = core._cycle_lists
    dt_ns = round(dt * 1e9)

    rows_t: list[float] = []
    cols: dict[str, list[Any]] = {
        k: []
        for k in (
            "q",
            "qd",
            "q_meas",
            "qd_meas",
            "f_u",
            "f_u_base",
            "f_ve",
            "p",
            "pd",
            "f_hand",
            "u",
            "actuator",
            "applied",
            "free",
            "motor_mode",
        )
    }
    (
        c_q,
        c_qd,
        c_qm,
        c_qdm,
        c_fu,
        c_fub,
        c_fve,
        c_p,
        c_pd,
        c_fh,
        c_u,
        c_act,
        c_app,
        c_free,
        c_mm,
    ) = cols.values()
    en_t: list[float] = []
    en: list[list[float]] = []
    command: FloatArray | None = np.zeros(4)
    stamp = 0
    zero3 = (0.0, 0.0, 0.0)
    zero4 = np.zeros(4)
    free_none = (False, False, False)
    tick = max(1, n // 100)
    for k in range(n):
        now = k * dt_ns
        r = cycle(now, command, stamp)
        if type(r) is SensorFrame:  # latched fault: the frame itself
            qm = r.position.tolist()
            qdm = r.velocity.tolist()
            fu = r.force.tolist()
            applied = r.applied_command
        else:
            qm, qdm, fu, _, _, _, applied, _, _ = r
        t = (k + 1) * dt
        f_ve = ve_fn(t, qm, qdm) if ve_fn is not None else None
        if fast_ctl:
            act, u, _, _, free, mm, _ = step(dt, qm, qdm, fu, f_ve)
            command = act
            c_u.append(u)
            c_free.append(free)
            c_mm.append(mm)
        elif step is not None:
            out = step(dt, qm, qdm, fu, f_ve)
            command = out.actuator
            c_u.append(out.u.tolist())
            c_free.append(out.free)
            c_mm.append(out.motor_mode)
        else:
            command = zero4
            c_u.append(zero3)
            c_free.append(free_none)
            c_mm.append(False)
        stamp = now
        th, ph, r = qm
        rows_t.append(t)
        c_q.append(plant._q)  # a fresh list per substep, never mutated
        c_qd.append(plant._v)
        c_qm.append(qm)
        c_qdm.append(qdm)
        c_fu.append(fu)
        c_fub.append(attitude_times(th, ph, fu[0], fu[1], fu[2]))
        c_fve.append(f_ve if f_ve is not None else zero3)
        c_p.append(grip_position(th, ph, r))
        c_pd.append(jacobian_times(th, ph, r, qdm[0], qdm[1], qdm[2]))
        c_fh.append(backend._last_hand_list())
        c_act.append(command.tolist() if isinstance(command, np.ndarray) else list(command))
        c_app.append(applied.tolist() if type(applied) is np.ndarray else applied)
        if k % energy_every == 0 or k == n - 1:
            e = plant.energy()
            en_t.append(t)
            en.append(
                [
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
                ]
            )
        if progress is not None and k % tick == 0:
            progress(k / n)
    if progress is not None:
        progress(1.0)

    def arr(x: list[Any], dtype: Any = float) -> Any:
        return np.array(x, dtype=dtype)

    return Trace(
        t=arr(rows_t),
        q=arr(c_q),
        qd=arr(c_qd),
        q_meas=arr(c_qm),
        qd_meas=arr(c_qdm),
        f_u=arr(c_fu),
        f_u_base=arr(c_fub),
        f_ve=arr(c_fve),
        p=arr(c_p),
        pd=arr(c_pd),
        f_hand=arr(c_fh),
        u=arr(c_u),
        actuator=arr(c_act),
        applied=arr(c_app),
        free=arr(c_free, bool),
        motor_mode=arr(c_mm, bool),
        energy_t=arr(en_t),
        energy=arr(en),
        has_ve=has_ve,
        counters=dict(core.counters),
    )
