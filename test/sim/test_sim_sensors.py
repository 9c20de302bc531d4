"""Encoders, F/T sensor and actuator currents."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_control.kinematics import attitude as _attitude
from bam_control.kinematics import forward, jacobian
from bam_sim.params import PlantParams, SensorParams
from bam_sim.plant import SimulatedBAM
from bam_sim.sensors import ForceTorqueSensor

PARAMS = PlantParams()


def test_encoders_quantize_to_counts() -> None:
    q0 = [0.123456789, -0.3217, 0.7654321]
    plant = SimulatedBAM(PARAMS, seed=0, q0=q0)
    enc = plant.encoders()
    res = np.array([2 * math.pi / 65536, 2 * math.pi / 65536, 5e-6])
    assert res[0] == pytest.approx(9.59e-5, rel=1e-3)
    counts = enc / res
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.abs(enc - q0) <= res / 2 + 1e-15)
    assert not np.array_equal(enc, q0)


def test_ft_reads_the_hand_force_in_the_sensor_frame() -> None:
    q0 = [0.4, 0.3, 0.9]
    plant = SimulatedBAM(PARAMS, seed=0, q0=q0)
    f_hand = np.array([10.0, -20.0, 30.0])
    plant.step(0.001, [2.0, 2.0, 2.0, 0.0], f_hand)
    readings = np.array([plant.ft_reading()[0] for _ in range(400)])
    expected = _attitude(q0).T @ f_hand
    np.testing.assert_allclose(readings.mean(axis=0), expected, atol=0.03)
    s = PARAMS.sensors
    np.testing.assert_allclose(
        readings / s.ft_force_resolution_N, np.round(readings / s.ft_force_resolution_N), atol=1e-9
    )
    assert readings.std(axis=0) == pytest.approx([s.ft_force_noise_std_N] * 3, rel=0.25)
    _, torque, saturated = plant.ft_reading()
    assert not saturated and np.all(np.abs(torque) < 0.02)
    # along the arm the reading is the sensor's x component (ARCHITECTURE.md)
    e_r = _attitude(q0)[:, 0]
    plant.step(0.001, [2.0, 2.0, 2.0, 0.0], 25.0 * e_r)
    f, _, _ = plant.ft_reading()
    assert f[0] == pytest.approx(25.0, abs=0.5) and abs(f[1]) < 0.5 and abs(f[2]) < 0.5


def test_plant_grip_state_is_the_kinematics() -> None:
    for q in ([0.0, 0.0, 1.0], [0.7, -0.4, 0.5], [-1.2, 0.6, 1.1]):
        plant = SimulatedBAM(PARAMS, seed=0, q0=q, qd0=[0.3, -0.2, 0.1])
        np.testing.assert_allclose(plant.grip_position(), forward(q), atol=1e-15)
        np.testing.assert_allclose(plant.grip_velocity(), jacobian(q) @ plant.qd, atol=1e-14)


def test_ft_noise_drawn_in_blocks_is_the_six_at_a_time_stream() -> None:
    sensor = ForceTorqueSensor(
        SensorParams(ft_force_resolution_N=1e-12, ft_torque_resolution_nm=1e-12),
        np.random.default_rng(5),
    )
    reference = np.random.default_rng(5)
    s = sensor.params
    for _ in range(2500):  # more than two blocks
        force, torque, _ = sensor.read(0.0, 0.0, 0.0, 0.0, 0.0)
        n = reference.standard_normal(6)
        np.testing.assert_allclose(force, s.ft_force_noise_std_N * n[:3], atol=1e-11)
        np.testing.assert_allclose(torque, s.ft_torque_noise_std_nm * n[3:], atol=1e-11)


@pytest.mark.parametrize(
    ("f_sensor", "saturated"),
    [
        ((280.0, 0.0, 0.0), False),
        ((300.0, 0.0, 0.0), True),
        ((0.0, -295.0, 0.0), True),
        ((0.0, 0.0, 570.0), False),
        ((0.0, 0.0, 600.0), True),
    ],
)
def test_ft_saturation_flag_and_clipping(f_sensor, saturated) -> None:
    q0 = [0.2, -0.1, 0.8]
    plant = SimulatedBAM(PARAMS, seed=0, q0=q0)
    f_base = _attitude(q0) @ np.array(f_sensor)
    plant.step(0.001, [2.0, 2.0, 2.0, 0.0], f_base)
    f, _, sat = plant.ft_reading()
    assert sat is saturated
    assert np.all(np.abs(f) <= np.array(SensorParams().ft_force_range_N))


def test_actuator_currents() -> None:
    plant = SimulatedBAM(PARAMS, seed=0)
    for _ in range(20):
        plant.step(0.001, [0.1, 0.2, 5.0, 0.1], [0.0, 0.0, 0.0])  # coil currents (A)
    i = plant.actuator_currents()
    assert i.shape == (4,)
    # the amplifier regulates the setpoint, clamped to its rated current
    np.testing.assert_allclose(i[:3], [0.1, 0.2, PARAMS.brake.rated_current_A])
    assert i[3] == pytest.approx(0.1 / PARAMS.motor.torque_constant_NmpA, rel=1e-6)
    plant.step(0.001, [0.0, 0.0, 0.0, -1.0], [0.0, 0.0, 0.0])
    assert plant.actuator_currents()[3] < 0.0
