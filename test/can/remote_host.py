"""Host side for the cross-process test: DriverCore + CanBackend over python-can-remote on
127.0.0.1 (ports PORT, PORT+1 for channels main, ft), commanding brakes and motor at ~1 kHz
until killed. Faults are reset every cycle so the live command keeps flowing (the test is
about the device's watchdogs once the host dies)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import can

from bam_driver.can.backend import CanBackend
from bam_driver.driver_core import DriverCore

CAN_MAP = Path(__file__).resolve().parents[2] / "config" / "can_map.yaml"
LIVE = [1.0, 0.5, 0.25, 286 * 7e-5]


def main() -> None:
    port = int(sys.argv[1])
    ports = {"main": port, "ft": port + 1}

    def factory(name: str, kwargs: Any) -> can.BusABC:
        return can.Bus(interface="remote", channel=f"ws://127.0.0.1:{ports[name]}/")

    backend = CanBackend.from_config(
        CAN_MAP, bus_factory=factory, fault_overrides={"stall_cycles": 10**9}
    )
    core = DriverCore(backend)
    said = False
    nxt = time.monotonic()
    while True:
        if backend.faults() or core.fault:
            backend.reset_faults()
            core.reset_faults()
        now = time.monotonic_ns()
        frame = core.cycle(now, LIVE)
        if not said and backend.motor.state == "operation_enabled" and frame.currents[0] > 0.2:
            print("HOST RUNNING", flush=True)
            said = True
        nxt += 0.001
        d = nxt - time.monotonic()
        if d > 0:
            time.sleep(d)
        else:
            nxt = time.monotonic()


if __name__ == "__main__":
    main()
