"""Cross-process: the simulated firmware in its own process behind python-can-remote servers
bound to 127.0.0.1, the host (DriverCore + CanBackend) in another; kill the host and the
simulated brake board and motor reach 0 within their watchdogs, counted in firmware cycles."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import can
import pytest
from ros_helpers import wait_for

from bam_driver.can.frame_map import load_can_map
from bam_sim.firmware.control import control_request, parse_events
from bam_sim.firmware.loopback import free_loopback_ports

HERE = Path(__file__).resolve().parent
CAN_MAP = HERE.parents[1] / "config" / "can_map.yaml"


@pytest.mark.slow
def test_kill_host_device_watchdogs_reach_zero(launch) -> None:
    cmap = load_can_map(CAN_MAP)
    wd = int(cmap.devices["brake_board"]["watchdog_cycles"])
    hb_timeout = int(cmap.devices["motor"]["heartbeat_timeout_cycles"])
    port = free_loopback_ports(2)
    fw = launch(
        [
            sys.executable,
            "-m",
            "bam_sim.firmware.cli",
            "--port",
            str(port),
            "--no-operator",
            "--host",
            "127.0.0.1",
        ],
        name="sim_firmware",
    )
    fw.wait_for_output(r'"event": "ready"', timeout=30)
    host = launch.python(HERE / "remote_host.py", str(port), name="host")
    host.wait_for_output("HOST RUNNING", timeout=60)
    observer = can.Bus(interface="remote", channel=f"ws://127.0.0.1:{port}/")
    try:
        host.popen.send_signal(signal.SIGKILL)
        host.popen.wait(10)
        mark = len(fw.output())

        def after_kill() -> list[dict]:
            return parse_events(fw.output()[mark:])

        wait_for(
            lambda: (
                {"brake_watchdog", "heartbeat_consumer_timeout"}
                <= {e["event"] for e in after_kill()}
            ),
            30,
            0.05,
            lambda: f"both watchdogs in the firmware's events: {after_kill()}",
        )
        evs = after_kill()
        brake = [e for e in evs if e["event"] == "brake_watchdog"][-1]
        assert brake["cycle"] - brake["last_command_cycle"] <= wd + 1
        assert not any(
            e["event"] == "brake_watchdog_cleared" for e in evs if e["cycle"] > brake["cycle"]
        )
        hb = [e for e in evs if e["event"] == "heartbeat_consumer_timeout"][-1]
        assert hb["cycle"] - hb["last_host_heartbeat_cycle"] <= hb_timeout + 1
        assert any(e["event"] == "drive_fault" and e["emcy"] == "0x8130" for e in evs)
        # on the bus: measured coil currents 0 A, and the drive's EMCY was sent
        status_id = cmap.frame("brake_status").id
        seen = None
        t_end = time.monotonic() + 1.0  # drain what was queued before the kill; keep the newest
        while time.monotonic() < t_end:
            msg = observer.recv(0.2)
            if msg is not None and msg.arbitration_id == status_id and len(msg.data) == 8:
                seen = bytes(msg.data)
        assert seen is not None and seen[:6] == bytes(6) and seen[7] & 1, seen
    finally:
        observer.shutdown()


def _host_bus(transport: str, port: int, kwargs: dict) -> can.BusABC:
    """The host's end of a ``sim_firmware --transport TRANSPORT`` channel on 127.0.0.1:port."""
    if transport == "socketcand":
        return can.Bus(
            interface="socketcand", host="127.0.0.1", port=port, channel=kwargs["channel"]
        )
    return can.Bus(interface="remote", channel=f"ws://127.0.0.1:{port}/")


@pytest.mark.slow
@pytest.mark.parametrize("transport", ["remote", "socketcand"])
def test_sync_clocked_firmware_in_its_own_process_reads_like_sim_backend(
    launch, transport: str
) -> None:
    """``sim_firmware --sync-clocked`` in its own process, the host in this one with the
    backend in lockstep, over python-can-remote or the socketcand protocol (python-can's
    client) on 127.0.0.1 with the lab map (no relaxed timing: in lockstep nothing is late):
    for the same seed and commands, every sample equals SimBackend's (encoder counts exactly,
    wrench to the frames' resolution), however slowly either process runs."""
    import numpy as np
    from can_rig import NO_GUARD
    from test_equivalence import MOTOR_LSB_NM, _command

    from bam_driver.can.backend import CanBackend
    from bam_driver.driver_core import DriverCore
    from bam_sim.backend import SimBackend
    from bam_sim.params import load_sim_params

    seed = 3
    cmap = load_can_map(CAN_MAP)
    port = free_loopback_ports(3)
    control_port = port + 2
    fw = launch(
        [
            sys.executable,
            "-m",
            "bam_sim.firmware.cli",
            "--port",
            str(port),
            "--host",
            "127.0.0.1",
            "--sync-clocked",
            "--seed",
            str(seed),
            "--transport",
            transport,
            "--control-port",
            str(control_port),
        ],
        name="sim_firmware",
    )
    fw.wait_for_output(r'"event": "ready"', timeout=30)
    ports = {"main": port, "ft": port + 1}
    backend = CanBackend.from_config(
        CAN_MAP,
        lockstep=True,
        reply_timeout_s=10.0,
        bus_factory=lambda name, kw: _host_bus(transport, ports[name], kw),
    )
    host = DriverCore(backend, NO_GUARD)
    ref = DriverCore(SimBackend(load_sim_params(), seed, operator_enabled=True), NO_GUARD)
    cpu = np.array(cmap.devices["encoders"]["counts_per_unit"])
    n = 1500
    try:
        worst_counts = worst_force = 0.0
        for i in range(n):
            cmd = _command(i)
            now = (i + 1) * 1_000_000
            a = host.cycle(now, cmd)
            b = ref.cycle(now, cmd)
            assert not a.fault, (i, a.fault)
            worst_counts = max(worst_counts, float(np.max(np.abs(a.position - b.position) * cpu)))
            worst_force = max(worst_force, float(np.max(np.abs(a.force - b.force))))
            assert abs(a.currents[3] - b.currents[3]) <= 0.5 * MOTOR_LSB_NM / 0.0401 + 1e-9
        assert worst_counts < 1e-6
        assert worst_force < 1e-9
        assert backend.counters["sync_timeouts"] == 0
        assert backend.counters["rx_frames"] >= 3 * n  # encoders, TPDO, ATI pair per cycle
    finally:
        host.close()  # its safe command is one more cycle (SYNC)
    # that SYNC may still be in flight (socketcand closes at once): let it land before SIGINT
    wait_for(
        lambda: control_request(control_port, {"op": "status"})["cycle"] >= backend.cycle,
        5.0,
        0.01,
        "the host's last SYNC at the firmware",
    )
    fw.stop()
    stopped = [e for e in parse_events(fw.output()) if e["event"] == "stopped"]
    assert stopped and stopped[-1]["cycle"] == backend.cycle  # one firmware cycle per SYNC
