"""DriverCore's command-stamp gate, its public list path and the backend start-up."""

from __future__ import annotations

import numpy as np
import pytest

from bam_driver.backends import RawSample
from bam_driver.driver_core import DriverCore, SensorFrame
from bam_driver.driver_params import DriverParams
from bam_driver.passivity_guard import GuardParams
from bam_sim.backend import SimBackend
from bam_sim.params import load_sim_params

MS = 1_000_000
NO_GUARD = GuardParams(enabled=False)


class Device:
    def __init__(self, start=None) -> None:
        self.fail = False
        self.applied: list[list[float]] = []
        if start is not None:
            self.start = start

    def apply(self, c):
        self.applied.append(list(c))

    def advance(self, dt):
        if self.fail:
            raise RuntimeError("bus off")

    def read(self):
        return RawSample([0.1, 0.2, 0.7], [1.0, 2.0, 3.0], [0.0, 0.0, 0.5], False, [0.0] * 4)

    def close(self):
        pass


def test_gate_admits_answers_to_recent_samples_and_counts_late_ones():
    core = DriverCore(Device(), DriverParams(guard=NO_GUARD))
    newest = 100 * MS  # the newest sample published
    assert core.admit_command(100 * MS, newest) == ""
    assert core.admit_command(90 * MS, newest) == ""  # an older sample's answer, in time
    assert core.admit_command(120 * MS, newest) == ""  # within command_stamp_tolerance_s
    assert core.command_counts == {
        "commands": 3,
        "late_commands": 1,
        "commands_future": 0,
        "commands_past": 0,
    }


def test_gate_refuses_future_and_stale_stamps_with_the_reason():
    core = DriverCore(Device(), DriverParams(guard=NO_GUARD, command_stamp_tolerance_s=0.005))
    why = core.admit_command(106 * MS, 100 * MS)
    assert why == "command stamped 0.006 s after the newest sample (from the future)"
    why = core.admit_command(79 * MS, 100 * MS)
    assert why == "command stamped 0.021 s before the newest sample (older than command_timeout_s)"
    assert core.command_counts["commands_future"] == 1 and core.command_counts["commands_past"] == 1
    assert core.command_counts["commands"] == 0


def test_before_any_sample_every_real_stamp_is_from_the_future():
    core = DriverCore(Device(), DriverParams(guard=NO_GUARD))
    assert "future" in core.admit_command(21 * MS, -1)


def test_cycle_lists_is_cycle_with_lists():
    sim = load_sim_params()
    a = DriverCore(SimBackend(sim, 3), DriverParams())
    b = DriverCore(SimBackend(sim, 3), DriverParams())
    cmd = [0.1, 0.0, 0.2, 0.0]
    for k in range(30):
        frame = a.cycle(k * MS, cmd, k * MS)
        lists = b.cycle_lists(k * MS, cmd, k * MS)
        assert all(type(v) is list for i, v in enumerate(lists) if i in (0, 1, 2, 3, 4, 6))
        other = SensorFrame(k * MS, *lists)
        for name in ("position", "velocity", "force", "torque", "currents", "applied_command"):
            np.testing.assert_array_equal(getattr(frame, name), getattr(other, name))
        assert (frame.safe, frame.fault, frame.ft_saturated) == (
            other.safe,
            other.fault,
            other.ft_saturated,
        )


def test_cycle_lists_on_a_fault_gives_the_last_good_sample_and_the_safe_command():
    dev = Device()
    core = DriverCore(dev, DriverParams(guard=NO_GUARD))
    dev.fail = True
    pos, vel, force, torque, cur, sat, applied, safe, fault = core.cycle_lists(0, None, None)
    assert (pos, vel, force, torque, cur) == ([0.0] * 3,) * 4 + ([0.0] * 4,)
    assert (sat, applied, safe, fault) == (False, [0.0] * 4, True, "RuntimeError: bus off")
    dev.fail = False
    core.reset_faults()
    core.cycle_lists(MS, [0.1, 0.1, 0.1, 0.01], MS)
    dev.fail = True
    r = core.cycle_lists(2 * MS, [0.1, 0.1, 0.1, 0.01], 2 * MS)
    assert r[0] == [0.1, 0.2, 0.7] and r[1] == [0.0] * 3 and r[3] == [0.0, 0.0, 0.5]
    assert r[6] == [0.0] * 4 and r[7] is True
    assert dev.applied[-1] == [0.0] * 4  # best effort: the safe command went out
    frame = core.cycle(3 * MS, None)
    assert isinstance(frame.position, np.ndarray) and frame.safe and frame.fault


def test_start_backend():
    assert DriverCore(Device()).start_backend() == (False, "")
    ok = DriverCore(Device(start=lambda: {"drive": "ready"})).start_backend()
    assert ok == (False, "device start-up done: {'drive': 'ready'}")

    def broken():
        raise RuntimeError("no SDO answer")

    failed, text = DriverCore(Device(start=broken)).start_backend()
    assert failed and text.startswith("device start-up failed: no SDO answer; only safe frames")


@pytest.mark.parametrize("tolerance", [0.0, 0.02, 10.0])
def test_tolerance_is_a_driver_parameter(tolerance):
    p = DriverParams(command_stamp_tolerance_s=tolerance)
    core = DriverCore(Device(), p)
    assert core.admit_command(round(tolerance * 1e9), 0) == ""
    assert core.admit_command(round(tolerance * 1e9) + 1, 0) != ""
