"""The BAM driver's ROS-free core over a backend: command watchdog, validation, velocity
estimation, F/T tare and fault latching (no rclpy import; the ROS driver node wraps this). The
backend interface is :mod:`bam_driver.backends`, the settings :mod:`bam_driver.driver_params`,
the velocity estimator :class:`bam_driver.velocity.VelocityEstimator`.

One :meth:`DriverCore.cycle` per control period (``DriverParams.rate_hz``, 1 kHz)::

    command --(fresh? valid? no latched fault?)--> backend.apply(cmd or SAFE)
    backend.advance(1 / rate_hz)          # simulation: physics; real hardware: no-op
    raw = backend.read()                  # encoders, F/T, currents
    velocity = VelocityEstimator(raw.position)
    force, torque = raw − tare bias
    -> SensorFrame

Conventions (docs/ARCHITECTURE.md): joints (yaw rad, pitch rad, linear m); actuators
(brake_yaw, brake_pitch, brake_linear ≥ 0 N·m, motor_linear N·m signed) at the shafts; the F/T
force f_u (N) is the hand's force on the grip in ``bam_ft_sensor``.

Safe command. ``SAFE = (safe_brake_torque_nm..., 0)``: motor off, brakes at
``safe_brake_torque_nm``, default **0 N·m**. With every actuator off the BAM is a free *passive*
mechanism: it cannot inject energy, and the user can always move (or let go of) the grip. A
brake "hold" would instead lock the arm around a hand that may be caught or the user's arm at a
stretch, and on a watchdog trip the controller's intent is unknown, so freezing the user is not
obviously safer. The residual risk of 0 N·m: at a steep pitch (m g sin φ > F_c, φ ≳ 27° with the
Table I friction) the carriage can slide down the linear axis into its end stop; set a small
linear hold (e.g. 0.05 N·m ≈ 6 N) in ``config/driver.yaml`` if the setup needs it.

Command freshness. ``age = now_ns − command_stamp_ns`` (the stamp is the command's receive time
or header stamp; ``None`` means "received now"). The command is used while
``−timeout ≤ age ≤ timeout``; otherwise (and when no command was ever given) the safe command is
applied in that very cycle, ``stale`` counts it and ``watchdog_trips`` counts fresh→stale edges.

Command-stamp gate (:meth:`DriverCore.admit_command`, when a command arrives): a command answers
a published sample, so one stamped more than ``command_stamp_tolerance_s`` after the newest
published sample is forged ("from the future") and one stamped more than ``command_timeout_s``
before it is stale on arrival; both are refused and counted in ``command_counts``.

Validation (never raises): shape (4,), all finite, brakes in [0, brake_max_torque_nm], |motor| ≤
motor_torque_limit_nm. A bad command is counted in ``rejected`` and replaced by the safe command.

Faults (latched until :meth:`DriverCore.reset_faults`): any exception from the backend, or a
non-finite / wrongly shaped sample from ``read()``. While latched every cycle applies the safe
command (best effort), returns the last good measurement with ``safe=True`` and ``fault`` set.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_driver.backends import Backend
from bam_driver.driver_laws import (
    ADMIT_FUTURE,
    ADMIT_PAST,
    command_admission,
    command_fresh,
    command_in_limits,
)
from bam_driver.driver_params import DriverParams
from bam_driver.passivity_guard import PassivityGuard
from bam_driver.velocity import VelocityEstimator

__all__ = [
    "DriverCore",
    "SensorFrame",
    "TareResult",
]

FloatArray = NDArray[np.float64]
CycleLists = tuple[
    list[float], list[float], list[float], list[float], list[float], bool, list[float], bool, str
]
"""What :meth:`DriverCore.cycle_lists` returns (the SensorFrame fields after the stamp)."""


# --------------------------------------------------------------------------- core
def _floats(x: Any, n: int) -> list[float]:
    """``x`` (ndarray or sequence) as n plain floats; ValueError on a wrong length/type."""
    if type(x) is list and len(x) == n:
        return x  # the backends' lists, as they are (finiteness checked by the caller)
    v = x.tolist() if isinstance(x, np.ndarray) else list(x)
    if len(v) != n:
        raise ValueError(f"backend sample has {len(v)} values where {n} are expected")
    return [float(a) for a in v]


@dataclass(slots=True)
class SensorFrame:
    """One cycle's output.

    stamp_ns: the cycle time; position (rad, rad, m) encoder; velocity (rad/s, rad/s, m/s)
    estimated; force f_u (N, ``bam_ft_sensor``) and torque (N·m) minus the tare bias; currents
    (4,) A; applied_command (4,) N·m what went to the backend; safe: True when that was the safe
    command (stale/missing/rejected command or a latched fault); fault: the latched fault's text
    (empty when none). Not frozen only because a frozen dataclass costs ~4 µs more to build at
    1 kHz; treat it as read-only."""

    stamp_ns: int
    position: FloatArray
    velocity: FloatArray
    force: FloatArray
    torque: FloatArray
    currents: FloatArray
    ft_saturated: bool
    applied_command: FloatArray
    safe: bool
    fault: str = ""


@dataclass(frozen=True, slots=True)
class TareResult:
    """Outcome of a tare request: ``status`` "collecting", "success" or "refused"; the bias
    (force N, torque N·m, sensor frame) on success; ``message`` says why it was refused."""

    status: Literal["collecting", "success", "refused"]
    bias_force: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias_torque: FloatArray = field(default_factory=lambda: np.zeros(3))
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status == "success"


_COUNTERS = (
    "cycles",
    "stale",
    "watchdog_trips",
    "rejected",
    "faults",
    "ft_saturated",
    "tare_success",
    "tare_refused",
    "guard_clamped",
)


class DriverCore:
    """Watchdog, command validation, velocity estimation, tare and fault latching over a
    :class:`Backend` (module docstring). Never raises from :meth:`cycle`."""

    def __init__(self, backend: Backend, params: DriverParams | None = None) -> None:
        self.backend = backend
        self.params = p = params if params is not None else DriverParams()
        self._dt = p.dt_s
        self._timeout_ns = round(p.command_timeout_s * 1e9)
        self._safe = p.safe_command
        self._safe_list = self._safe.tolist()
        self._vel = VelocityEstimator(p.velocity_window, self._dt)
        self._bias_f = np.zeros(3)
        self._bias_t = np.zeros(3)
        self._bias_f_l = [0.0, 0.0, 0.0]
        self._bias_t_l = [0.0, 0.0, 0.0]
        self._tared = False  # a bias was measured (else it is zero)
        self.counters: dict[str, int] = dict.fromkeys(_COUNTERS, 0)
        self._fault = ""
        self._was_fresh = False
        self._tare: TareResult | None = None
        self._tare_n = 0
        self._tare_sum_f = np.zeros(3)
        self._tare_sum_t = np.zeros(3)
        self._last: tuple[list[float], list[float], list[float], list[float], bool] | None = None
        self._last_speed_ok = True
        self._mlim = p.motor_torque_limit_nm
        self._blim = p.brake_max_torque_nm
        self._vmax = p.tare_max_speed
        self.guard = PassivityGuard(p.guard)
        self._g_rdot = 0.0
        self._g_phi = 0.0
        self._g_push = 0.0  # the user's force along r for the guard's static assist (N)
        self._ft_tared = bool(getattr(backend, "ft_tared", False))
        self._tol_ns = round(p.command_stamp_tolerance_s * 1e9)
        self.command_counts: dict[str, int] = dict.fromkeys(
            ("commands", "late_commands", "commands_future", "commands_past"), 0
        )
        """The command-stamp gate's counts: admitted (of which answering an older sample than
        the newest) and refused as from the future / as too old."""

    # ------------------------------------------------------------------ status
    @property
    def fault(self) -> str:
        """The latched fault ("" when none)."""
        return self._fault

    @property
    def velocity_estimator(self) -> VelocityEstimator:
        """The least-squares velocity estimator of the cycle."""
        return self._vel

    @property
    def tare_result(self) -> TareResult | None:
        """None before any request; then collecting / success / refused."""
        return self._tare

    @property
    def bias(self) -> tuple[FloatArray, FloatArray]:
        """Present tare bias (force N, torque N·m), sensor frame."""
        return self._bias_f.copy(), self._bias_t.copy()

    def start_backend(self) -> tuple[bool, str]:
        """Run the backend's start-up configuration before the first cycle, if it has one
        (``start()``; CanBackend: the drive over SDO, the ATI calibration): (failed, what to
        log; "" when there is none). A failure never raises: the backend keeps it latched (only
        safe frames are sent) until :meth:`reset_faults` runs the start-up again."""
        start = getattr(self.backend, "start", None)
        if not callable(start):
            return False, ""
        try:
            info = start()
        except Exception as exc:  # CanStartupError: latched in the backend, safe frames
            return True, (
                f"device start-up failed: {exc}; only safe frames are sent (fix the device, "
                "then ~/reset runs the start-up again; a wrong config/can_map.yaml needs a restart)"
            )
        return False, f"device start-up done: {info}"

    def reset_faults(self) -> None:
        """Clear a latched fault (and the velocity history, which may hold the bad data), and the
        backend's own latched faults where it keeps any (``reset_faults()``, e.g. CanBackend)."""
        backend_reset = getattr(self.backend, "reset_faults", None)
        if callable(backend_reset):
            backend_reset()
        self._fault = ""
        self._vel.reset()

    def request_tare(self) -> None:
        """Start averaging ``tare_samples`` F/T samples; refused at once while moving or faulted."""
        if self._fault:
            self._refuse_tare(f"fault latched: {self._fault}")
            return
        if not self._last_speed_ok:
            self._refuse_tare("device is moving")
            return
        self._tare = TareResult("collecting")
        self._tare_n = 0
        self._tare_sum_f = np.zeros(3)
        self._tare_sum_t = np.zeros(3)

    def admit_command(self, stamp_ns: int, newest_ns: int) -> str:
        """The command-stamp gate (module docstring) for a command stamped ``stamp_ns`` arriving
        while ``newest_ns`` is the stamp of the newest sample published (-1: none yet): "" if it
        may be used, else why it is refused (counted, never raises)."""
        newest = newest_ns
        cnt = self.command_counts
        verdict = command_admission(self._tol_ns, self._timeout_ns, stamp_ns, newest)
        if verdict == ADMIT_FUTURE:
            cnt["commands_future"] += 1
            return (
                f"command stamped {(stamp_ns - newest) * 1e-9:.3f} s after the newest sample "
                "(from the future)"
            )
        if verdict == ADMIT_PAST:
            cnt["commands_past"] += 1
            return (
                f"command stamped {(newest - stamp_ns) * 1e-9:.3f} s before the newest sample "
                "(older than command_timeout_s)"
            )
        cnt["commands"] += 1
        if stamp_ns < newest:
            cnt["late_commands"] += 1
        return ""

    def _refuse_tare(self, why: str) -> None:
        self._tare = TareResult("refused", message=why)
        self.counters["tare_refused"] += 1

    # ------------------------------------------------------------------ cycle
    def _valid(self, command: Any) -> list[float] | None:
        try:
            if type(command) is list:
                c = command  # only read here
            else:
                c = command.tolist() if isinstance(command, np.ndarray) else list(command)
            if len(c) != 4:
                return None
            b0, b1, b2, m = c
            b0, b1, b2, m = float(b0), float(b1), float(b2), float(m)
        except (TypeError, ValueError):
            return None
        if not command_in_limits(self._blim, self._mlim, b0, b1, b2, m):
            return None  # also catches NaN
        return [b0, b1, b2, m]

    def cycle(
        self, now_ns: int, command: ArrayLike | None, command_stamp_ns: int | None = None
    ) -> SensorFrame:
        """One control period: pick the command (fresh and valid, else safe), apply it, advance
        the backend by 1/rate_hz, read, estimate velocity, subtract the tare bias."""
        pos, vel, force, torque, cur, sat, applied, safe, fault = self.cycle_lists(
            now_ns, command, command_stamp_ns
        )
        return SensorFrame(
            now_ns,
            np.array(pos),
            np.array(vel),
            np.array(force),
            np.array(torque),
            np.array(cur),
            sat,
            np.array(applied),
            safe,
            fault,
        )

    def cycle_lists(self, now_ns: int, command: Any, command_stamp_ns: int | None) -> CycleLists:
        """:meth:`cycle` with plain lists instead of arrays, the fast path of the driver node and
        the batch loop (no arrays built per cycle just to be read back): the
        :class:`SensorFrame` fields after ``stamp_ns`` as the tuple (position, velocity, force,
        torque, currents, ft_saturated, applied, safe, fault), every vector a list of floats;
        ``SensorFrame(now_ns, *lists)`` is the frame with lists. Treat the lists as read-only
        (the backend's and this core's own)."""
        cnt = self.counters
        cnt["cycles"] += 1
        safe = True
        cmd = self._safe_list
        if command is None:
            fresh = False
        else:
            stamp = now_ns if command_stamp_ns is None else command_stamp_ns
            fresh = command_fresh(self._timeout_ns, now_ns, stamp)
        if not fresh:
            cnt["stale"] += 1
            if self._was_fresh:
                cnt["watchdog_trips"] += 1
        self._was_fresh = fresh
        if fresh:
            valid = self._valid(command)
            if valid is None:
                cnt["rejected"] += 1
            elif not self._fault:
                cmd = valid
                safe = False
        # The guard sees every cycle (its energy tank accounts the safe command's 0 N·m too).
        guard = self.guard
        gst = guard.state
        before = gst.clamped
        motor = guard.filter(self._dt, cmd[3], self._g_rdot, self._g_phi, self._g_push)
        if gst.clamped != before:
            cnt["guard_clamped"] += 1
        if motor != cmd[3]:  # clamped (or a rounding error put back on the envelope's edge)
            cmd = [cmd[0], cmd[1], cmd[2], motor]
        applied = cmd[:]  # the backend's own list: it may keep it
        backend = self.backend
        try:
            backend.apply(applied)
            backend.advance(self._dt)
            raw = backend.read()
            pos, force, torque, cur = raw.position, raw.force, raw.torque, raw.currents
            if not (  # the backends' lists, as they are; anything else through _floats
                type(pos) is list
                and type(force) is list
                and type(torque) is list
                and type(cur) is list
                and len(pos) == len(force) == len(torque) == 3
                and len(cur) == 4
            ):
                pos = _floats(pos, 3)
                force = _floats(force, 3)
                torque = _floats(torque, 3)
                cur = _floats(cur, 4)
            # start 0.0: a float sum for mypyc too (type(x) is list narrows to list[Any])
            total = sum(pos, 0.0) + sum(force, 0.0) + sum(torque, 0.0) + sum(cur, 0.0)
            if total - total != 0.0:
                raise ValueError("backend sample is not finite")
        except Exception as exc:  # any backend failure latches a fault
            return self._faulted(exc, applied, safe)

        v0, v1, v2 = self._vel.update3(pos[0], pos[1], pos[2])
        vel = [v0, v1, v2]
        self._g_rdot = v2
        self._g_phi = pos[1]
        vmax = self._vmax
        speed_ok = abs(v0) <= vmax[0] and abs(v1) <= vmax[1] and abs(v2) <= vmax[2]
        self._last_speed_ok = speed_ok
        sat = bool(raw.ft_saturated)
        if sat:
            cnt["ft_saturated"] += 1
        if self._tare is not None and self._tare.status == "collecting":
            self._collect_tare(force, torque, speed_ok, sat)
        if self._tared:
            bf, bt = self._bias_f_l, self._bias_t_l
            ft = [force[0] - bf[0], force[1] - bf[1], force[2] - bf[2]]
            tt = [torque[0] - bt[0], torque[1] - bt[1], torque[2] - bt[2]]
        else:  # no bias yet: x − 0.0 is x, bit for bit (−0.0 and NaN too)
            ft, tt = force, torque
        # The guard lends the static assist only to a push it measures itself on a tared,
        # unsaturated sensor: an untared bias would read as a push.
        self._g_push = ft[0] if (self._tared or self._ft_tared) and not sat else 0.0
        self._last = (pos, ft, tt, cur, sat)
        return pos, vel, ft, tt, cur, sat, applied, safe or bool(self._fault), self._fault

    def _faulted(self, exc: Exception, applied: list[float], safe: bool) -> CycleLists:
        if not self._fault:
            self.counters["faults"] += 1
            self._fault = f"{type(exc).__name__}: {exc}"
            if self._tare is not None and self._tare.status == "collecting":
                self._refuse_tare(f"fault: {self._fault}")
        if not safe:
            # best effort: the fault must not leave a live command on the device
            with contextlib.suppress(Exception):
                self.backend.apply(self._safe_list[:])
            applied = self._safe_list[:]
        z3 = [0.0, 0.0, 0.0]
        last = self._last
        if last is None:
            return z3, z3[:], z3[:], z3[:], [0.0] * 4, False, applied, True, self._fault
        pos, force, torque, cur, sat = last
        return pos[:], z3, force[:], torque[:], cur[:], sat, applied, True, self._fault

    def _collect_tare(
        self, force: list[float], torque: list[float], speed_ok: bool, saturated: bool
    ) -> None:
        if not speed_ok:
            self._refuse_tare("device moved during tare")
            return
        if saturated:
            self._refuse_tare("F/T saturated during tare")
            return
        self._tare_sum_f += np.array(force)
        self._tare_sum_t += np.array(torque)
        self._tare_n += 1
        if self._tare_n >= self.params.tare_samples:
            self._bias_f = self._tare_sum_f / self._tare_n
            self._bias_t = self._tare_sum_t / self._tare_n
            self._bias_f_l = self._bias_f.tolist()
            self._bias_t_l = self._bias_t.tolist()
            self._tared = True
            self._tare = TareResult("success", self._bias_f.copy(), self._bias_t.copy())
            self.counters["tare_success"] += 1

    def close(self) -> None:
        """Apply the safe command and close the backend (errors are swallowed)."""
        with contextlib.suppress(Exception):
            self.backend.apply(self._safe_list[:])
        with contextlib.suppress(Exception):
            self.backend.close()
