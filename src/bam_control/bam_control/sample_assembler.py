"""Which sample the interaction controller steps, and with what (no ROS import).

The driver publishes the wrench and the joint state of one cycle with the same stamp S; a VE
node answers the joint state with f_ve stamped S. :class:`SampleAssembler` gets these inputs one
by one (the controller node from its subscriptions, the batch loop
:func:`bam_experiments.closed_loop.run_closed_loop` in the driver's publish order) and says what
to step:

- **Same-sample assembly** (mode ``same_sample``): sample S is stepped as soon as its set is
  complete (joint state + wrench, + f_ve while a VE publishes: :attr:`SampleAssembler.ve_expected`),
  or, if it is not, when the next joint-state sample arrives ("use what is there": the newest
  wrench, and f_ve only if it is at most ``ve_timeout_s`` older than S, else None = free
  motion). A wrench more than ``sensor_timeout_s`` away from S gives no step (``no_wrench``).
  Each stamp is stepped at most once. Reproducible: what is stepped depends only on the
  stamps, never on arrival times, so a lockstep run gives the same steps every time.
- **Re-sent sample**: the joint state of the last stepped stamp again (the lockstep driver sends
  sample 0 again until its answer is in, e.g. while it refused a first answer from a commander
  whose name discovery had not delivered yet) is not stepped again but asks for the answer
  again (:attr:`Assembly.repeat`, ``duplicates``): without that, the driver would wait for an
  answer that never comes (seen once in CI: a lockstep run held at sample 0 for its 60 s
  start-up timeout).
- **Newest-VE assembly** (mode ``newest_ve``, the real-time policy): sample S is stepped as soon
  as its joint state and wrench are in, with the newest f_ve there is, if it is at most
  ``ve_timeout_s`` older than S (else None = free motion). In real time the same-sample wait
  puts three serial transport hops (driver → VE → controller → driver) into every cycle; here
  the VE answers in parallel and its force is used one sample later (1 ms at 1 kHz), far inside
  what haptic rendering tolerates, its age bounded by ``ve_timeout_s``. Which f_ve a step gets
  then depends on arrival times: not for lockstep runs.
- **Policy** (:func:`assembly_mode`): the controller parameter ``assembly`` names a mode, or is
  ``auto``: ``same_sample`` on simulated time (lockstep), ``newest_ve`` in real time.
- **VE-force age** (:attr:`SampleAssembler.ve_age`): S minus the stamp of the f_ve a step used,
  kept for the status (p50/p99, µs); 0 for a same-sample set.
- **Stamp checks**: an input stamped more than
  :data:`~bam_msgs_py.names.FUTURE_STAMP_TOLERANCE_NS` after the node clock's now is from the
  future (``rejected_stamp_future``); one older than the newest joint sample by more than
  ``sensor_timeout_s``, and a joint state older than the newest one (reordered, replayed), is
  ``rejected_stamp_past``. A rejected joint state never displaces the pending one.
- **Gap reset**: a joint sample more than ``sensor_timeout_s`` (sample time, not wall time, so a
  lockstep run stays reproducible through machine stalls) after the last stepped one asks for
  the integrators to be reset first (``gap_resets``).
- **dt**: the stamp difference to the last stepped sample, at most :data:`DT_MAX_S`; the first
  step gets ``first_dt_s``.

:class:`SensorWatchdog` is the controller's stale-sensor check on a steady clock.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from bam_control.kernel import law
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import FUTURE_STAMP_TOLERANCE_NS

__all__ = [
    "ASSEMBLY_MODES",
    "ASSEMBLY_POLICIES",
    "DT_FIRST_S",
    "DT_MAX_S",
    "Assembly",
    "SampleAssembler",
    "SensorWatchdog",
    "Step",
    "assembly_mode",
    "step_dt",
]

ASSEMBLY_MODES = ("same_sample", "newest_ve")
"""The assembly modes (module docstring)."""
ASSEMBLY_POLICIES = ("auto", *ASSEMBLY_MODES)
"""The values of the controller parameter ``assembly``: a mode, or ``auto``
(:func:`assembly_mode`)."""
DT_FIRST_S = 0.001
"""dt of the first step (s): the driver's default period (no earlier sample to take it from)."""
DT_MAX_S = 0.05
"""A step after a longer gap integrates at most this long (s): a stall must not kick the
integrators."""


def assembly_mode(policy: str, sim_time: bool) -> str:
    """The assembly mode of the policy ``policy`` (:data:`ASSEMBLY_POLICIES`): ``auto`` is
    ``same_sample`` on simulated time (``sim_time``: lockstep, reproducible) and ``newest_ve`` in
    real time (no wait for the VE); a mode is itself. ValueError for anything else."""
    if policy == "auto":
        return "same_sample" if sim_time else "newest_ve"
    if policy not in ASSEMBLY_MODES:
        raise ValueError(f"assembly policy must be one of {ASSEMBLY_POLICIES}, got {policy!r}")
    return policy


class Step(NamedTuple):
    """One controller step: the joint sample ``stamp_ns`` (q rad/m, qd rad/s, m/s), the wrench
    force f_u (N, ``bam_ft_sensor``), f_ve (N, ``bam_base``) or None (free motion), the period
    ``dt_s`` (s) and whether the set was ``complete`` (else the next sample forced it)."""

    stamp_ns: int
    dt_s: float
    position: Any
    velocity: Any
    force: Any
    ve_force: Any
    complete: bool


class Assembly(NamedTuple):
    """What one input gives: reset the integrators first (``reset``), then step ``steps`` in
    order; or the input is rejected: ``rejected`` names its counter, ``why`` says why; or it
    re-sent the last stepped sample (``repeat``: send that step's command again)."""

    steps: tuple[Step, ...] = ()
    reset: bool = False
    rejected: str = ""
    why: str = ""
    repeat: bool = False


_NOTHING = Assembly()
_REPEAT = Assembly(repeat=True)
_new = tuple.__new__  # a NamedTuple built from a tuple without its Python-level __new__ (2x faster)


class SampleAssembler:
    """Stamp matching of joint state, wrench and f_ve into controller steps (module docstring).

    ``counts``: ``samples`` (accepted joint states), ``duplicates`` (re-sent samples),
    ``no_wrench``, ``ve_absent_steps``, ``gap_resets``, ``rejected_stamp_future``,
    ``rejected_stamp_past``; ``ve_age``: the age (ns) of the f_ve of each step that had one."""

    def __init__(
        self,
        sensor_timeout_s: float,
        ve_timeout_s: float,
        *,
        first_dt_s: float = DT_FIRST_S,
        mode: str = "same_sample",
    ) -> None:
        self.set_mode(mode)
        self.first_dt_s = float(first_dt_s)
        self.set_timeouts(sensor_timeout_s, ve_timeout_s)
        self.ve_expected = False
        """True while a VE publishes f_ve (the node's graph query; the batch loop's VE)."""
        self.counts = dict.fromkeys(
            (
                "samples",
                "duplicates",
                "no_wrench",
                "ve_absent_steps",
                "gap_resets",
                "rejected_stamp_future",
                "rejected_stamp_past",
            ),
            0,
        )
        self._pending: tuple[int, Any, Any] | None = None  # joint sample not yet stepped
        self._wrench: tuple[int, Any] | None = None  # newest wrench (stamp, force)
        self._ve: tuple[int, Any] | None = None  # newest f_ve (stamp, force)
        self._last: int | None = None  # stamp of the last step
        self.ve_age = ExecStats()

    def set_mode(self, mode: str) -> None:
        """Assemble by ``mode`` (:data:`ASSEMBLY_MODES`) from the next input on; ValueError for an
        unknown one."""
        if mode not in ASSEMBLY_MODES:
            raise ValueError(f"assembly mode must be one of {ASSEMBLY_MODES}, got {mode!r}")
        self.mode = mode
        self._wait_ve = mode == "same_sample"

    def set_timeouts(self, sensor_timeout_s: float, ve_timeout_s: float) -> None:
        """New ``sensor_timeout_s`` and ``ve_timeout_s`` (s), e.g. on a parameter change."""
        self._sensor_ns = round(sensor_timeout_s * 1e9)
        self._ve_ns = round(ve_timeout_s * 1e9)

    @property
    def last_step_ns(self) -> int | None:
        """Stamp of the last step (None before the first)."""
        return self._last

    def drop_pending(self) -> None:
        """Forget the joint sample not yet stepped (the sensors went stale)."""
        self._pending = None

    # ------------------------------------------------------------------ inputs
    def joint_state(self, stamp_ns: int, position: Any, velocity: Any, now_ns: int) -> Assembly:
        """A joint sample (q, qd) stamped ``stamp_ns``, received at node time ``now_ns``."""
        last = self._last
        pending = self._pending
        if self._bad_stamp(stamp_ns, now_ns, pending, last):
            return self._reject_stamp(stamp_ns, now_ns, "joint state")
        if stamp_ns == last and pending is None:  # re-sent: answer it again, step it not
            self.counts["duplicates"] += 1
            return _REPEAT
        if (last is not None and stamp_ns < last) or (
            pending is not None and stamp_ns < pending[0]
        ):
            return self._reject(
                "rejected_stamp_past",
                f"joint state stamp {stamp_ns} ns is older than the newest sample",
            )
        self.counts["samples"] += 1
        reset = last is not None and stamp_ns - last > self._sensor_ns
        if reset:
            self.counts["gap_resets"] += 1
        steps: tuple[Step, ...] = ()
        if pending is not None and pending[0] < stamp_ns:
            steps = self._step(pending, False)  # a newer sample: use what is there
        self._pending = pending = (stamp_ns, position, velocity)
        if self._complete(stamp_ns):
            steps += self._step(pending, True)
        return _new(Assembly, (steps, reset, "", "", False)) if steps or reset else _NOTHING

    def wrench(self, stamp_ns: int, force: Any, now_ns: int) -> Assembly:
        """The F/T force f_u (N, ``bam_ft_sensor``) stamped ``stamp_ns``."""
        if self._bad_stamp(stamp_ns, now_ns, self._pending, self._last):
            return self._reject_stamp(stamp_ns, now_ns, "wrench")
        self._wrench = (stamp_ns, force)
        return self._step_if_complete()

    def ve_force(self, stamp_ns: int, force: Any, now_ns: int) -> Assembly:
        """The VE force f_ve (N, ``bam_base``) stamped ``stamp_ns``."""
        if self._bad_stamp(stamp_ns, now_ns, self._pending, self._last):
            return self._reject_stamp(stamp_ns, now_ns, "VE wrench")
        self._ve = (stamp_ns, force)
        return self._step_if_complete()

    # ------------------------------------------------------------------ decisions
    def _bad_stamp(
        self, stamp_ns: int, now_ns: int, pending: tuple[int, Any, Any] | None, last: int | None
    ) -> bool:
        """An input stamped in the future, or older than the newest joint sample by more than
        sensor_timeout_s (it could only displace a current one)."""
        if stamp_ns > now_ns + FUTURE_STAMP_TOLERANCE_NS:
            return True
        newest = pending[0] if pending is not None else last
        return newest is not None and stamp_ns < newest - self._sensor_ns

    def _reject_stamp(self, stamp_ns: int, now_ns: int, what: str) -> Assembly:
        """The rejection :meth:`_bad_stamp` found, counted and said."""
        if stamp_ns > now_ns + FUTURE_STAMP_TOLERANCE_NS:
            return self._reject(
                "rejected_stamp_future",
                f"{what} stamped {(stamp_ns - now_ns) * 1e-9:.3f} s in the future",
            )
        newest = self._pending[0] if self._pending is not None else self._last
        behind_s = (newest - stamp_ns) * 1e-9 if newest is not None else 0.0
        return self._reject(
            "rejected_stamp_past", f"{what} stamped {behind_s:.3f} s before the newest sample"
        )

    def _reject(self, counter: str, why: str) -> Assembly:
        self.counts[counter] += 1
        return Assembly(rejected=counter, why=why)

    def _step_if_complete(self) -> Assembly:
        """The pending sample's step once its set is complete (after a wrench or an f_ve)."""
        pending = self._pending
        if pending is None or not self._complete(pending[0]):
            return _NOTHING
        return _new(Assembly, (self._step(pending, True), False, "", "", False))

    def _complete(self, stamp_ns: int) -> bool:
        """The wrench of that very stamp is in, and (same-sample mode, while a VE publishes) the
        f_ve of that stamp too."""
        wrench = self._wrench
        if wrench is None or wrench[0] != stamp_ns:
            return False
        if not (self._wait_ve and self.ve_expected):
            return True
        ve = self._ve
        return ve is not None and ve[0] == stamp_ns

    def _step(self, pending: tuple[int, Any, Any], complete: bool) -> tuple[Step, ...]:
        self._pending = None
        stamp, q, qd = pending
        last = self._last
        wrench = self._wrench
        if wrench is None or abs(stamp - wrench[0]) > self._sensor_ns:
            self.counts["no_wrench"] += 1
            return ()
        # The f_ve of the step: the newest, if a VE publishes and it is at most ve_timeout_s
        # older than the sample (its age kept in ve_age); else None (free motion).
        f_ve = None
        ve = self._ve
        if ve is not None and self.ve_expected:
            age = stamp - ve[0]
            if 0 <= age <= self._ve_ns:
                self.ve_age.record(age)
                f_ve = ve[1]
        if f_ve is None:
            self.counts["ve_absent_steps"] += 1
        dt = step_dt(stamp, last if last is not None else 0, last is not None, self.first_dt_s)
        self._last = stamp
        return (_new(Step, (stamp, dt, q, qd, wrench[1], f_ve, complete)),)


@law
def step_dt(stamp_ns: int, last_ns: int, has_last: bool, first_dt_s: float) -> float:
    """The dt of a step (s): the stamp difference to the last stepped sample (ns) at most
    :data:`DT_MAX_S`, or ``first_dt_s`` for the first step (``has_last`` False)."""
    if not has_last:
        return first_dt_s
    dt = (stamp_ns - last_ns) * 1e-9  # min(gap, DT_MAX_S)
    return DT_MAX_S if dt > DT_MAX_S else dt


class SensorWatchdog:
    """Stale sensors: no accepted joint state for more than ``timeout_s`` on a steady clock (s).

    Armed by the first sample. ``stale_events`` counts the fresh → stale edges."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = float(timeout_s)
        self.stale = False
        self.stale_events = 0
        self._last: float | None = None

    def arrived(self, t_s: float) -> bool:
        """A valid joint sample at steady time ``t_s``; True if it ends a stale period."""
        self._last = t_s
        if self.stale:
            self.stale = False
            return True
        return False

    def check(self, t_s: float) -> float | None:
        """The periodic check at steady time ``t_s``: the sample age (s) when the sensors have
        just gone stale, else None."""
        if self._last is None or self.stale:
            return None
        age = t_s - self._last
        if age > self.timeout_s:
            self.stale = True
            self.stale_events += 1
            return age
        return None
