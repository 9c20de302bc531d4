"""Frame map loader: the shipped map is valid, its bus loads, and every loader error."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml
from can_rig import CAN_MAP

from bam_driver.can.ati import AtiMini45
from bam_driver.can.brake_board import BrakeBoard
from bam_driver.can.faulhaber import FaulhaberDrive
from bam_driver.can.frame_map import (
    CanMapError,
    canopen_cob_ids,
    frame_bits_worst_case,
    load_can_map,
    parse_can_map,
)


def _frame(d: dict[str, Any], name: str) -> dict[str, Any]:
    return next(f for f in d["frames"] if f["name"] == name)


def test_shipped_map_loads_and_bus_load_is_below_60_percent() -> None:
    cmap = load_can_map(CAN_MAP)
    loads = cmap.bus_loads()
    assert loads["main"] == pytest.approx(0.5755, abs=1e-4)
    assert loads["ft"] == pytest.approx(0.305, abs=1e-4)
    assert all(v <= 0.60 for v in loads.values())


def test_worst_case_frame_bits() -> None:
    assert frame_bits_worst_case(0) == 55
    assert frame_bits_worst_case(8) == 135
    assert frame_bits_worst_case(4) == 95


def test_cob_ids() -> None:
    cob = canopen_cob_ids([1])
    assert cob[0x181] == "TPDO1 of node 1" and cob[0x701] == "heartbeat of node 1"
    assert 0x080 in cob and 0x000 in cob


MUTATIONS = [
    ("not a legal 11-bit", lambda d: _frame(d, "brake_cmd").update(id=0x800)),
    (
        "already used",
        lambda d: d["frames"].append(
            copy.deepcopy(_frame(d, "brake_cmd")) | {"name": "brake_cmd2"}
        ),
    ),
    ("field widths add up", lambda d: _frame(d, "brake_cmd").update(length=8)),
    ("safe value", lambda d: _frame(d, "brake_cmd")["fields"][0].update(safe=0.9)),
    ("not representable", lambda d: _frame(d, "brake_cmd")["fields"][0].update(range=[0, 9.0])),
    ("collides with the CANopen", lambda d: _frame(d, "brake_cmd").update(id=0x581)),
    ("collides with the CANopen", lambda d: _frame(d, "encoders").update(id=0x77F + 0x000)),
    ("marked canopen", lambda d: _frame(d, "motor_tpdo1").update(id=0x190)),
    ("bus load", lambda d: d.update(max_bus_load=0.5)),
    (
        "bus load",
        lambda d: (
            _frame(d, "brake_status").update(period_cycles=1)
            or _frame(d, "encoders").update(
                length=8, fields=_frame(d, "encoders")["fields"] + [{"name": "pad", "type": "u8"}]
            )
        ),
    ),
    ("channel", lambda d: _frame(d, "encoders").update(channel="nope")),
    ("direction", lambda d: _frame(d, "encoders").update(direction="both")),
    ("type must be", lambda d: _frame(d, "encoders")["fields"][0].update(type="u12")),
    ("unknown key", lambda d: _frame(d, "encoders").update(colour="red")),
    ("unknown top-level", lambda d: d.update(extra=1)),
    ("byte_order", lambda d: _frame(d, "encoders").update(byte_order="middle")),
    ("duplicate field", lambda d: _frame(d, "brake_cmd")["fields"][1].update(name="current_yaw")),
]


@pytest.mark.parametrize(
    ("message", "mutate"), MUTATIONS, ids=[f"{m}-{i}" for i, (m, _) in enumerate(MUTATIONS)]
)
def test_loader_errors(doc: dict[str, Any], message: str, mutate: Any) -> None:
    d = copy.deepcopy(doc)
    mutate(d)
    with pytest.raises(CanMapError, match=message):
        parse_can_map(d)


DEVICE_MUTATIONS = [
    (AtiMini45, "base_id", lambda d: d["devices"]["ati"].update(base_id=0x3D)),
    (
        AtiMini45,
        "singular",
        lambda d: d["devices"]["ati"].update(calibration_matrix=[[0.0] * 6] * 6),
    ),
    (AtiMini45, "6x6", lambda d: d["devices"]["ati"].update(calibration_matrix=[[1.0] * 5] * 6)),
    (
        BrakeBoard,
        "exceeds",
        lambda d: _frame(d, "brake_cmd")["fields"][2].update(range=[0.0, 0.3]),
    ),
    (FaulhaberDrive, "COB-ID", lambda d: d["devices"]["motor"].update(node_id=2)),
    (
        FaulhaberDrive,
        "CiA 402",
        lambda d: _frame(d, "motor_tpdo1")["fields"][1].update(type="u16", range=[0.0, 0.2]),
    ),
]


@pytest.mark.parametrize(
    ("cls", "message", "mutate"), DEVICE_MUTATIONS, ids=[m for _, m, _ in DEVICE_MUTATIONS]
)
def test_device_section_errors(doc: dict[str, Any], cls: Any, message: str, mutate: Any) -> None:
    d = copy.deepcopy(doc)
    mutate(d)
    with pytest.raises(CanMapError, match=message):
        cls(parse_can_map(d), lambda *a: None)


def test_error_names_the_file(tmp_path: Any, doc: dict[str, Any]) -> None:
    d = copy.deepcopy(doc)
    d["max_bus_load"] = 0.4
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(CanMapError, match=r"m\.yaml: channel 'main'.*57\.[0-9] %"):
        load_can_map(p)
