"""Each injected fault reaches its state within k host cycles (fake clock; cycles, never ms),
and from then on the safe command reaches the simulated device every cycle."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import can
import pytest
from can_rig import Rig

from bam_driver.brake_lut import BrakeLut
from bam_driver.can.faulhaber import Cia402State
from bam_driver.can.faults import CanFaultError, FaultCode

LIVE = (0.4, 0.2, 0.1, 143 * 7e-5)  # brakes N*m, motor N*m (exactly representable)


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig(seed=1)
    r.run(30, LIVE)  # NMT start + CiA 402 enable sequence + filled checks
    assert not r.core.fault, r.backend.faults()
    assert r.fw.state == Cia402State.ENABLED
    # the driver's table turned the torques into currents (0.1 mA frame LSB)
    assert r.fw.setpoints_a == pytest.approx([BrakeLut().current(t) for t in LIVE[:3]], abs=0.5e-4)
    yield r
    r.close()


def _has(code: FaultCode) -> Callable[[Rig], bool]:
    return lambda r: code in r.backend.latch.codes()


CASES: list[tuple[str, Callable[[Rig], Any], FaultCode, int]] = [
    # (name, inject, expected state, k cycles)
    ("drop encoders", lambda r: r.fw.drop("encoders", 10), FaultCode.STALE, 3 + 1),
    ("drop brake_status", lambda r: r.fw.drop("brake_status", 10), FaultCode.STALE, 6 + 2),
    ("drop tpdo", lambda r: r.fw.drop("motor_tpdo1", 10), FaultCode.STALE, 5 + 1),
    ("drop ati reply0", lambda r: r.fw.drop("ati_reply0", 1), FaultCode.REORDERED, 1),
    (
        "drop ati pairs",
        lambda r: (r.fw.drop("ati_reply0", 10), r.fw.drop("ati_reply1", 10)),
        FaultCode.STALE,
        3 + 1,
    ),
    ("delay encoders", lambda r: r.fw.delay("encoders", 2), FaultCode.REORDERED, 3),
    ("delay brake_status", lambda r: r.fw.delay("brake_status", 3), FaultCode.REORDERED, 6),
    ("duplicate encoders", lambda r: r.fw.duplicate("encoders"), FaultCode.DUPLICATE, 1),
    ("duplicate brake_status", lambda r: r.fw.duplicate("brake_status"), FaultCode.DUPLICATE, 2),
    ("duplicate ati reply0", lambda r: r.fw.duplicate("ati_reply0"), FaultCode.DUPLICATE, 1),
    ("duplicate ati reply1", lambda r: r.fw.duplicate("ati_reply1"), FaultCode.DUPLICATE, 1),
    ("short encoders", lambda r: r.fw.corrupt_length("encoders", 5), FaultCode.WRONG_LENGTH, 1),
    ("long tpdo", lambda r: r.fw.corrupt_length("motor_tpdo1", 8), FaultCode.WRONG_LENGTH, 1),
    ("short ati", lambda r: r.fw.corrupt_length("ati_reply1", 2), FaultCode.WRONG_LENGTH, 1),
    ("freeze encoders", lambda r: r.fw.freeze("encoders", 5), FaultCode.FROZEN, 1),
    ("freeze brake_status", lambda r: r.fw.freeze("brake_status", 5), FaultCode.FROZEN, 2),
    ("jump linear", lambda r: r.fw.jump(2, 5000), FaultCode.OUT_OF_RANGE, 1),
    (
        "jump pitch out of range",
        lambda r: (
            r.backend.encoders.cfg.position_range.__setitem__(1, (-0.1, 0.1)),
            r.fw.jump(1, 1900),
        ),
        FaultCode.OUT_OF_RANGE,
        1,
    ),
    ("saturate", lambda r: r.fw.saturate(1), FaultCode.FT_SATURATED, 1),
    ("emcy", lambda r: r.fw.emcy(0x2310), FaultCode.EMCY, 1),
    ("emcy drive fault", lambda r: r.fw.emcy(0x2310), FaultCode.DRIVE_FAULT, 2),
    ("stop heartbeat", lambda r: r.fw.stop_heartbeat(), FaultCode.HEARTBEAT_LOST, 30 + 10 + 1),
    ("bus off", lambda r: r.fw.bus_off("main"), FaultCode.BUS_OFF, 1),
    ("bus off ft", lambda r: r.fw.bus_off("ft"), FaultCode.BUS_OFF, 1),
    ("unknown ids", lambda r: r.fw.unknown_ids(11), FaultCode.UNKNOWN_ID, 1),
    ("babble", lambda r: r.fw.babble("main", 200, 1), FaultCode.BABBLE, 1),
]


@pytest.mark.parametrize(("name", "inject", "code", "k"), CASES, ids=[c[0] for c in CASES])
def test_injected_fault_reaches_state(
    rig: Rig, name: str, inject: Callable[[Rig], Any], code: FaultCode, k: int
) -> None:
    inject(rig)
    n = rig.cycles_until(_has(code), k, LIVE)
    assert n <= k
    assert rig.core.fault.startswith("CanFaultError")
    assert rig.frame.safe
    # the device gets the safe command (0 A, 0 N*m) from the next firmware cycle on, every cycle
    for _ in range(5):
        rig.step(LIVE)
        assert rig.fw.setpoints_a == [0.0, 0.0, 0.0]
        assert rig.fw.target_torque_nm == 0.0
        assert rig.frame.safe and rig.frame.fault


def test_one_unknown_id_is_counted_not_a_fault(rig: Rig) -> None:
    rig.fw.unknown_ids(3)
    rig.run(5, LIVE)
    assert not rig.core.fault
    assert rig.backend.counters["unknown_ids"] == 3


def test_loop_stall_is_a_fault(rig: Rig) -> None:
    rig.step(LIVE, dt_ns=5_000_000)  # exactly the limit: fine
    assert not rig.core.fault
    rig.step(LIVE, dt_ns=6_000_000)  # 6 periods > stall_cycles = 5
    assert FaultCode.LOOP_STALL in rig.backend.latch.codes()


def test_send_failure_is_a_fault(rig: Rig) -> None:
    bus = rig.host_buses["ft"]

    def fail(msg: can.Message, timeout: float | None = None) -> None:
        raise can.CanOperationError("tx buffer full")

    bus.send = fail  # type: ignore[method-assign]
    rig.step(LIVE)
    assert FaultCode.SEND_FAILED in rig.backend.latch.codes()
    assert rig.backend.counters["send_failures"] >= 1


def test_dlc_is_ignored_actual_length_counts(rig: Rig) -> None:
    spec = rig.cmap.frame("encoders")
    msg = can.Message(
        arbitration_id=spec.id, dlc=7, data=bytes(6), is_extended_id=False, check=False
    )
    rig.fw_buses["main"].send(msg)
    rig.step(LIVE)
    assert FaultCode.WRONG_LENGTH in rig.backend.latch.codes()


def test_bus_errors_beyond_rate_are_a_fault(rig: Rig) -> None:
    for _ in range(11):
        rig.fw_buses["main"].send(
            can.Message(arbitration_id=0x004, is_error_frame=True, data=bytes(8))
        )
    rig.step(LIVE)
    assert FaultCode.BUS_ERROR in rig.backend.latch.codes()


def test_read_raises_while_latched_and_reset_recovers(rig: Rig) -> None:
    rig.fw.duplicate("encoders")
    rig.step(LIVE)
    with pytest.raises(CanFaultError, match="duplicate encoders"):
        rig.backend.read()
    rig.backend.reset_faults()
    rig.core.reset_faults()
    rig.run(3, LIVE)
    assert not rig.core.fault and not rig.backend.faults()
    assert rig.fw.setpoints_a == pytest.approx(
        [BrakeLut().current(t) for t in LIVE[:3]], abs=0.5e-4
    )


def test_emcy_reset_reenables_the_drive(rig: Rig) -> None:
    rig.fw.emcy(0x2310)
    rig.run(3, LIVE)
    assert rig.fw.state == Cia402State.FAULT
    assert "0x2310" in rig.core.fault
    rig.backend.reset_faults()
    rig.core.reset_faults()
    n = rig.cycles_until(lambda r: r.fw.state == Cia402State.ENABLED, 10, LIVE)
    assert n <= 6
    rig.run(3, LIVE)
    assert not rig.core.fault
    assert rig.fw.target_torque_nm == pytest.approx(143 * 7e-5)


def test_firmware_watchdogs_count_firmware_cycles() -> None:
    """The host stops talking: the brake board reaches 0 A after watchdog_cycles and the
    drive's heartbeat consumer faults it (torque 0) after heartbeat_timeout_cycles."""
    r = Rig(seed=2)
    try:
        r.run(30, LIVE)
        assert r.fw.setpoints_a[0] > 0 and r.fw.state == Cia402State.ENABLED
        last = r.fw.cycle
        for _ in range(60):  # host silent: only the firmware runs
            r.fw.step(0.001)
        ev = {e["event"]: e for e in r.fw.events}
        wd = ev["brake_watchdog"]
        assert wd["cycle"] - last == 20 + 1  # first cycle with more than 20 silent cycles
        assert r.fw.setpoints_a == [0.0, 0.0, 0.0]
        hb = ev["heartbeat_consumer_timeout"]
        assert hb["cycle"] - hb["last_host_heartbeat_cycle"] == 30 + 1
        assert r.fw.state == Cia402State.FAULT and r.fw.target_torque_nm == 0.0
        assert r.sim.plant.motor_torque_nm == pytest.approx(0.0, abs=1e-9)
    finally:
        r.close()
