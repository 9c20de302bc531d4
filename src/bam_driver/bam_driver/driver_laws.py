"""The driver core's per-cycle decisions as laws on plain numbers, and its state for the batch
engine's kernel (no ROS import).

:class:`bam_driver.driver_core.DriverCore` decides with these functions (the module docstring
there has the rules): the command's freshness (:func:`command_fresh`), its limits
(:func:`command_in_limits`) and the command-stamp gate (:func:`command_admission`). The batch
kernel (:mod:`bam_experiments.closed_loop_kernel`) calls the same laws, with the guard's
(:mod:`bam_driver.guard_laws`) and the estimator's (:func:`bam_driver.velocity.
ls_velocity_update`), on the numbers :func:`driver_kernel_params` and :func:`driver_kernel_state`
take from a DriverCore; :func:`driver_load_kernel_state` writes them back.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from bam_control.kernel import law
from bam_driver.guard_laws import guard_kernel_state, guard_load_kernel_state
from bam_driver.velocity import VelocityEstimator

if TYPE_CHECKING:
    from bam_driver.driver_core import DriverCore

__all__ = [
    "ADMIT_FUTURE",
    "ADMIT_OK",
    "ADMIT_PAST",
    "DriverKernelUnsupported",
    "command_admission",
    "command_fresh",
    "command_in_limits",
    "driver_kernel_params",
    "driver_kernel_state",
    "driver_load_kernel_state",
]

ADMIT_OK, ADMIT_FUTURE, ADMIT_PAST = 0, 1, 2
"""What :func:`command_admission` says of a command's stamp."""


@law
def command_fresh(timeout_ns: int, now_ns: int, stamp_ns: int) -> bool:
    """The command stamped ``stamp_ns`` is fresh at ``now_ns``: −timeout ≤ age ≤ timeout (ns)."""
    age = now_ns - stamp_ns
    return -timeout_ns <= age <= timeout_ns


@law
def command_in_limits(
    brake_max_nm: float, motor_limit_nm: float, b0: float, b1: float, b2: float, m: float
) -> bool:
    """Brakes in [0, brake_max] and |motor| ≤ motor_limit (N·m); False on NaN."""
    if not (0.0 <= b0 <= brake_max_nm and 0.0 <= b1 <= brake_max_nm and 0.0 <= b2 <= brake_max_nm):
        return False
    return -motor_limit_nm <= m <= motor_limit_nm


@law
def command_admission(tolerance_ns: int, timeout_ns: int, stamp_ns: int, newest_ns: int) -> int:
    """The command-stamp gate: :data:`ADMIT_FUTURE` when stamped more than the tolerance after
    the newest published sample, :data:`ADMIT_PAST` when more than the command timeout before
    it, else :data:`ADMIT_OK` (ns)."""
    if stamp_ns > newest_ns + tolerance_ns:
        return ADMIT_FUTURE
    if stamp_ns < newest_ns - timeout_ns:
        return ADMIT_PAST
    return ADMIT_OK


# --------------------------------------------------------------------------- batch kernel
class DriverKernelUnsupported(ValueError):  # noqa: N818 (the batch engine's name)
    """A DriverCore state the batch kernel does not step: a latched fault, a tare (done or
    collecting), a velocity estimator of another kind."""


def driver_kernel_params(core: DriverCore) -> tuple[Any, ...]:
    """The constants of ``core``'s cycle for the batch kernel: (command timeout ns, stamp
    tolerance ns, brake max N·m, motor limit N·m, safe command (4, N·m), dt s, F/T tared by
    the backend, velocity window, tare speed limits (3), the guard's
    :func:`~bam_driver.passivity_guard.guard_kernel_params`). Raises
    :class:`DriverKernelUnsupported` outside the batch conditions."""
    if core._fault:
        raise DriverKernelUnsupported(f"fault latched: {core._fault}")
    if core._tared or core._tare is not None:
        raise DriverKernelUnsupported("the batch kernel runs without a tare")
    vel = core._vel
    if type(vel) is not VelocityEstimator or vel.n != 3:
        raise DriverKernelUnsupported("the batch kernel steps the 3-joint least-squares estimator")
    s0, s1, s2, s3 = (float(x) for x in core._safe_list)
    v0, v1, v2 = (float(x) for x in core._vmax)
    return (
        core._timeout_ns,
        core._tol_ns,
        float(core._blim),
        float(core._mlim),
        (s0, s1, s2, s3),
        float(core._dt),
        core._ft_tared,
        vel.window,
        (v0, v1, v2),
        core.guard.law_params,
    )


def driver_kernel_state(core: DriverCore) -> tuple[Any, ...]:
    """The per-cycle state of ``core``: (was fresh, guard ṙ m/s, guard φ rad, guard push N, last
    speed ok, estimator row, estimator count, guard
    :func:`~bam_driver.passivity_guard.guard_kernel_state`, counters (cycles, stale,
    watchdog_trips, rejected, ft_saturated, guard_clamped), gate counts (commands,
    late_commands)). The estimator's ring and weights are arrays outside it
    (``core.velocity_estimator.buf``, ``.weights``), stepped in place."""
    c = core.counters
    g = core.command_counts
    vel = core._vel
    return (
        core._was_fresh,
        float(core._g_rdot),
        float(core._g_phi),
        float(core._g_push),
        core._last_speed_ok,
        vel.i,
        vel.count,
        guard_kernel_state(core.guard.state),
        (
            c["cycles"],
            c["stale"],
            c["watchdog_trips"],
            c["rejected"],
            c["ft_saturated"],
            c["guard_clamped"],
        ),
        (g["commands"], g["late_commands"]),
    )


def driver_load_kernel_state(
    core: DriverCore,
    state: tuple[Any, ...],
    last: tuple[list[float], list[float], list[float], list[float], bool] | None,
) -> None:
    """Write a stepped :func:`driver_kernel_state` back into ``core``, with ``last`` its last
    good measurement (position, force, torque, currents, saturated) as :meth:`cycle` keeps it."""
    was_fresh, g_rdot, g_phi, g_push, speed_ok, vel_i, vel_count, guard, counts, gate = state
    core._was_fresh = bool(was_fresh)
    core._g_rdot = float(g_rdot)
    core._g_phi = float(g_phi)
    core._g_push = float(g_push)
    core._last_speed_ok = bool(speed_ok)
    core._vel.i = int(vel_i)
    core._vel.count = int(vel_count)
    core._vel.load_ring()
    guard_load_kernel_state(core.guard.state, guard)
    c = core.counters
    for name, value in zip(
        ("cycles", "stale", "watchdog_trips", "rejected", "ft_saturated", "guard_clamped"),
        counts,
        strict=True,
    ):
        c[name] = int(value)
    core.command_counts["commands"] = int(gate[0])
    core.command_counts["late_commands"] = int(gate[1])
    if last is not None:
        core._last = last
