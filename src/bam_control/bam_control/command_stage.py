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
  sample). Re-enabling resets the integrators and starts the enable ramp;
- a parameter change that switches the mode takes effect at a sample: the first one stamped
  after ``mode_switch_after_s`` (device time; 0 or a time passed: the next sample), whenever the
  change was asked, so a switch scheduled ahead lands on the same sample in every lockstep run
  of a seed. Until then the other parameters apply and the old mode is stepped; at that sample
  the integrators reset and the enable ramp starts (no bump), and ``on_switch`` is called (the
  node publishes its status at once). The status says the mode stepped, the stamp of the first
  sample stepped in that mode and enable state (``mode_since_ns``: where a recording's segment
  starts) and a pending switch (``mode_pending``);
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
from collections.abc import Callable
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
from bam_msgs_py.names import JOINT_NAMES, Topics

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

    def __init__(
        self,
        params: ControllerParams,
        log: Log,
        *,
        sim_time: bool = False,
        on_switch: Callable[[], None] | None = None,
    ) -> None:
        """``sim_time``: the node runs on simulated time (lockstep; ``assembly: auto`` then
        assembles same-sample sets). ``on_switch()``: called at the sample a mode change takes
        effect (module docstring)."""
        self.controller = InteractionController(params)
        self.params = params
        """The parameters in force; ``params.mode`` is the mode asked for, :attr:`mode` the
        one stepped (they differ while a switch is pending)."""
        self.mode_since_ns: int | None = None
        """Stamp (ns) of the first sample stepped in the present mode and enable state."""
        self._since_due = True
        self._switch_after_ns: int | None = None  # a pending mode change: after this stamp
        self._restart_after_ns: int | None = None  # a pending restart: after this stamp
        self._on_switch = on_switch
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
    @property
    def mode(self) -> str:
        """The mode stepped ("on"/"off")."""
        return self.controller.params.mode

    def set_params(self, params: ControllerParams) -> bool:
        """Apply validated parameters (no jump in u); a change of mode is scheduled for the
        first sample stamped after ``params.mode_switch_after_s`` (module docstring). True if a
        mode change is pending (asking for the mode stepped cancels one). The log names what
        changed, old and new values."""
        old = self.params
        self.params = params
        stepped = self.mode
        self.controller.set_params(
            params if params.mode == stepped else params.with_changes(mode=stepped)
        )
        self.assembler.set_timeouts(params.sensor_timeout_s, params.ve_timeout_s)
        self.assembler.set_mode(assembly_mode(params.assembly, self.sim_time))
        self.watchdog.timeout_s = params.sensor_timeout_s
        changed = [
            f"{k} {getattr(old, k)!r} -> {getattr(params, k)!r}"
            for k in old.to_ros_parameters()
            if getattr(old, k) != getattr(params, k)
        ]
        self._log.info("controller parameters changed: " + (", ".join(changed) or "none"))
        if params.restart_after_s != old.restart_after_s:
            self._restart_after_ns = (
                round(params.restart_after_s * 1e9) if params.restart_after_s > 0.0 else None
            )
            if self._restart_after_ns is not None:
                self._log.info(
                    f"restart (state as at start-up) after device time "
                    f"{params.restart_after_s:.6f} s"
                )
        if params.mode == stepped:
            self._switch_after_ns = None
            return False
        self._switch_after_ns = round(params.mode_switch_after_s * 1e9)
        when = (
            f"after device time {params.mode_switch_after_s:.6f} s"
            if params.mode_switch_after_s > 0.0
            else "from the next sample"
        )
        self._log.info(f"mode {params.mode} {when}")
        return True

    def _switch_mode(self, stamp_ns: int) -> None:
        """The pending mode change takes effect at the sample stamped ``stamp_ns``."""
        self._switch_after_ns = None
        self.controller.set_params(self.params)  # the mode changes: the integrators reset
        self.controller.start_ramp()
        self.mode_since_ns, self._since_due = stamp_ns, False
        self._log.info(f"mode {self.mode} from the sample stamped {stamp_ns} ns")
        if self._on_switch is not None:
            self._on_switch()

    def set_enabled(self, want: bool) -> str:
        """``~/enable``: on a disabled → enabled edge reset the integrators and ramp in; the
        answer's message."""
        if want and not self.enabled:
            self.controller.reset()
            self.controller.start_ramp()
        if want != self.enabled:
            self._since_due = True
        self.enabled = want
        message = "enabled" if want else "disabled: all-zero commands"
        self._log.info(message)
        return message

    def driver_resumed(self) -> str:
        """The managed driver is active again (after its software stop or a fault reset): while
        it applied the safe command the PI integrated against a device that did not brake, so
        the integrators are reset and the command ramps in, as on a re-enable. The message."""
        self.controller.reset()
        self.controller.start_ramp()
        self._since_due = True
        message = "driver active again: integrators reset, ramping in"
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
            restart = self._restart_after_ns
            if restart is not None and step.stamp_ns > restart:
                self._restart_after_ns = None
                self.controller.restart()
                self.controller.start_ramp()
                self._log.info(f"restarted from the sample stamped {step.stamp_ns} ns")
            after = self._switch_after_ns
            if after is not None and step.stamp_ns > after:
                self._switch_mode(step.stamp_ns)
            if self._since_due:
                self.mode_since_ns, self._since_due = step.stamp_ns, False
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
    def health(self) -> Health:
        """The node's state status: ``mode`` (stepped, "on"/"off"), ``enabled`` and
        ``mode_since_ns`` as the bag analysis reads them (``bam_session.node_statuses.
        controller_states``), ``mode_pending`` ("" or the mode asked for, not yet stepped);
        per joint the open-loop fallback's weight w (``fallback_<joint>``: 0 the loop's brake
        command, 1 the open loop's) and the brake-gain estimate ĝ (``brake_gain_<joint>``)."""
        out = self._last_out  # (actuator, u, u_raw, e, free, motor_mode, F)
        free = out[4] if out is not None else (False, False, False)
        counts = {**self.counts, **self.assembler.counts}
        counts["stale_events"] = self.watchdog.stale_events
        weights, gains = self.controller.fallback_weights, self.controller.brake_gains
        values: dict[str, Any] = {
            "mode": self.mode,
            "mode_pending": self.params.mode if self._switch_after_ns is not None else "",
            "assembly": self.assembler.mode,
            "enabled": self.enabled,
            "stale": self.watchdog.stale,
            "ve_publishers": self.ve_publishers,
            "free_yaw": free[0],
            "free_pitch": free[1],
            "free_linear": free[2],
            "motor_mode": bool(out[5]) if out is not None else False,
            "ramp": self.controller.ramp,
            **{f"fallback_{j}": weights[i] for i, j in enumerate(JOINT_NAMES)},
            **{f"brake_gain_{j}": gains[i] for i, j in enumerate(JOINT_NAMES)},
            **counts,
            "last_error": self.last_error,
            **self.exec.snapshot("step"),
            **self.assembler.ve_age.snapshot("ve_age"),
        }
        if self.mode_since_ns is not None:
            values["mode_since_ns"] = self.mode_since_ns
        if self.watchdog.stale:
            return Health(values, ERROR, "ERROR: sensor data stale, not commanding")
        bad = sum(counts[k] for k in _BAD_INPUTS)
        level = WARN if bad or not self.enabled else OK
        msg = "disabled" if not self.enabled else (f"{bad} rejected inputs" if bad else "")
        return Health(values, level, msg)
