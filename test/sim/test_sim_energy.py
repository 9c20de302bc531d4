"""Energy ledger and passivity of the simulated BAM."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_sim.operator import Operator, TargetTrajectory
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
from bam_sim.plant import SimulatedBAM

PARAMS = PlantParams()
LO, HI = np.array(PARAMS.q_min), np.array(PARAMS.q_max)
TOL = 1e-9  # J


def mechanical(plant: SimulatedBAM) -> float:
    """KE + end-stop potential − work of gravity − work of the balancer residual: non-increasing
    for an unactuated, untouched plant (the ideal gravity+balancer field is not a potential, so
    its work stands in for the potential; the residual's work is −ΔV_b up to O(h))."""
    e = plant.energy()
    return e.kinetic_J + e.stop_potential_J - e.work_gravity_J - e.work_balance_J


@pytest.mark.slow
@settings(max_examples=80, deadline=None)
@given(
    frac=st.tuples(*[st.floats(0.0, 1.0)] * 3),
    qd0=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-2.5, 2.5)),
    brakes=st.tuples(*[st.floats(0.0, 0.1)] * 3),  # coil currents (A)
    seed=st.integers(0, 2**31),
)
def test_unactuated_plant_never_gains_energy(frac, qd0, brakes, seed) -> None:
    q0 = LO + np.array(frac) * (HI - LO)
    plant = SimulatedBAM(PARAMS, seed=seed, q0=q0, qd0=qd0)
    e_prev = mechanical(plant)
    wb = wf = wn = 0.0
    cmd = [*brakes, 0.0]
    for k in range(800):
        # brake level changes on the way (a brake may release or engage at any time)
        plant.step(0.001, cmd if k < 400 else [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        e = plant.energy()
        now = mechanical(plant)
        assert now <= e_prev + TOL
        assert e.work_brakes_J <= wb + TOL and e.work_friction_J <= wf + TOL
        assert e.work_numerical_J <= wn + TOL
        assert e.work_end_stops_J + e.stop_potential_J <= TOL
        assert abs(e.residual_J) < 1e-9
        e_prev, wb, wf, wn = now, e.work_brakes_J, e.work_friction_J, e.work_numerical_J


def test_ledger_closes_with_motor_and_hand_and_dissipative_terms_per_step() -> None:
    rng = np.random.default_rng(3)
    plant = SimulatedBAM(PARAMS, seed=1, q0=[0.2, 0.3, 0.6])
    traj = TargetTrajectory(
        TrajectoryParams(axis="linear", centre=(0.2, 0.3, 0.8), amplitude=0.4, frequency_hz=0.5)
    )
    op = Operator(OperatorParams(), traj, seed=2)
    prev = plant.energy()
    for k in range(3000):
        f = op.force(plant.t, plant.grip_position(), plant.grip_velocity())
        if k % 50 == 0:
            cmd = [*rng.uniform(0.0, 0.1, 3), rng.uniform(-0.13, 0.13)]
        plant.step(0.001, cmd, f)
        e = plant.energy()
        assert e.work_brakes_J <= prev.work_brakes_J + 1e-12
        assert e.work_friction_J <= prev.work_friction_J + 1e-12
        assert e.work_numerical_J <= prev.work_numerical_J + 1e-12
        prev = e
    assert abs(e.residual_J) < 1e-9
    assert e.work_motor_J != 0.0 and e.work_hand_J > 0.0 and e.work_brakes_J < 0.0
    # the scheme's own dissipation is small next to the physical dissipation
    assert abs(e.work_numerical_J) < 0.02 * abs(e.work_friction_J + e.work_brakes_J)


def test_pitch_locked_kinetic_plus_gravity_potential_never_increases() -> None:
    phi = 0.45
    balanced = dataclasses.replace(
        PARAMS, pitch_balance_moment_kgm=0.0, pitch_balance_mass_kg=0.0
    )  # a perfect balancer: no pitch torque, no radial pull of its own
    plant = SimulatedBAM(balanced, seed=5, q0=[0.0, phi, 0.7], qd0=[0.0, 0.0, 1.5])
    m_g = PARAMS.linear_mass_kg * PARAMS.gravity_mps2

    def energy() -> float:
        return plant.kinetic_energy_J() + m_g * plant.q[2] * math.sin(plant.q[1])

    prev = energy()
    for _ in range(1500):
        plant.step(0.001, [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 0.0])  # pitch brake at 0.5 A
        assert plant.q[1] == phi  # the balanced pitch axis has no gravity torque to move it
        now = energy()
        assert now <= prev + 1e-9
        prev = now
    assert plant.energy().work_gravity_J == pytest.approx(
        -m_g * math.sin(phi) * (plant.q[2] - 0.7), rel=1e-9
    )


def test_coriolis_terms_conserve_angular_momentum_and_energy() -> None:
    frictionless = PlantParams(
        coulomb_friction=(0.0, 0.0, 0.0),
        viscous_friction=(0.0, 0.0, 0.0),
        linear_friction_noise_var_N2=0.0,
        gravity_mps2=0.0,
        brake=PARAMS.brake.__class__(residual_drag_nm=0.0),
    )
    plant = SimulatedBAM(frictionless, seed=0, q0=[-1.0, 0.2, 0.5], qd0=[2.0, 0.0, 0.0])
    ke0 = plant.kinetic_energy_J()
    lz0 = plant.mass_matrix()[0, 0] * plant.qd[0]
    for _ in range(400):
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert plant.q[2] > 0.55  # centrifugal force drove r outward
    assert plant.qd[1] < 0.0  # and tipped the pitch axis towards the horizontal
    assert plant.mass_matrix()[0, 0] * plant.qd[0] == pytest.approx(lz0, rel=1e-9)
    assert plant.kinetic_energy_J() == pytest.approx(ke0, rel=2e-3)
    assert plant.kinetic_energy_J() <= ke0


def test_end_stop_bounce_is_dissipative() -> None:
    plant = SimulatedBAM(PARAMS, seed=0, q0=[0.0, 0.0, 1.1], qd0=[0.0, 0.0, 2.0])
    r_max = PARAMS.q_max[2]
    peak = 0.0
    for _ in range(600):
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        peak = max(peak, plant.q[2] - r_max)
        e = plant.energy()
        assert e.work_end_stops_J + e.stop_potential_J <= 1e-12
    assert 0.0 < peak < 0.02
    assert plant.qd[2] <= 0.0 and plant.q[2] <= r_max  # came back out, not stuck inside
    assert plant.energy().work_end_stops_J < 0.0


def test_pushing_into_the_stop_is_held_without_creep_or_pull() -> None:
    plant = SimulatedBAM(PARAMS, seed=0, q0=[0.0, 0.0, 1.2])
    for _ in range(1000):
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], [60.0, 0.0, 0.0])
    pen = plant.q[2] - PARAMS.q_max[2]
    assert 0.0 < pen < (60.0 + 30.0) / PARAMS.stop_stiffness[2]  # spring vs hand ± friction
    assert abs(plant.qd[2]) < 1e-3
    for _ in range(300):  # release: the stop pushes out until friction can hold the rest
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    left = plant.q[2] - PARAMS.q_max[2]
    assert left < pen
    assert left * PARAMS.stop_stiffness[2] < PARAMS.coulomb_friction[2] + 4 * math.sqrt(5.47)


@settings(max_examples=30, deadline=None)
@given(
    mu0=st.floats(-1.0, 1.0),
    mu1=st.floats(-1.0, 1.0),
    kappa=st.floats(-20.0, 20.0),
    phi0=st.floats(-0.6, 0.6),
    qd0=st.tuples(st.floats(-1.0, 1.0), st.floats(-2.0, 2.0), st.floats(-1.0, 1.0)),
)
def test_balancer_residual_is_a_potential(mu0, mu1, kappa, phi0, qd0) -> None:
    """Frictionless and unbraked, the residual V_b conserves KE + V_b (+ the radial weight's
    work): its work is −ΔV_b up to the explicit force's O(h) error, never a net gain beyond it."""
    frictionless = dataclasses.replace(
        PARAMS,
        coulomb_friction=(0.0, 0.0, 0.0),
        viscous_friction=(0.0, 0.0, 0.0),
        linear_friction_noise_var_N2=0.0,
        pitch_balance_moment_kgm=mu0,
        pitch_balance_mass_kg=mu1,
        pitch_balance_stiffness_Nmprad=kappa,
        brake=dataclasses.replace(PARAMS.brake, residual_drag_nm=0.0),
    )
    plant = SimulatedBAM(frictionless, seed=0, q0=[0.0, phi0, 0.7], qd0=qd0)
    path = 0.0
    for _ in range(500):
        q = plant.q
        plant.step(0.001, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        path += float(np.abs(plant.q - q).sum())
        e = plant.energy()
        # the force is explicit (start of each substep): error ≤ ½ |∂²V_b| Δq per substep
        bound = 0.5 * (abs(kappa) + 9.81 * (abs(mu0) + 2.0 * abs(mu1)) + 1.0) * path * 1e-3
        assert abs(e.work_balance_J + e.balance_potential_J) <= bound + 1e-9
        assert abs(e.residual_J) < 1e-9
