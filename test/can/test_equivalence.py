"""DriverCore + CanBackend + simulated firmware on a virtual bus reads what DriverCore +
SimBackend reads for the same seed (within the frames' quantization)."""

from __future__ import annotations

import numpy as np
import pytest
from can_rig import NO_GUARD, Rig

from bam_driver.brake_lut import BrakeLutParams
from bam_driver.driver_core import DriverCore
from bam_sim.backend import SimBackend
from bam_sim.params import load_sim_params

MOTOR_LSB_NM = 7e-5  # 0x6071 per-mille of 70 mN*m (config/can_map.yaml)


_TABLE = BrakeLutParams().torque_nm


def _command(i: int) -> list[float]:
    """Brake torques at entries of the driver's table (their currents, 25 mA steps, are exact in
    the 0.1 mA frames), motor on the per-mille grid; the motor only after the CiA 402 enable
    sequence (a few cycles)."""
    brakes = [_TABLE[4] if (i // 400) % 2 else 0.0, _TABLE[2], _TABLE[1] if i > 1500 else 0.0]
    motor = (143 if (i // 300) % 2 else -286) * MOTOR_LSB_NM if i > 20 else 0.0
    return [*brakes, motor]


@pytest.mark.slow
@pytest.mark.parametrize("sync_clocked", [False, True], ids=["wall-clocked", "sync-clocked"])
def test_same_readings_as_sim_backend(sync_clocked: bool) -> None:
    """Wall-clocked firmware stepped between apply and read, or SYNC-clocked firmware with the
    backend in lockstep: the same readings as SimBackend."""
    seed = 7
    rig = Rig(seed=seed, operator=True, sync_clocked=sync_clocked)
    ref = DriverCore(SimBackend(load_sim_params(), seed, operator_enabled=True), NO_GUARD)
    cpu = np.array(rig.cmap.devices["encoders"]["counts_per_unit"])
    try:
        worst = np.zeros(4)
        prev_cur = np.zeros(3)
        for i in range(3000):
            cmd = _command(i)
            a = rig.step(cmd)
            b = ref.cycle(rig.clock.ns, cmd)
            assert not a.fault, a.fault
            worst = np.maximum(
                worst,
                [
                    np.max(np.abs(a.position - b.position) * cpu),  # counts
                    np.max(np.abs(a.force - b.force)),  # N
                    np.max(np.abs(a.torque - b.torque)),  # N*m
                    # brake_status comes every 2nd cycle: this cycle's or the previous one's
                    min(
                        np.max(np.abs(a.currents[:3] - b.currents[:3])),
                        np.max(np.abs(a.currents[:3] - prev_cur)),
                    ),  # A
                ],
            )
            prev_cur = b.currents[:3].copy()
            assert abs(a.currents[3] - b.currents[3]) <= 0.5 * MOTOR_LSB_NM / 0.0401 + 1e-9
            assert a.ft_saturated == b.ft_saturated
        assert worst[0] < 1e-6  # the same encoder counts
        assert worst[1] < 1e-9 and worst[2] < 1e-9  # diagonal matrix: gauges round-trip exactly
        assert worst[3] <= 0.5e-4 + 1e-12  # 0.1 mA current LSB
        moved = abs(b.position[1] - 0.0) > 0.01 or abs(b.position[2] - 0.76) > 0.001
        assert moved, "the operator should have moved the arm"
        if sync_clocked:
            assert rig.fw.cycle == rig.backend.cycle == 3000  # one firmware cycle per SYNC
            assert rig.backend.counters["sync_timeouts"] == 0
    finally:
        rig.close()
