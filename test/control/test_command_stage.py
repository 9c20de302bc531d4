"""CommandStage: the controller node's decisions without ROS (enable, ramp, watchdog, errors,
status), on a fake clock and a recording logger."""

from __future__ import annotations

import math
import time

import pytest
from recording_log import RecordingLog

from bam_control.command_stage import CommandStage
from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_msgs_py.health import ERROR, OK, WARN

MS = 1_000_000
Q = [0.0, 0.2, 0.7]
QD = [0.0, 0.0, 0.1]
FU = [5.0, 0.0, 1.0]
FVE = [0.0, 0.0, -3.0]


def stage(**changes: object) -> tuple[CommandStage, RecordingLog]:
    """A stage with a VE publishing; same-sample sets unless ``assembly`` says otherwise."""
    changes.setdefault("assembly", "same_sample")
    log = RecordingLog()
    s = CommandStage(ControllerParams().with_changes(**changes), log)
    s.set_ve_publishers(1)
    return s, log


def sample(s: CommandStage, stamp: int, steady: float | None = None, q=Q):
    """One complete sample; the commands it gives."""
    steady = stamp * 1e-9 if steady is None else steady
    out = [*s.wrench(stamp, FU, stamp), *s.joint_state(stamp, q, QD, stamp, steady)]
    return out + s.ve_force(stamp, FVE, stamp)


def test_commands_are_the_controllers_steps_stamped_with_the_sample():
    s, _ = stage()
    ref = InteractionController(s.controller.params)
    for k in range(1, 6):
        (cmd,) = sample(s, k * MS)
        stamp, effort, kind = cmd
        expected = ref.step_lists(0.001, Q, QD, FU, FVE)[0]
        assert stamp == k * MS and kind == "steps_complete" and effort == expected
        s.sent(cmd, time.perf_counter_ns())
    assert s.counts["steps"] == 5 and s.counts["steps_complete"] == 5


def test_a_resent_sample_gets_its_command_again_without_a_second_step():
    """The lockstep driver's start-up hold sends sample 0 again until its answer is in; the
    driver may have refused the first one (its commander rule before discovery named us)."""
    s, _ = stage()
    (first,) = sample(s, 1 * MS)
    s.sent(first, time.perf_counter_ns())
    integrators = s.controller.integrators
    for _ in range(3):  # the re-sends: joint state and wrench of the same stamp, and its f_ve
        again = sample(s, 1 * MS)
        assert again == [(first[0], first[1], "answers_resent")]
        s.sent(again[0], time.perf_counter_ns())
    assert s.controller.integrators == integrators  # not stepped again
    assert s.counts["steps"] == 1 and s.counts["answers_resent"] == 3
    assert s.assembler.counts["duplicates"] == 3
    (nxt,) = sample(s, 2 * MS)  # the run goes on
    assert nxt[0] == 2 * MS and nxt[2] == "steps_complete"


def test_a_resent_sample_whose_step_was_refused_gets_nothing():
    s, _ = stage()
    assert sample(s, 1 * MS, q=[math.nan] * 3) == []
    assert s.counts["step_errors"] == 1
    assert sample(s, 1 * MS) == []  # its step gave no command: nothing to send again


def test_disabled_sends_zeros_and_reenable_resets_and_ramps():
    s, log = stage()
    for k in range(1, 50):
        sample(s, k * MS)
    assert any(v != 0.0 for v in s.controller.integrators[0] + s.controller.integrators[1])
    assert s.set_enabled(False) == "disabled: all-zero commands"
    (cmd,) = sample(s, 50 * MS)
    assert cmd[1] == (0.0, 0.0, 0.0, 0.0)
    assert s.set_enabled(True) == "enabled"
    assert s.controller.integrators == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert s.controller.ramp == 0.0
    assert ("info", "enabled") in log.lines
    # enabling while enabled does not reset
    sample(s, 51 * MS)
    ramp = s.controller.ramp
    s.set_enabled(True)
    assert s.controller.ramp == ramp


def test_a_mode_change_takes_effect_at_the_next_sample_and_ramps_in():
    switched: list[str] = []
    log = RecordingLog()
    s = CommandStage(
        ControllerParams().with_changes(assembly="same_sample"),
        log,
        on_switch=lambda: switched.append(f"{s.mode} {s.health().values['mode_since_ns']}"),
    )
    s.set_ve_publishers(1)
    sample(s, MS)
    assert s.health().values["mode_since_ns"] == MS  # the first sample stepped
    assert not s.set_params(s.controller.params.with_changes(kp=(1.0, 1.0, 1.0)))
    assert s.controller.ramp == 1.0
    assert s.set_params(s.params.with_changes(mode="off"))
    assert s.mode == "on" and s.health().values["mode_pending"] == "off" and not switched
    assert s.controller.params.kp == (1.0, 1.0, 1.0)  # the other parameters apply at once
    sample(s, 2 * MS)
    assert switched == [f"off {2 * MS}"] and s.controller.ramp < 0.1  # the status said it
    v = s.health().values
    assert v["mode"] == "off" and v["mode_pending"] == "" and v["mode_since_ns"] == 2 * MS
    # the log names what changed, old and new values
    assert any(m.startswith("controller parameters changed: kp (") for _, m in log.lines)
    assert ("info", "controller parameters changed: mode 'on' -> 'off'") in log.lines


def _effort(commands):
    (cmd,) = commands
    return cmd[1]


def test_a_switch_scheduled_ahead_lands_on_the_first_sample_after_its_device_time():
    """``mode_switch_after_s``: the switch is asked whenever (here at once, 5 ms ahead) and
    lands on one sample, the first stamped after it; the old mode is stepped until then."""
    s, _ = stage(mode="off")
    ref_off = InteractionController(s.controller.params)
    assert s.set_params(s.params.with_changes(mode="on", mode_switch_after_s=0.005))
    for k in range(1, 6):
        assert _effort(sample(s, k * MS)) == ref_off.step_lists(0.001, Q, QD, FU, FVE)[0]
        assert s.mode == "off" and s.health().values["mode_since_ns"] == MS
    ref_on = InteractionController(s.params)  # fresh integrators, ramp from 0
    ref_on.start_ramp()
    for k in range(6, 9):
        assert _effort(sample(s, k * MS)) == ref_on.step_lists(0.001, Q, QD, FU, FVE)[0]
    assert s.mode == "on" and s.health().values["mode_since_ns"] == 6 * MS
    # asking for the stepped mode again cancels a pending switch
    assert s.set_params(s.params.with_changes(mode="off", mode_switch_after_s=1.0))
    assert not s.set_params(s.params.with_changes(mode="on"))
    sample(s, 1001 * MS)
    assert s.mode == "on" and s.health().values["mode_since_ns"] == 6 * MS


def test_mode_since_follows_the_enable_state():
    s, _ = stage()
    sample(s, MS)
    s.set_enabled(False)
    sample(s, 2 * MS)
    assert s.health().values["mode_since_ns"] == 2 * MS
    s.set_enabled(False)  # no change: no new segment
    sample(s, 3 * MS)
    assert s.health().values["mode_since_ns"] == 2 * MS
    s.set_enabled(True)
    sample(s, 4 * MS)
    assert s.health().values["mode_since_ns"] == 4 * MS


def test_new_timeouts_reach_the_assembler_and_the_watchdog():
    s, _ = stage()
    s.set_params(s.controller.params.with_changes(sensor_timeout_s=0.5))
    assert s.watchdog.timeout_s == 0.5
    sample(s, MS)
    # 100 ms later: within the new sensor_timeout_s, so no gap reset
    sample(s, 101 * MS)
    assert s.assembler.counts["gap_resets"] == 0


def test_a_gap_resets_the_integrators_before_stepping():
    # without the open-loop fallback, whose residuals belong to the brake and survive the reset
    # (test_open_loop_fallback): the fresh controller below would start them over
    s, _ = stage(fallback_tau_s=(0.0, 0.0, 0.0))
    for k in range(1, 30):
        sample(s, k * MS)
    ref = InteractionController(s.controller.params)  # fresh integrators
    (cmd,) = sample(s, 100 * MS)
    assert cmd[1] == ref.step_lists(0.05, Q, QD, FU, FVE)[0]
    assert s.assembler.counts["gap_resets"] == 1


def test_a_refused_step_is_counted_and_sends_nothing():
    s, log = stage()
    assert sample(s, MS, q=[0.0, math.nan, 0.7]) == []
    assert s.counts["step_errors"] == 1 and s.counts["steps"] == 0
    assert log.lines[-1][0] == "warning" and log.lines[-1][1].startswith("step_errors")
    assert s.health().level == WARN


def test_rejected_inputs_are_counted_logged_and_make_the_status_warn():
    s, log = stage()
    assert s.health().level == OK
    s.reject("rejected_wrench", "wrench: frame_id 'x' != expected 'bam_ft_sensor'")
    assert s.wrench(10**12, FU, 0) == []  # from the future
    h = s.health()
    assert h.level == WARN and h.message == "2 rejected inputs"
    assert h.values["rejected_wrench"] == 1 and h.values["rejected_stamp_future"] == 1
    assert "future" in h.values["last_error"]
    assert [level for level, _ in log.lines[-2:]] == ["warning", "warning"]


def test_stale_sensors_drop_the_pending_sample_and_make_the_status_error():
    s, log = stage()
    s.check_stale(0.0)
    assert not s.watchdog.stale  # no sample yet: nothing to be stale
    sample(s, MS, steady=1.0)
    s.wrench(2 * MS, FU, 2 * MS)
    assert s.joint_state(2 * MS, Q, QD, 2 * MS, 1.001) == []  # pending, waits for f_ve
    s.check_stale(1.5)
    assert s.watchdog.stale and s.watchdog.stale_events == 1
    assert log.lines[-1][0] == "warning" and "no joint state for 499 ms" in log.lines[-1][1]
    assert s.ve_force(2 * MS, FVE, 2 * MS) == []  # the pending sample was dropped
    h = s.health()
    assert h.level == ERROR and h.values["stale"] is True and h.values["stale_events"] == 1
    sample(s, 3 * MS, steady=1.6)
    assert not s.watchdog.stale and ("info", "sensor data back: resuming control") in log.lines


def test_on_sim_time_a_long_wait_keeps_the_pending_sample():
    """Lockstep: the driver may be held (for a recorder) with sample 2 pending here; seconds of
    steady time later its f_ve still completes it, and it is commanded (the driver waits for
    exactly that command)."""
    s = CommandStage(ControllerParams(), RecordingLog(), sim_time=True)
    s.set_ve_publishers(1)
    sample(s, MS, steady=1.0)
    s.wrench(2 * MS, FU, 2 * MS)
    assert s.joint_state(2 * MS, Q, QD, 2 * MS, 1.001) == []  # pending, waits for f_ve
    s.check_stale(11.0)
    assert not s.watchdog.stale
    (cmd,) = s.ve_force(2 * MS, FVE, 2 * MS)
    assert cmd[0] == 2 * MS and cmd[2] == "steps_complete"


def test_ve_publishers_set_whether_f_ve_is_awaited():
    s, log = stage()
    s.set_ve_publishers(0)
    s.wrench(MS, FU, MS)
    (cmd,) = s.joint_state(MS, Q, QD, MS, 0.0)
    assert cmd[2] == "steps_complete" and s.assembler.counts["ve_absent_steps"] == 1
    assert log.lines[-1] == ("info", "VE publishers on bam/ve/wrench: 0 (free motion)")
    n = len(log.lines)
    s.set_ve_publishers(0)  # no change: nothing said
    assert len(log.lines) == n


def test_health_values():
    s, _ = stage()
    t0 = time.perf_counter_ns()
    (cmd,) = sample(s, MS)
    s.sent(cmd, t0)
    v = s.health().values
    for key in ("mode", "enabled", "ve_publishers", "free_yaw", "motor_mode", "ramp", "samples"):
        assert key in v
    assert v["samples"] == 1 and v["step_p50_us"] > 0.0
    # the default's open-loop fallback on the revolute brakes: a new brake near the open loop's
    # command (w = 1 at the start, one step of evidence since), the linear axis never falling
    # back; the brake-gain estimates (yaw: no observer, 1)
    assert v["fallback_yaw"] > 0.99 and v["fallback_pitch"] > 0.99 and v["fallback_linear"] == 0.0
    assert v["brake_gain_yaw"] == 1.0 and v["brake_gain_linear"] > 0.0


@pytest.mark.parametrize("enabled", [True, False])
def test_disabled_status_warns(enabled):
    s, _ = stage()
    s.set_enabled(enabled)
    h = s.health()
    assert (h.level, h.message) == ((OK, "") if enabled else (WARN, "disabled"))


def test_assembly_auto_is_same_sample_on_sim_time_newest_ve_in_real_time():
    """The policy resolves from the node's time source; the status says the mode in use and the
    age of the f_ve the steps used."""
    rt, _ = stage(assembly="auto")
    lock = CommandStage(ControllerParams(), RecordingLog(), sim_time=True)
    lock.set_ve_publishers(1)
    assert (rt.assembler.mode, lock.assembler.mode) == ("newest_ve", "same_sample")
    for s in (rt, lock):
        sample(s, MS)
        # sample 2 without its f_ve: real time steps it at once, lockstep waits
        out = [*s.wrench(2 * MS, FU, 2 * MS), *s.joint_state(2 * MS, Q, QD, 2 * MS, 0.002)]
        assert len(out) == (1 if s is rt else 0)
    assert rt.health().values["assembly"] == "newest_ve"
    assert rt.health().values["ve_age_p50_us"] == 1000.0
    assert lock.health().values["ve_age_p99_us"] == 0.0
    # an explicit mode wins over the time source, also as a runtime change
    lock.set_params(ControllerParams().with_changes(assembly="newest_ve"))
    assert lock.assembler.mode == "newest_ve"
    rt.set_params(ControllerParams().with_changes(assembly="auto"))
    assert rt.assembler.mode == "newest_ve"


def test_a_scheduled_restart_starts_the_state_over_at_its_sample():
    """A study's trial start (``restart_after_s``): at the first sample stamped after it the
    controller's dynamic state is as at start-up — integrators, brake-gain estimates, ... — and
    the enable ramp ramps in: its command is a fresh, ramping controller's first one. The samples
    before it step on the old state."""
    s, log = stage(brake_gain_tau_s=(0.05, 0.05, 0.05))
    for k in range(1, 40):
        sample(s, k * MS)
    s.set_params(s.params.with_changes(restart_after_s=0.0405))

    def fresh_first() -> list[float]:
        fresh = InteractionController(s.controller.params)
        fresh.start_ramp()
        return list(fresh.step_lists(1e-3, list(Q), list(QD), list(FU), list(FVE))[0])

    (before,) = sample(s, 40 * MS)
    assert list(before[1]) != pytest.approx(fresh_first())  # stamped before the instant
    (after,) = sample(s, 41 * MS)
    assert ("info", f"restarted from the sample stamped {41 * MS} ns") in log.lines
    assert list(after[1]) == pytest.approx(fresh_first())
    assert s.controller.ramp < 1.0 and s.controller.brake_gains == (1.0, 1.0, 1.0)


def test_the_driver_resuming_resets_the_integrators_and_ramps_in():
    """While the managed driver was stopped its safe command ruled, not these commands: the PI
    wound up against an unbraked device, so its state is not carried into the resumed commands."""
    s, log = stage()
    for k in range(1, 50):
        sample(s, k * MS)
    assert any(v != 0.0 for v in s.controller.integrators[0] + s.controller.integrators[1])
    assert s.driver_resumed() == "driver active again: integrators reset, ramping in"
    assert s.controller.integrators == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert s.controller.ramp == 0.0 and s.enabled
    assert ("info", "driver active again: integrators reset, ramping in") in log.lines
