"""The driver's diagnostics statuses as plain values (bam_driver.driver_status), and their
conversion into DiagnosticStatus (bam_msgs_py.diagnostics.health_status)."""

from __future__ import annotations

from types import SimpleNamespace

from diagnostic_msgs.msg import DiagnosticStatus

from bam_driver.backends import RawSample
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.driver_status import can_health, guard_health, state_health
from bam_driver.passivity_guard import GuardParams
from bam_msgs_py.diagnostics import health_status
from bam_msgs_py.health import ERROR, OK, WARN, Health

MS = 1_000_000


class Device:
    fail = False

    def apply(self, c):
        pass

    def advance(self, dt):
        if self.fail:
            raise RuntimeError("bus off")

    def read(self):
        return RawSample([0.0, 0.0, 0.7], [0.0] * 3, [0.0] * 3, False, [0.0] * 4)

    def close(self):
        pass


def test_state_levels_follow_the_watchdog_and_the_fault():
    dev = Device()
    core = DriverCore(dev, DriverParams(guard=GuardParams(enabled=False)))
    h = state_health(core, None, {"backend": "sim"})
    assert h.level == WARN and h.values["watchdog"] == "stale (safe command)"
    assert h.values["backend"] == "sim" and h.values["tare"] == "none" and "cycles" in h.values
    assert "commands_future" in h.values  # the stamp gate's counts
    h = state_health(core, False, {})
    assert (h.level, h.values["watchdog"], h.values["safe"]) == (OK, "commanding", False)
    dev.fail = True
    core.cycle_lists(0, None, None)
    h = state_health(core, True, {})
    assert h.level == ERROR and h.message.startswith("fault: RuntimeError: bus off (active;")


def test_guard_levels():
    on = DriverCore(Device(), DriverParams()).guard
    assert guard_health(on).level == OK
    off = DriverCore(Device(), DriverParams(guard=GuardParams(enabled=False))).guard
    h = guard_health(off)
    assert (h.level, h.message) == (WARN, "passivity guard disabled")
    on.state.clamped = 3
    assert guard_health(on).message == "3 motor commands clamped"


def test_can_status_lists_the_latched_faults():
    fault = SimpleNamespace(code=SimpleNamespace(value="stall"))
    backend = SimpleNamespace(
        faults=lambda: [],
        cycle=7,
        motor=SimpleNamespace(state="operation enabled"),
        counters={"tx_frames": 3},
        latch=SimpleNamespace(counts={"stall": 0}),
    )
    h = can_health(backend)
    assert h.level == OK and h.values["cycle"] == 7 and h.values["tx_frames"] == 3
    assert h.values["latched_stall"] == 0
    backend.faults = lambda: [fault]
    h = can_health(backend)
    assert h.level == ERROR and h.values["fault_codes"] == "stall" and "until ~/reset" in h.message


def test_health_status_is_the_diagnostic_status():
    s = health_status("bam_driver: state", Health({"a": 1.5, "b": True}, WARN, "careful"))
    assert s.level == DiagnosticStatus.WARN and s.message == "careful" and s.hardware_id == "bam"
    assert {kv.key: kv.value for kv in s.values} == {"a": "1.5", "b": "true"}
    s = health_status("x: y", Health({}))
    assert s.level == DiagnosticStatus.OK and s.message == "OK"
