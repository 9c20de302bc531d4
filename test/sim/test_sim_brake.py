"""MR brake model: lag, hysteresis, saturation, residual drag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_sim.brake import BrakeBank
from bam_sim.params import BrakeParams, PlantParams
from bam_sim.plant import SimulatedBAM


def test_lag_reaches_63_percent_after_tau() -> None:
    p = BrakeParams()
    bank = BrakeBank(p)
    initial = bank.capacities_Nm()[0]
    bank.set_command(1.0, 0.5, 1.0)
    final = p.residual_drag_Nm + 1.0 - p.hysteresis_Nm / 2  # rising branch of the play
    dt = 1e-4
    for _ in range(round(p.time_constant_s / dt)):
        bank.advance(dt)
    frac = (bank.capacities_Nm()[0] - initial) / (final - initial)
    assert frac == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_lag_in_the_plant_at_the_control_rate() -> None:
    plant = SimulatedBAM(PlantParams(), seed=0)
    tau = plant.params.brake.time_constant_s
    c0 = plant.brake_capacities_Nm()[1]
    n = round(tau / 0.001)
    for _ in range(n):
        plant.step(0.001, [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    c = plant.brake_capacities_Nm()[1]
    final = plant.params.brake.residual_drag_Nm + 1.0 - plant.params.brake.hysteresis_Nm / 2
    assert (c - c0) / (final - c0) == pytest.approx(0.632, abs=0.02)


def settle(bank: BrakeBank, cmd: float) -> float:
    bank.set_command(cmd, cmd, cmd)
    for _ in range(500):
        bank.advance(0.001)
    return float(bank.capacities_Nm()[0])


def test_hysteresis_rising_below_falling() -> None:
    p = BrakeParams()
    bank = BrakeBank(p)
    rising = settle(bank, 0.8)
    settle(bank, 1.5)
    falling = settle(bank, 0.8)
    assert falling - rising == pytest.approx(p.hysteresis_Nm, rel=1e-6)
    # remanence after release is at most half the width, plus the drag
    assert settle(bank, 0.0) == pytest.approx(p.residual_drag_Nm + p.hysteresis_Nm / 2, rel=1e-3)


def test_saturation_and_drag() -> None:
    p = BrakeParams()
    bank = BrakeBank(p)
    assert bank.capacities_Nm()[0] == pytest.approx(p.residual_drag_Nm)
    assert settle(bank, 50.0) <= p.max_torque_Nm
    assert settle(bank, 50.0) == pytest.approx(p.max_torque_Nm, rel=1e-6)
    np.testing.assert_allclose(bank.commands_Nm(), [p.max_torque_Nm] * 3)
    amps = p.max_torque_Nm / p.torque_per_amp_NmpA
    np.testing.assert_allclose(bank.coil_currents_A(), [amps] * 3)
