"""Start-up configuration (bam_driver.can.startup): the drive configured by SDO, the ATI
calibration read from the sensor, every failure a clear sticky ``startup`` fault without motor
output; the frames and the validation of the map's start-up entries."""

from __future__ import annotations

import copy
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from can_rig import CAN_MAP, NO_GUARD, Rig

from bam_driver.can import sdo
from bam_driver.can.backend import CanBackend
from bam_driver.can.faulhaber import Cia402State
from bam_driver.can.faults import FaultCode
from bam_driver.can.frame_map import CanMap, CanMapError, load_can_map, parse_can_map
from bam_driver.can.startup import CanStartupError
from bam_driver.can.startup_config import AtiStartupConfig, MotorStartupConfig
from bam_driver.driver_core import DriverCore
from bam_sim.firmware.configuration import SimulatedDriveOd
from bam_sim.firmware.device import SimulatedFirmware

LIVE = (0.4, 0.2, 0.1, 143 * 7e-5)  # brakes N*m, motor N*m


def startup_rig(
    inject: Callable[[SimulatedFirmware], Any] | None = None,
    cmap: CanMap | None = None,
    assume_configured: bool = False,
) -> Rig:
    """A Rig whose firmware starts unconfigured and whose backend runs the start-up on its
    first apply (as a ``from_config`` backend does)."""
    r = Rig(seed=0, cmap=cmap)
    r.fw = SimulatedFirmware(r.cmap, r.fw_buses, sim=r.sim, assume_configured=assume_configured)
    if inject is not None:
        inject(r.fw)
    r.backend = CanBackend(
        r.cmap, r.host_buses, clock_ns=r.clock, on_advance=r.fw.step, startup=True
    )
    r.core = DriverCore(r.backend, NO_GUARD)
    return r


def _map(d: dict[str, Any]) -> CanMap:
    return parse_can_map(d)


def _step(d: dict[str, Any], name: str) -> dict[str, Any]:
    return next(e for e in d["devices"]["motor"]["startup_sdo"] if e["name"] == name)


# --------------------------------------------------------------------------- success
def test_startup_configures_the_drive_and_reads_the_calibration() -> None:
    r = startup_rig()
    try:
        r.run(30, LIVE)
        assert not r.core.fault, r.backend.faults()
        od = r.fw.od
        assert od.mode == 10 and od.value(0x6061) == 10
        assert od.value(0x1016, 1) == (127 << 16) | 30  # host node 127, 30 cycles = 30 ms
        assert od.value(0x1006) == 1000 and od.value(0x1017) == 10 and od.value(0x6007) == 1
        assert r.fw.hb_timeout == 30 and r.fw.hb_period == 10
        # order: pre-operational, then the mode written before its display is checked
        kinds = [(k, i) for k, i, _, _ in od.log]
        assert kinds.index(("write", 0x6060)) < kinds.index(("read", 0x6061))
        info = r.backend.startup_info
        assert info["vendor_id"] == 0x147 and info["product_code"] == 5004
        assert info["rated_torque"] == 70 and info["ati_serial"] == "FT-SIM45"
        assert info["ati_firmware"] == "2.1.42"
        cfg = r.backend.ati.cfg
        assert np.array_equal(cfg.matrix, r.fw.ati.matrix)  # float32 round trip of 0.5 exact
        assert (cfg.counts_per_force, cfg.counts_per_torque) == (16.0, 500.0)
        assert r.fw.state == Cia402State.ENABLED
        assert r.fw.target_torque_nm == pytest.approx(LIVE[3])
        assert r.sim.plant.motor_torque_nm != 0.0
    finally:
        r.close()


def test_unconfigured_drive_gives_no_torque_without_the_startup() -> None:
    r = Rig(seed=0)
    r.fw = SimulatedFirmware(r.cmap, r.fw_buses, sim=r.sim, assume_configured=False)
    r.backend.on_advance = r.fw.step  # direct construction: no start-up
    try:
        r.run(30, LIVE)
        assert r.fw.od.mode == 0
        assert r.fw.state == Cia402State.SWITCHED_ON  # enable operation refused: not mode 10
        assert r.backend.motor.state == Cia402State.SWITCHED_ON  # so the host sends 0 N*m
        assert r.sim.plant.motor_torque_nm == 0.0
    finally:
        r.close()


def test_from_config_runs_the_startup_on_the_first_apply() -> None:
    import can

    be = CanBackend.from_config(
        CAN_MAP, bus_factory=lambda n, _kw: can.Bus(interface="virtual", channel=f"st-fc-{n}")
    )
    fw_buses = {n: can.Bus(interface="virtual", channel=f"st-fc-{n}") for n in be.cmap.channels}
    fw = SimulatedFirmware(be.cmap, fw_buses, seed=0, assume_configured=False)
    be.on_advance = fw.step
    t = [0]
    be.clock_ns = lambda: t[0]
    try:
        for _ in range(20):
            t[0] += 1_000_000
            be.apply([0.0, 0.0, 0.0, 0.0])
            be.advance(0.001)
            be.read()
        assert fw.od.mode == 10 and be.startup_info["device_type"] == 0x00020192
        # what the device sent during the SDO exchange was dropped, not read as cycle data
        assert be.counters["discarded_at_start"] > 0
        assert not be.faults()
    finally:
        be.close()
        for b in fw_buses.values():
            b.shutdown()


# --------------------------------------------------------------------------- failures
FAILURES: list[tuple[str, Callable[[SimulatedFirmware], Any], str, int | None]] = [
    # (id, injection, message, abort code)
    (
        "mode 10 refused",
        lambda fw: fw.sdo_abort(0x6060, 0x06090030),
        r"write modes_of_operation 0x6060:00: SDO abort 0x06090030 \(Value range of parameter "
        r"exceeded\)",
        0x06090030,
    ),
    (
        "mode 10 unsupported",
        lambda fw: fw.od.supported_modes.discard(10),
        r"SDO abort 0x06090030",
        0x06090030,
    ),
    (
        "display not 10",
        lambda fw: fw.sdo_value(0x6061, 0, 8),
        r"check modes_of_operation_display 0x6061:00 = 8, expected 10: the drive does not run "
        r"cyclic synchronous torque",
        None,
    ),
    (
        "unknown object",
        lambda fw: fw.sdo_abort(0x1000, 0x06020000),
        r"read device_type 0x1000:00: SDO abort 0x06020000 \(Object does not exist\)",
        0x06020000,
    ),
    (
        "consumer heartbeat timeout",
        lambda fw: fw.sdo_no_answer(0x1016),
        r"write consumer_heartbeat_time 0x1016:01: no SDO response from node 1 within 0.5 s",
        None,
    ),
    (
        "drive silent",
        lambda fw: fw.sdo_no_answer(),
        r"read device_type 0x1000:00: no SDO response",
        None,
    ),
    (
        "sdo response lost",
        lambda fw: fw.drop("motor_sdo_response", 1),
        r"read device_type 0x1000:00: no SDO response",
        None,
    ),
    (
        "rated torque",
        lambda fw: fw.sdo_value(0x6076, 0, 50),
        r"rated torque 0x6076 = 50 mN\*m gives 5e-05 N\*m per mille, the map's motor_rpdo1",
        None,
    ),
    (
        "ati row missing",
        lambda fw: fw.drop("ati_matrix_reply1", 1),
        r"start-up of ati: READ_MATRIX row 0 \(Fx\): no answer \(ati_matrix_reply1\)",
        None,
    ),
    (
        "ati wrong row",
        lambda fw: fw.ati_wrong_row(2, 0.01, entry=2),
        r"calibration_matrix row 2 \(Fz\) entry 2 \(sg2\): sensor 0.51, map 0.5",
        None,
    ),
    (
        "ati counts",
        lambda fw: setattr(fw.ati, "counts_per_force", 17.0),
        r"counts_per_force: sensor 17, map 16",
        None,
    ),
]


TRANSIENT = {"sdo response lost", "ati row missing"}
"""Failures from a one-off frame loss: the start-up run again by a reset succeeds."""


@pytest.mark.parametrize(
    ("inject", "message", "code", "transient"),
    [(*c[1:], c[0] in TRANSIENT) for c in FAILURES],
    ids=[c[0] for c in FAILURES],
)
def test_startup_failure_is_a_sticky_fault_without_motor_output(
    inject: Callable[[SimulatedFirmware], Any], message: str, code: int | None, transient: bool
) -> None:
    r = startup_rig(inject)
    try:
        r.run(20, LIVE)
        assert FaultCode.STARTUP in r.backend.latch.codes()
        fault = next(f for f in r.backend.faults() if f.code == FaultCode.STARTUP)
        assert fault.cycle == 0  # before the first cycle
        assert re.search(message, fault.detail), fault.detail
        assert "startup" in r.core.fault
        with pytest.raises(CanStartupError, match=message) as exc:
            r.backend.start()
        assert exc.value.abort_code == code
        # never motor output: the drive is not enabled and no torque reaches the plant
        assert r.fw.state != Cia402State.ENABLED
        assert r.sim.plant.motor_torque_nm == 0.0
        assert r.fw.target_torque_nm == 0.0
        # a reset runs the start-up again: a persisting cause keeps the fault (no output); a
        # one-off loss (the two drop cases) is gone, so the retry succeeds and the fault clears
        r.backend.reset_faults()
        r.core.reset_faults()
        r.run(5, LIVE)
        if transient:
            assert FaultCode.STARTUP not in r.backend.latch.codes()
            assert r.backend.startup_error is None
        else:
            assert FaultCode.STARTUP in r.backend.latch.codes()
            assert r.sim.plant.motor_torque_nm == 0.0
    finally:
        r.close()


def test_reset_retries_the_startup_once_the_drive_answers() -> None:
    """The drive silent at start-up (powered on late): sticky fault, safe frames; once it
    answers, ~/reset (reset_faults) runs the start-up again, the drive is configured and
    enabled by the cyclic controlword, and the motor command reaches the plant."""
    r = startup_rig(lambda fw: fw.sdo_no_answer())
    try:
        r.run(20, LIVE)
        assert FaultCode.STARTUP in r.backend.latch.codes()
        assert r.fw.od.mode != 10 and r.sim.plant.motor_torque_nm == 0.0
        r.fw.od.silent_all = False  # the drive comes up
        r.backend.reset_faults()
        r.core.reset_faults()
        assert r.backend.startup_error is None and r.fw.od.mode == 10
        r.cycles_until(lambda rig: rig.fw.state == Cia402State.ENABLED, 200, LIVE)
        r.run(50, LIVE)
        assert not r.backend.faults(), r.backend.faults()
        assert r.fw.target_torque_nm != 0.0
    finally:
        r.close()


def test_write_to_a_read_only_object_is_refused(doc: dict[str, Any]) -> None:
    doc["devices"]["motor"]["startup_sdo"].append(
        {"name": "statusword", "index": 0x6041, "type": "u16", "access": "write", "value": 0}
    )
    r = startup_rig(cmap=_map(doc))
    try:
        r.run(3, LIVE)
        with pytest.raises(
            CanStartupError,
            match=r"statusword 0x6041:00: SDO abort 0x06010002 "
            r"\(Attempt to write a read only object\)",
        ):
            r.backend.start()
        assert r.sim.plant.motor_torque_nm == 0.0
    finally:
        r.close()


def test_simulated_od_aborts() -> None:
    od = SimulatedDriveOd(load_can_map(CAN_MAP), assume_configured=False)

    def code(frame: bytes) -> int:
        rep = sdo.decode_response(od.handle(frame) or b"")
        assert rep.kind == "abort"
        return rep.abort_code

    assert code(sdo.upload_request(0x2000, 0)) == 0x06020000  # unknown index
    assert code(sdo.upload_request(0x1018, 9)) == 0x06090011  # unknown subindex
    assert code(sdo.download_request(0x6041, 0, b"\0\0")) == 0x06010002  # read-only
    assert code(sdo.download_request(0x6060, 0, b"\x0a\0")) == 0x06070010  # wrong length
    assert code(sdo.download_request(0x6060, 0, b"\x63")) == 0x06090030  # mode 99
    rep = sdo.decode_response(od.handle(sdo.download_request(0x6060, 0, b"\x0a")) or b"")
    assert rep.kind == "download" and od.mode == 10


# --------------------------------------------------------------------------- options
def test_rated_torque_scale_from_the_drive(doc: dict[str, Any]) -> None:
    doc["devices"]["motor"]["rated_torque_use"] = "scale"
    r = startup_rig(inject=lambda fw: fw.sdo_value(0x6076, 0, 80), cmap=_map(doc))
    try:
        r.run(2)
        assert not r.backend.faults()
        assert r.backend.motor.rpdo.spec.fields[1].scale == pytest.approx(8e-5)
        assert r.backend.motor.tpdo.spec.fields[1].scale == pytest.approx(8e-5)
    finally:
        r.close()


def test_calibration_from_the_config_reads_nothing_from_the_sensor(doc: dict[str, Any]) -> None:
    doc["devices"]["ati"]["calibration_source"] = "config"
    r = startup_rig(inject=lambda fw: fw.ati_wrong_row(0, 1.0), cmap=_map(doc))
    try:
        r.run(10)
        assert not r.backend.faults()
        assert "ati_serial" not in r.backend.startup_info
        assert r.backend.ati.cfg.matrix[0, 0] == 0.5
    finally:
        r.close()


def test_calibration_from_the_sensor_without_map_values(doc: dict[str, Any]) -> None:
    host = copy.deepcopy(doc)
    for k in ("calibration_matrix", "counts_per_force", "counts_per_torque"):
        del host["devices"]["ati"][k]
    r = startup_rig()  # the firmware keeps its own (the map's) calibration
    r.backend = CanBackend(
        _map(host), r.host_buses, clock_ns=r.clock, on_advance=r.fw.step, startup=True
    )
    assert not r.backend.ati.cfg.calibrated
    r.core = DriverCore(r.backend, NO_GUARD)
    try:
        r.run(10)
        assert not r.backend.faults()
        assert np.array_equal(r.backend.ati.cfg.matrix, r.fw.ati.matrix)
    finally:
        r.close()


def test_no_calibration_is_a_fault_not_a_wrench(doc: dict[str, Any]) -> None:
    for k in ("calibration_matrix", "counts_per_force", "counts_per_torque"):
        del doc["devices"]["ati"][k]
    r = Rig(seed=0)
    r.backend = CanBackend(_map(doc), r.host_buses, clock_ns=r.clock, on_advance=r.fw.step)
    r.core = DriverCore(r.backend, NO_GUARD)
    try:
        r.run(3)
        assert FaultCode.STARTUP in r.backend.latch.codes()
    finally:
        r.close()


# --------------------------------------------------------------------------- SDO frames
def test_expedited_sdo_frames_follow_cia301() -> None:
    assert sdo.upload_request(0x1018, 1) == bytes([0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0])
    assert sdo.download_request(0x6060, 0, b"\x0a") == bytes([0x2F, 0x60, 0x60, 0, 0x0A, 0, 0, 0])
    assert sdo.download_request(0x1017, 0, sdo.pack_value(10, "u16"))[0] == 0x2B
    assert sdo.download_request(0x1016, 1, sdo.pack_value(0x7F001E, "u32"))[0] == 0x23
    rep = sdo.decode_response(sdo.upload_response(0x1000, 0, sdo.pack_value(0x20192, "u32")))
    assert rep.kind == "upload" and sdo.unpack_value(rep.data, "u32") == 0x20192
    rep = sdo.decode_response(sdo.abort_frame(0x6060, 0, 0x06090030))
    assert rep.kind == "abort" and rep.abort_code == 0x06090030
    assert sdo.abort_meaning(0x06020000) == "Object does not exist"
    with pytest.raises(ValueError, match="segmented"):
        sdo.decode_response(bytes([0x41, 0, 0x10, 0, 20, 0, 0, 0]))


# --------------------------------------------------------------------------- the map
def test_startup_frames_are_not_in_the_bus_load(doc: dict[str, Any]) -> None:
    cmap = load_can_map(CAN_MAP)
    assert sum(1 for f in cmap.frames.values() if f.startup) == 12
    assert cmap.bus_loads()["main"] == pytest.approx(0.5755, abs=1e-4)
    assert cmap.bus_loads()["ft"] == pytest.approx(0.305, abs=1e-4)
    fr = next(f for f in doc["frames"] if f["name"] == "ati_read_matrix")
    fr["period_cycles"] = 1
    with pytest.raises(CanMapError, match="a start-up frame is not cyclic"):
        parse_can_map(doc)


def _drop_frame(name: str) -> Callable[[dict[str, Any]], None]:
    return lambda d: d.update(frames=[f for f in d["frames"] if f["name"] != name])


STARTUP_MUTATIONS: list[tuple[str, Callable[[dict[str, Any]], Any]]] = [
    (
        r"startup_sdo\[0\] \(device_type\): unknown key\(s\) \['colour'\]",
        lambda d: _step(d, "device_type").update(colour="red"),
    ),
    (
        r"\(device_type\)\.index: an object index",
        lambda d: _step(d, "device_type").update(index=0x10000),
    ),
    (r"\(vendor_id\)\.subindex: 0..255", lambda d: _step(d, "vendor_id").update(subindex=300)),
    (r"\(device_type\)\.type: one of", lambda d: _step(d, "device_type").update(type="f32")),
    (
        r"\(device_type\)\.access: read, write or check",
        lambda d: _step(d, "device_type").update(access="poke"),
    ),
    (
        r"\(modes_of_operation\): access write needs a value",
        lambda d: _step(d, "modes_of_operation").pop("value"),
    ),
    (
        r"\(modes_of_operation\)\.value: 300 does not fit i8",
        lambda d: _step(d, "modes_of_operation").update(value=300),
    ),
    (
        r"\.value: an integer or one of",
        lambda d: _step(d, "producer_heartbeat_time").update(value="heartbeat"),
    ),
    (
        r"\(device_type\): access read takes no value",
        lambda d: _step(d, "device_type").update(value=1),
    ),
    (
        r"use: rated_torque needs access: read",
        lambda d: _step(d, "rated_torque").update(access="write", value=70),
    ),
    (
        r"rated_torque_use: scale needs a startup_sdo entry",
        lambda d: (
            d["devices"]["motor"].update(rated_torque_use="scale"),
            _step(d, "rated_torque").pop("use"),
        ),
    ),
    (
        r"rated_torque_use: check or scale",
        lambda d: d["devices"]["motor"].update(rated_torque_use="maybe"),
    ),
    (
        r"consumer_heartbeat is not a whole number",
        lambda d: d.update(rate_hz=800.0),
    ),  # 30 cycles = 37.5 ms
    (r"startup_sdo needs frame 'motor_sdo_request'", _drop_frame("motor_sdo_request")),
    (
        r"frame 'motor_sdo_response': must be id 0x581",
        lambda d: next(f for f in d["frames"] if f["name"] == "motor_sdo_response").update(
            startup=False
        ),
    ),
    (r"sdo_timeout_s: must be > 0", lambda d: d["devices"]["motor"].update(sdo_timeout_s=0)),
    (r"startup_sdo: expected a list", lambda d: d["devices"]["motor"].update(startup_sdo={})),
]


@pytest.mark.parametrize(
    ("message", "mutate"),
    STARTUP_MUTATIONS,
    ids=[f"motor-{i}" for i in range(len(STARTUP_MUTATIONS))],
)
def test_startup_sdo_validation(doc: dict[str, Any], message: str, mutate: Any) -> None:
    mutate(doc)
    with pytest.raises(CanMapError, match=message):
        MotorStartupConfig(parse_can_map(doc))


ATI_MUTATIONS: list[tuple[str, Callable[[dict[str, Any]], Any]]] = [
    (
        r"calibration_source: sensor or config",
        lambda d: d["devices"]["ati"].update(calibration_source="eeprom"),
    ),
    (r"needed together", lambda d: d["devices"]["ati"].pop("counts_per_torque")),
    (r"needs frame 'ati_read_countsperu'", _drop_frame("ati_read_countsperu")),
    (
        r"frame 'ati_matrix_reply2': must be id 0x3E4",
        lambda d: next(f for f in d["frames"] if f["name"] == "ati_matrix_reply2").update(id=0x3E6),
    ),
    (r"needs frame 'ati_firmware_reply'", _drop_frame("ati_firmware_reply")),
    (r"read_timeout_s: must be > 0", lambda d: d["devices"]["ati"].update(read_timeout_s=-1)),
]


@pytest.mark.parametrize(
    ("message", "mutate"), ATI_MUTATIONS, ids=[f"ati-{i}" for i in range(len(ATI_MUTATIONS))]
)
def test_ati_startup_validation(doc: dict[str, Any], message: str, mutate: Any) -> None:
    mutate(doc)
    with pytest.raises(CanMapError, match=message):
        AtiStartupConfig(parse_can_map(doc))


def test_backend_construction_validates_the_startup_entries(doc: dict[str, Any]) -> None:
    _step(doc, "device_type").update(type="u64")
    r = Rig(seed=0)
    try:
        with pytest.raises(CanMapError, match=r"device_type\)\.type"):
            CanBackend(parse_can_map(doc), r.host_buses)
    finally:
        r.close()
