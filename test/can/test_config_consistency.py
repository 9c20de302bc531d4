"""config/can_map.yaml agrees with driver.yaml and sim.yaml where they describe the same thing."""

from __future__ import annotations

import math

import pytest
from can_rig import CAN_MAP

from bam_driver.can.brake_board import BrakeLut
from bam_driver.can.frame_map import load_can_map
from bam_driver.driver_core import load_driver_params
from bam_sim.params import load_sim_params

CMAP = load_can_map(CAN_MAP)
DRV = load_driver_params()
SIM = load_sim_params()


def test_rate() -> None:
    assert CMAP.rate_hz == DRV.rate_hz


def test_motor_limit_fits_the_rpdo() -> None:
    lo, hi = CMAP.frame("motor_rpdo1").fields[1].range
    assert -lo >= DRV.motor_torque_limit_nm and hi >= DRV.motor_torque_limit_nm


def test_brake_lut_covers_the_brake_range() -> None:
    lut = BrakeLut(CMAP.devices["brake_board"])
    assert lut.torque_nm[-1] >= DRV.brake_max_torque_nm
    # the shipped LUT is the simulated coil's torque per amp (so sim and CAN agree)
    assert lut.current(1.0) == pytest.approx(1.0 / SIM.plant.brake.torque_per_amp_NmpA)


def test_encoder_resolution_equals_the_simulated_encoders() -> None:
    cpu = CMAP.devices["encoders"]["counts_per_unit"]
    s = SIM.plant.sensors
    assert cpu[0] == pytest.approx(s.encoder_counts_per_rev / (2 * math.pi))
    assert cpu[2] == pytest.approx(1.0 / s.encoder_linear_resolution_m)


def test_ati_counts_equal_the_simulated_resolution() -> None:
    a = CMAP.devices["ati"]
    s = SIM.plant.sensors
    assert 1.0 / a["counts_per_force"] == pytest.approx(s.ft_force_resolution_N)
    assert 1.0 / a["counts_per_torque"] == pytest.approx(s.ft_torque_resolution_Nm)
