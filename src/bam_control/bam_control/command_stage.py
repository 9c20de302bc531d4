"""The controller node's body without ROS: inputs → :class:`SampleAssembler` →
:class:`InteractionController` → the efforts of ``/bam/command`` (no ROS import).

:class:`CommandStage` holds every decision of the controller node (``bam_control.controller_node``
only parses messages, calls it and publishes what it returns):

- inputs go through the :class:`~bam_control.sample_assembler.SampleAssembler` (stamp matching,
  rejections, gap reset, dt) in the mode the parameter ``assembly`` gives
  (:func:`~bam_control.sample_assembler.assembly_mode`: ``auto`` = ``same_sample`` on simulated
  time, ``newest_ve`` in real time); each step it hands out gives one command ``(stamp, effort,
  kind)`` stamped with the joint sample's stamp;
- a re-sent joint sample of the last stepped stamp (the lockstep driver's start-up hold) gets
  that step's command again, not a second step (``answers_resent``): the driver may have
  refused the first one (its one-commander rule while discovery had not named us yet);
- enabled: the controller's actuator command; disabled: all-zero efforts (still one per
  sample). Re-enabling resets the integrators and starts the enable ramp; a parameter change
  that switches the mode starts the ramp too (no bump);
- a step the controller refuses (``ValueError``) is counted (``step_errors``), no command;
- the stale-sensor watchdog (:class:`~bam_control.sample_assembler.SensorWatchdog`, steady
  clock): stale → the pending sample is dropped and nothing is commanded until the next sample.
  Not on simulated time: there the device's time stands still while no sample comes (a lockstep
  driver waiting for a recorder, a paused replay), the pending sample is exactly the one the
  driver waits for, and dropping it lost its command (measured: one missing ``/bam/command`` in
  a demo bag whose driver had been held for the recorder);
- :meth:`CommandStage.health` is the ``<node>: state`` diagnostics status (``assembly``: the mode
  in use; ``step_*_us``: the time from an input to the command it gave, published,
  :meth:`CommandStage.sent`; ``ve_age_*_us``: the age of the f_ve the steps used, sample stamp
  minus f_ve stamp).

Log lines go to ``log`` (the node's rclpy logger; ``warning`` of a rejected input is throttled to
one a second).
"""

from __future__ import annotations

import time
from typing import Any

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_control.sample_assembler import (
    Assembly,
    SampleAssembler,
    SensorWatchdog,
    assembly_mode,
)
from bam_msgs_py.health import ERROR, OK, WARN, ExecStats, Health, Log
from bam_msgs_py.names import Topics

__all__ = ["Command", "CommandStage"]

_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_BAD_INPUTS = (
    "rejected_joint_state",
    "rejected_wrench",
    "rejected_ve",
    "step_errors",
    "rejected_stamp_future",
    "rejected_stamp_past",
)
"""Counters of inputs that did not give a command: any of them makes the status WARN."""

Command = tuple[int, Any, str]
"""(stamp ns of the joint sample, the four efforts N·m, kind): kind is the counter it adds to
when sent: ``steps_complete`` (its input set was complete), ``steps_partial`` (the next sample
forced the step) or ``answers_resent`` (the command of the last step again, no step)."""

_KIND = ("steps_partial", "steps_complete")


class CommandStage:
    """Sample assembly, the controller step and the node's switches (module docstring)."""

    def __init__(self, params: ControllerParams, log: Log, *, sim_time: bool = False) -> None:
        """``sim_time``: the node runs on simulated time (lockstep; ``assembly: auto`` then
        assembles same-sample sets)."""
        self.controller = InteractionController(params)
        self.sim_time = sim_time
        self.assembler = SampleAssembler(
            params.sensor_timeout_s,
            params.ve_timeout_s,
            mode=assembly_mode(params.assembly, sim_time),
        )
        self.watchdog = SensorWatchdog(params.sensor_timeout_s)
        self.enabled = True
        self.ve_publishers = 0
        self.counts = dict.fromkeys(
            ("steps", "steps_complete", "steps_partial", "answers_resent", *_BAD_INPUTS[:4]), 0
        )
        self.last_error = ""
        self.exec = ExecStats()
        self._log = log
        self._last_out: Any = None  # the last step_lists result
        self._answer: Command | None = None  # the last step's command (for a re-sent sample)

    # ------------------------------------------------------------------ switches
    def set_params(self, params: ControllerParams) -> bool:
        """Apply validated parameters (no jump in u); True if the mode changed (the enable ramp
        starts, and the status should go out at once)."""
        old = self.controller.params
        old_mode = old.mode
        self.controller.set_params(params)
        self.assembler.set_timeouts(params.sensor_timeout_s, params.ve_timeout_s)
        self.assembler.set_mode(assembly_mode(params.assembly, self.sim_time))
        self.watchdog.timeout_s = params.sensor_timeout_s
        changed = [
            f"{k} {getattr(old, k)!r} -> {getattr(params, k)!r}"
            for k in old.to_ros_parameters()
            if getattr(old, k) != getattr(params, k)
        ]
        self._log.info("controller parameters changed: " + (", ".join(changed) or "none"))
        if params.mode == old_mode:
            return False
        self.controller.start_ramp()
        return True

    def set_enabled(self, want: bool) -> str:
        """``~/enable``: on a disabled → enabled edge reset the integrators and ramp in; the
        answer's message."""
        if want and not self.enabled:
            self.controller.reset()
            self.controller.start_ramp()
        self.enabled = want
        message = "enabled" if want else "disabled: all-zero commands"
        self._log.info(message)
        return message

    def set_ve_publishers(self, n: int) -> None:
        """The number of ``/bam/ve/wrench`` publishers in the graph (0: free motion)."""
        if n != self.ve_publishers:
            self._log.info(
                f"VE publishers on {Topics.VE_WRENCH}: {n}" + ("" if n else " (free motion)")
            )
        self.ve_publishers = n
        self.assembler.ve_expected = n > 0

    # ------------------------------------------------------------------ inputs
    def reject(self, counter: str, why: str) -> None:
        """Count and log an input the node could not even parse (``rejected_*``)."""
        self.counts[counter] += 1
        self._note(counter, why)

    def joint_state(
        self, stamp_ns: int, position: Any, velocity: Any, now_ns: int, steady_s: float
    ) -> list[Command]:
        """A joint sample at node time ``now_ns`` and steady time ``steady_s``: the commands."""
        a = self.assembler.joint_state(stamp_ns, position, velocity, now_ns)
        if not a.rejected and self.watchdog.arrived(steady_s):
            self._log.info("sensor data back: resuming control")
        return self._commands(a)

    def wrench(self, stamp_ns: int, force: Any, now_ns: int) -> list[Command]:
        """A wrench f_u (N, ``bam_ft_sensor``): the commands."""
        return self._commands(self.assembler.wrench(stamp_ns, force, now_ns))

    def ve_force(self, stamp_ns: int, force: Any, now_ns: int) -> list[Command]:
        """A VE force f_ve (N, ``bam_base``): the commands."""
        return self._commands(self.assembler.ve_force(stamp_ns, force, now_ns))

    def check_stale(self, steady_s: float) -> None:
        """The periodic sensor watchdog at steady time ``steady_s`` (real time only: module
        docstring)."""
        if self.sim_time:
            return
        age = self.watchdog.check(steady_s)
        if age is not None:
            self.assembler.drop_pending()
            self._log.warning(
                f"no joint state for {age * 1e3:.0f} ms (> sensor_timeout_s): not commanding; "
                "the driver's watchdog applies its safe command"
            )

    def sent(self, command: Command, t_input_ns: int) -> None:
        """The node published ``command`` for an input it began to handle at ``t_input_ns``
        (``time.perf_counter_ns``): counted, and the time to it kept for the status."""
        kind = command[2]
        self.counts[kind] += 1
        if kind == "answers_resent":
            return
        self.exec.record(time.perf_counter_ns() - t_input_ns)
        self.counts["steps"] += 1

    def _note(self, counter: str, why: str) -> None:
        self.last_error = why
        self._log.warning(f"{counter}: {why}", throttle_duration_sec=1.0)

    def _commands(self, a: Assembly) -> list[Command]:
        if a.rejected:
            self._note(a.rejected, a.why)
            return []
        if a.repeat:
            answer = self._answer
            if answer is None or answer[0] != self.assembler.last_step_ns:
                return []  # that step gave no command (refused): nothing to send again
            return [(answer[0], answer[1], "answers_resent")]
        if a.reset:  # a gap in sample time: the integrators hold a stale history
            self.controller.reset()
        out: list[Command] = []
        for step in a.steps:
            if not self.enabled:
                out.append((step.stamp_ns, _ZERO4, _KIND[step.complete]))
                continue
            try:
                r = self.controller.step_lists(
                    step.dt_s, step.position, step.velocity, step.force, step.ve_force
                )
            except ValueError as exc:
                self.reject("step_errors", str(exc))
                continue
            self._last_out = r
            out.append((step.stamp_ns, r[0], _KIND[step.complete]))
        if out:
            self._answer = out[-1]
        return out

    # ------------------------------------------------------------------ status
    def health(self, mode: str) -> Health:
        """The node's state status (``mode`` "on"/"off" as the bag analysis reads it)."""
        out = self._last_out  # (actuator, u, u_raw, e, free, motor_mode, F)
        free = out[4] if out is not None else (False, False, False)
        counts = {**self.counts, **self.assembler.counts}
        counts["stale_events"] = self.watchdog.stale_events
        values: dict[str, Any] = {
            "mode": mode,
            "assembly": self.assembler.mode,
            "enabled": self.enabled,
            "stale": self.watchdog.stale,
            "ve_publishers": self.ve_publishers,
            "free_yaw": free[0],
            "free_pitch": free[1],
            "free_linear": free[2],
            "motor_mode": bool(out[5]) if out is not None else False,
            "ramp": self.controller.ramp,
            **counts,
            "last_error": self.last_error,
            **self.exec.snapshot("step"),
            **self.assembler.ve_age.snapshot("ve_age"),
        }
        if self.watchdog.stale:
            return Health(values, ERROR, "ERROR: sensor data stale, not commanding")
        bad = sum(counts[k] for k in _BAD_INPUTS)
        level = WARN if bad or not self.enabled else OK
        msg = "disabled" if not self.enabled else (f"{bad} rejected inputs" if bad else "")
        return Health(values, level, msg)
