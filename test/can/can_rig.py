"""Test rig: DriverCore + CanBackend + SimulatedFirmware on private python-can ``virtual``
channels, stepped with a fake clock (1 ms per cycle; never wall time)."""

from __future__ import annotations

import uuid
from dataclasses import replace
from pathlib import Path
from typing import Any

import can

from bam_driver.can.backend import CanBackend
from bam_driver.can.frame_map import CanMap, load_can_map
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.passivity_guard import GuardParams
from bam_sim.backend import SimBackend
from bam_sim.firmware.device import SimulatedFirmware
from bam_sim.params import load_sim_params

REPO = Path(__file__).resolve().parents[2]
CAN_MAP = REPO / "config" / "can_map.yaml"


class FakeClock:
    """Monotonic nanoseconds advanced by the test."""

    def __init__(self) -> None:
        self.ns = 0

    def __call__(self) -> int:
        return self.ns


NO_GUARD = DriverParams(guard=GuardParams(enabled=False))
"""DriverCore settings for frame-level tests: no passivity guard reshaping the commands."""


class Rig:
    """One host + firmware pair; :meth:`run` steps whole cycles."""

    def __init__(
        self,
        seed: int = 0,
        operator: bool = False,
        cmap: CanMap | None = None,
        sync_clocked: bool = False,
        **fault_overrides: Any,
    ) -> None:
        cmap = cmap or load_can_map(CAN_MAP)
        if fault_overrides:
            cmap = replace(cmap, faults={**cmap.faults, **fault_overrides})
        self.cmap = cmap
        tag = uuid.uuid4().hex[:12]
        self.host_buses = {
            n: can.Bus(interface="virtual", channel=f"{tag}-{n}") for n in cmap.channels
        }
        self.fw_buses = {
            n: can.Bus(interface="virtual", channel=f"{tag}-{n}") for n in cmap.channels
        }
        self.sim = SimBackend(load_sim_params(), seed, operator_enabled=operator)
        self.fw = SimulatedFirmware(cmap, self.fw_buses, sim=self.sim)
        self.fw.sync_clocked = sync_clocked
        self.clock = FakeClock()
        self.backend = CanBackend(
            cmap,
            self.host_buses,
            clock_ns=self.clock,
            on_advance=self.fw.step,
            lockstep=sync_clocked,
        )
        # The motor's passivity guard would reshape the test commands (test/safety covers it).
        self.core = DriverCore(self.backend, NO_GUARD)
        self.frame: Any = None

    def step(self, command: Any = (0.0, 0.0, 0.0, 0.0), dt_ns: int = 1_000_000) -> Any:
        self.clock.ns += dt_ns
        self.frame = self.core.cycle(self.clock.ns, list(command))
        return self.frame

    def run(self, n: int, command: Any = (0.0, 0.0, 0.0, 0.0)) -> Any:
        for _ in range(n):
            self.step(command)
        return self.frame

    def cycles_until(self, pred: Any, limit: int, command: Any = (0.0, 0.0, 0.0, 0.0)) -> int:
        """Cycles stepped until ``pred(rig)`` holds (AssertionError after ``limit``)."""
        for k in range(1, limit + 1):
            self.step(command)
            if pred(self):
                return k
        raise AssertionError(f"not reached within {limit} cycles; faults {self.backend.faults()}")

    def close(self) -> None:
        self.core.close()
        for b in [*self.host_buses.values(), *self.fw_buses.values()]:
            b.shutdown()
