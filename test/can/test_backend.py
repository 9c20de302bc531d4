"""CanBackend construction and bookkeeping."""

from __future__ import annotations

import logging
from typing import Any

import can
import pytest
from can_rig import CAN_MAP, Rig

from bam_driver.backends import Backend
from bam_driver.can.backend import CanBackend
from bam_driver.can.frame_map import load_can_map
from bam_sim.firmware.device import SimulatedFirmware


def test_from_config_with_the_map_channels_and_a_factory() -> None:
    made: list[tuple[str, dict[str, Any]]] = []

    def factory(name: str, kwargs: Any) -> can.BusABC:
        made.append((name, dict(kwargs)))
        return can.Bus(interface="virtual", channel=f"fc-{name}")

    be = CanBackend.from_config(CAN_MAP, bus_factory=factory)
    assert isinstance(be, Backend)
    assert [m[0] for m in made] == ["main", "ft"]
    assert made[0][1]["interface"] == "virtual"
    fw_buses = {n: can.Bus(interface="virtual", channel=f"fc-{n}") for n in be.cmap.channels}
    fw = SimulatedFirmware(be.cmap, fw_buses, seed=0)
    t = [0]
    be.clock_ns = lambda: t[0]
    be.on_advance = fw.step
    for _ in range(10):
        t[0] += 1_000_000
        be.apply([0.0, 0.0, 0.0, 0.0])
        be.advance(0.001)
        sample = be.read()
    assert sample.position[2] == pytest.approx(0.76, abs=1e-5)
    be.close()
    assert all(b._is_shutdown for b in be.buses.values())  # own buses closed
    for b in fw_buses.values():
        b.shutdown()


def test_default_factory_and_fault_overrides() -> None:
    be = CanBackend.from_config(CAN_MAP, fault_overrides={"stall_cycles": 50})
    try:
        assert be.limits["stall_cycles"] == 50
        assert {b.channel_info for b in be.buses.values()}
    finally:
        be.close()


def test_unknown_ids_are_logged_rate_limited(caplog: pytest.LogCaptureFixture) -> None:
    r = Rig(seed=0, unknown_ids_per_window=10_000, log_every=100)
    try:
        caplog.set_level(logging.WARNING, logger="bam_driver.can")
        r.run(5)
        for _ in range(5):  # 50 per cycle: below the babble limit of 64 frames per cycle
            r.fw.unknown_ids(50)
            r.step()
        assert r.backend.counters["unknown_ids"] == 250
        logged = [m for m in caplog.messages if "unknown CAN id" in m]
        assert len(logged) == 3  # 1st, 100th, 200th
        assert not r.core.fault
    finally:
        r.close()


def test_a_bus_that_cannot_be_opened_is_one_line_and_closes_the_others() -> None:
    import errno

    from bam_driver.can.buses import CanBusError
    from bam_msgs_py.names import StartupError

    opened: list[can.BusABC] = []

    def factory(name: str, kwargs: Any) -> can.BusABC:
        if name == "ft":
            raise OSError(errno.ENODEV, "No such device")
        opened.append(can.Bus(interface="virtual", channel=f"open-{name}"))
        return opened[-1]

    with pytest.raises(CanBusError) as info:
        CanBackend.from_config(CAN_MAP, bus_factory=factory)
    assert isinstance(info.value, StartupError) and info.value.channel == "ft"
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(
        "cannot open CAN channel ft (interface virtual, channel bam_ft): [Errno 19] No such device;"
    ), message
    assert "ip link set can0 up" in message  # what to do about it
    assert opened and opened[0]._is_shutdown  # the main bus is not left open


def test_the_driver_names_the_bus_with_its_overrides() -> None:
    from bam_driver.can.backend import from_node_settings
    from bam_driver.can.buses import CanBusError
    from bam_driver.node_settings import DriverNodeSettings

    settings = DriverNodeSettings(
        backend="can", can_map=str(CAN_MAP), can_interface="no_such_interface"
    )
    with pytest.raises(CanBusError, match=r"channel main \(interface no_such_interface, channel "):
        from_node_settings(settings)


def test_missing_bus_is_refused() -> None:
    with pytest.raises(ValueError, match="no bus"):
        CanBackend(load_can_map(CAN_MAP), {})


def test_socketcand_channel_url_expands_to_python_can_kwargs() -> None:
    import pytest

    from bam_driver.can.buses import expand_channel

    kw = expand_channel(
        {
            "interface": "remote",
            "channel": "socketcand://127.0.0.1:54721/bam_main",
            "bitrate": 1000000,
        }
    )
    assert kw == {
        "interface": "socketcand",
        "host": "127.0.0.1",
        "port": 54721,
        "channel": "bam_main",
        "bitrate": 1000000,
    }
    assert expand_channel({"interface": "socketcan", "channel": "can0"}) == {
        "interface": "socketcan",
        "channel": "can0",
    }
    for bad in (
        "socketcand://127.0.0.1/bam_main",
        "socketcand://127.0.0.1:5/",
        "socketcand://:5/x",
    ):
        with pytest.raises(ValueError, match="socketcand://HOST:PORT/CHANNEL"):
            expand_channel({"channel": bad})
