"""config/can_map.yaml agrees with driver.yaml and sim.yaml where they describe the same thing."""

from __future__ import annotations

import math

import pytest
from can_rig import CAN_MAP

from bam_driver.brake_lut import BrakeLut
from bam_driver.can.frame_map import load_can_map
from bam_driver.driver_params import load_driver_params
from bam_driver.node_settings import load_driver_config
from bam_sim.brake_dynamometer import measure_lut
from bam_sim.params import load_sim_params

CMAP = load_can_map(CAN_MAP)
DRV = load_driver_params()
SIM = load_sim_params()


def test_rate() -> None:
    assert CMAP.rate_hz == DRV.rate_hz


def test_motor_limit_fits_the_rpdo() -> None:
    lo, hi = CMAP.frame("motor_rpdo1").fields[1].range
    assert -lo >= DRV.motor_torque_limit_nm and hi >= DRV.motor_torque_limit_nm


def test_brake_lut_covers_the_brake_range_and_fits_the_frame() -> None:
    lut = BrakeLut(load_driver_config()[1].brake_lut)
    assert lut.max_torque_nm >= DRV.brake_max_torque_nm
    _lo, hi = CMAP.frame("brake_cmd").fields[1].range
    assert lut.max_current_a <= hi


@pytest.mark.slow  # a measurement on the simulated brake: seconds
def test_the_shipped_brake_lut_is_the_one_measured_on_the_simulated_brake() -> None:
    """config/driver.yaml brake_lut = `bam brake-lut` on config/sim.yaml's brake (4 decimals)."""
    shipped = load_driver_config()[1].brake_lut
    measured = measure_lut(SIM.plant.brake).table
    assert shipped.current_a == pytest.approx(measured.current_a, abs=1e-4)
    assert shipped.torque_nm == pytest.approx(measured.torque_nm, abs=1e-4)


def test_encoder_resolution_equals_the_simulated_encoders() -> None:
    cpu = CMAP.devices["encoders"]["counts_per_unit"]
    s = SIM.plant.sensors
    assert cpu[0] == pytest.approx(s.encoder_counts_per_rev / (2 * math.pi))
    assert cpu[2] == pytest.approx(1.0 / s.encoder_linear_resolution_m)


def test_ati_counts_equal_the_simulated_resolution() -> None:
    a = CMAP.devices["ati"]
    s = SIM.plant.sensors
    assert 1.0 / a["counts_per_force"] == pytest.approx(s.ft_force_resolution_N)
    assert 1.0 / a["counts_per_torque"] == pytest.approx(s.ft_torque_resolution_nm)
