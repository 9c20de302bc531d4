"""Pinocchio's rigid-body dynamics of the generated URDF against the hand-written plant and
controller.

Rigid-body terms only. The URDF holds the BAM's rigid bodies (bam_description.urdf); the simulated
plant (:mod:`bam_sim.plant`) adds terms that are no rigid body and so are outside the URDF, not
compared here: the pitch spring balancer (paper 2.3) and its residual potential V_b, Coulomb and
viscous friction and their noise, the brakes, the motor, the end stops, and the reflected drive
inertia linear_mass_kg − moving_mass_kg on r (0 kg in the shipped config; added to pinocchio's M
below). What is compared, for random q (and q̇) inside the end stops:

- mass matrix: pinocchio's CRBA M(q) = ``SimulatedBAM.mass_matrix`` (the parallel-axis diagonal,
  :func:`bam_control.kinematics.joint_inertias`), off-diagonal terms 0, to 1e-9 relative;
- velocity terms: the plant integrates Lagrange's equations in momentum form, ṗ = ∂T/∂q + Q. With
  every non-rigid term and gravity set to 0, one substep of length h gives exactly
  (p' − p)/h = ∂T/∂q(q, q̇) (module docstring of bam_sim.plant, steps 1 and 3) but for the
  plant's energy correction (step 4: a velocity scale when the drift would raise T by O(h²)),
  which is O(h) in the rate: extrapolated out (Richardson, h and h/2). Pinocchio's ∂T/∂q is
  C(q, q̇)ᵀ q̇ (computeCoriolisMatrix; Ṁ = C + Cᵀ), its Coriolis force C q̇ = RNEA(q, q̇, 0) −
  g(q). Compared to 1e-8 relative;
- gravity (pinocchio's computeGeneralizedGravity g(q) = (0, m g r cos φ, m g sin φ)): along r
  the plant's −m_lin g sin φ (from one substep at rest) and the controller's hold m g sin φ
  (:func:`bam_control.friction.gravity_compensation`, (8)/(12)) equal g_r to 1e-9. About pitch
  the plant's claim is the ideal balancer (paper 2.3): it cancels the rigid-body term m g r cos φ
  exactly (up to 3.56 kg · 9.81 m/s² · 1.25 m = 43.7 N·m at r_max, φ = 0, in the shipped config),
  so the plant's pitch gravity is 0 and only V_b remains, outside the URDF;
- the controller's inertia estimates (config/controller.yaml): M̂(q) of its inertia feed-forward
  and the gain schedule's ρ(q) = I(q_ref)/I(q) (``InteractionController.inertia_ratio``) equal
  pinocchio's M of the sim's URDF (the shipped estimates are the sim's truth).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.friction import gravity_compensation
from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import joint_inertias
from bam_control.params import ControllerParams
from bam_description import build_urdf
from bam_sim.params import PlantParams, load_sim_params
from bam_sim.plant import SimulatedBAM

PLANT = load_sim_params().plant
MODEL = pin.buildModelFromXML(build_urdf(PLANT))
MODEL.gravity.linear = np.array([0.0, 0.0, -PLANT.gravity_mps2])
ARMATURE = np.diag([0.0, 0.0, PLANT.linear_mass_kg - PLANT.moving_mass_kg])
CONTROLLER = ControllerParams.default_file()
H_S = 1e-5
"""One plant substep (s): within max_substep_s, so ``step`` takes exactly one."""


def rigid_only(p: PlantParams, gravity_mps2: float) -> PlantParams:
    """The plant with every non-rigid-body term set to 0 (module docstring), gravity as given."""
    return replace(
        p,
        coulomb_friction=(0.0, 0.0, 0.0),
        viscous_friction=(0.0, 0.0, 0.0),
        linear_friction_noise_var_N2=0.0,
        pitch_balance_moment_kgm=0.0,
        pitch_balance_mass_kg=0.0,
        pitch_balance_stiffness_Nmprad=0.0,
        gravity_mps2=gravity_mps2,
        brake=replace(p.brake, residual_drag_nm=0.0),
    )


def momentum_rate(p: PlantParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """ṗ at (q, q̇) of the plant, brakes and motor off, no hand force: (p' − p)/h over one
    substep, for h and h/2, extrapolated to h → 0 (removes the O(h) of the energy correction)."""

    def rate(h: float) -> np.ndarray:
        plant = SimulatedBAM(p, seed=0, q0=q, qd0=qd)
        before = plant.mass_matrix() @ plant.qd
        plant.step(h, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        return (plant.mass_matrix() @ plant.qd - before) / h

    return 2.0 * rate(H_S / 2) - rate(H_S)


def inside(margin: float = 0.0):
    """q inside the end stops (rad, rad, m), ``margin`` from them."""
    return st.tuples(
        *(
            st.floats(lo + margin, hi - margin, allow_nan=False)
            for lo, hi in zip(PLANT.q_min, PLANT.q_max, strict=True)
        )
    ).map(np.array)


velocities = st.tuples(*(st.floats(-3.0, 3.0, allow_nan=False) for _ in range(3))).map(np.array)


def crba(q: np.ndarray) -> np.ndarray:
    data = MODEL.createData()
    m = pin.crba(MODEL, data, q)
    return np.triu(m) + np.triu(m, 1).T


@settings(max_examples=200, deadline=None)
@given(inside())
def test_mass_matrix_is_the_plants(q):
    plant = SimulatedBAM(PLANT, seed=0, q0=q)
    np.testing.assert_allclose(crba(q) + ARMATURE, plant.mass_matrix(), rtol=1e-9, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(inside(margin=0.01), velocities)
def test_velocity_terms_are_the_plants(q, qd):
    data = MODEL.createData()
    coriolis = pin.computeCoriolisMatrix(MODEL, data, q, qd)
    dT_dq = coriolis.T @ qd  # ∂T/∂q: Ṁ q̇ − C q̇ with Ṁ = C + Cᵀ
    rnea = pin.rnea(MODEL, data, q, qd, np.zeros(3)) - pin.computeGeneralizedGravity(MODEL, data, q)
    np.testing.assert_allclose(rnea, coriolis @ qd, rtol=1e-12, atol=1e-12)
    rate = momentum_rate(rigid_only(PLANT, 0.0), q, qd)
    scale = max(1.0, float(np.max(np.abs(dT_dq))))
    np.testing.assert_allclose(rate, dT_dq, rtol=0, atol=1e-8 * scale)


@settings(max_examples=200, deadline=None)
@given(inside(margin=0.01))
def test_gravity_along_r_is_the_plants_and_the_controllers(q):
    g = pin.computeGeneralizedGravity(MODEL, MODEL.createData(), q)
    phi, r = q[1], q[2]
    m, grav = PLANT.moving_mass_kg, PLANT.gravity_mps2
    np.testing.assert_allclose(
        g, [0.0, m * grav * r * np.cos(phi), m * grav * np.sin(phi)], atol=1e-12
    )
    rate = momentum_rate(rigid_only(PLANT, grav), q, np.zeros(3))
    assert abs(rate[2] + g[2]) <= 1e-9 * max(1.0, abs(g[2]))
    hold = gravity_compensation(float(phi), CONTROLLER.mass_kg, CONTROLLER.gravity_mps2)
    assert abs(hold - g[2]) <= 1e-9 * max(1.0, abs(g[2]))
    # pitch: the ideal balancer cancels the rigid-body m g r cos φ (module docstring)
    assert rate[0] == 0.0 and abs(rate[1]) <= 1e-9 * g[1]


def test_pitch_gravity_the_balancer_takes_is_sized():
    q = np.array([0.0, 0.0, PLANT.q_max[2]])
    g = pin.computeGeneralizedGravity(MODEL, MODEL.createData(), q)
    assert g[1] == np.float64(PLANT.moving_mass_kg * PLANT.gravity_mps2 * PLANT.q_max[2])
    assert 43.0 < g[1] < 44.0  # the size the module docstring states


@settings(max_examples=200, deadline=None)
@given(inside())
def test_controller_inertia_estimates_are_the_urdfs(q):
    m = crba(q) + ARMATURE
    c = CONTROLLER
    estimates = joint_inertias(
        q[1],
        q[2],
        c.schedule_yaw_inertia0_kgm2,
        c.schedule_pitch_inertia0_kgm2,
        c.schedule_mass_kg,
        c.mass_kg,
    )
    np.testing.assert_allclose(np.diag(estimates), m, rtol=1e-9, atol=1e-12)
    ref = crba(np.array([0.0, 0.0, c.schedule_ref_radius_m])) + ARMATURE
    ratio = np.clip(np.diag(ref) / np.diag(m), c.schedule_ratio_min, c.schedule_ratio_max)
    ratio[2] = 1.0
    got = InteractionController(c).inertia_ratio(q)
    np.testing.assert_allclose(got, ratio, rtol=1e-9)
