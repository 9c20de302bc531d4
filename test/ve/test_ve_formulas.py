"""Virtual environments against hand-computed values: eq. (13), eq. (14), wall, free."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_virtual_env.coulomb import NonlinearCoulomb
from bam_virtual_env.free import Free
from bam_virtual_env.params import CoulombParams, ViscousParams, WallParams
from bam_virtual_env.viscous import ViscousField
from bam_virtual_env.wall import Wall

S2 = math.sqrt(0.5)


# --- viscous, eq. (13) -----------------------------------------------------------------------


def test_viscous_isotropic_at_home_pose() -> None:
    # q = (0, 0, 1): e_r = x, e_θ = y, e_φ = z; J columns (0,1,0), (0,0,1), (1,0,0).
    # q̇ = (0.1, 0.2, 0.3) -> ṗ = (0.3, 0.1, 0.2) m/s -> f = −44 ṗ.
    f = ViscousField().force(0.0, [0.0, 0.0, 1.0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(f, [-13.2, -4.4, -8.8], atol=1e-12)


def test_viscous_base_frame_diagonal() -> None:
    ve = ViscousField(ViscousParams(damping_ns_per_m=(10.0, 20.0, 30.0), frame="base"))
    f = ve.force(0.0, [0.0, 0.0, 1.0], [0.1, 0.2, 0.3])  # ṗ = (0.3, 0.1, 0.2)
    np.testing.assert_allclose(f, [-3.0, -2.0, -6.0], atol=1e-12)


def test_viscous_pitch_axis_only() -> None:
    # Fig. 4 pitch trials: r = 0.76 m, φ = 45°, damping only along e_φ = (−√½, 0, √½).
    ve = ViscousField(ViscousParams(damping_ns_per_m=(0.0, 44.0, 0.0)))
    q = [0.0, math.pi / 4, 0.76]
    # φ̇ = 0.5 rad/s -> r φ̇ = 0.38 m/s along e_φ; ṙ and θ̇ are not damped.
    f = ve.force(1.0, q, [0.3, 0.5, 0.2])
    np.testing.assert_allclose(f, -44.0 * 0.38 * np.array([-S2, 0.0, S2]), atol=1e-12)


def test_viscous_linear_axis_only() -> None:
    ve = ViscousField(ViscousParams(damping_ns_per_m=(0.0, 0.0, 44.0)))
    f = ve.force(0.0, [math.pi / 2, 0.0, 0.5], [0.4, -0.3, 0.25])  # e_r = y
    np.testing.assert_allclose(f, [0.0, -11.0, 0.0], atol=1e-12)


def test_viscous_isotropic_frames_agree() -> None:
    q, qd = [0.3, -0.7, 0.9], [0.2, -0.4, 0.1]
    a = ViscousField(ViscousParams(frame="joint")).force(0.0, q, qd)
    b = ViscousField(ViscousParams(frame="base")).force(0.0, q, qd)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_viscous_at_origin_is_finite() -> None:
    f = ViscousField(ViscousParams(damping_ns_per_m=(0.0, 44.0, 0.0))).force(
        0.0, [0.0, math.pi / 2, 0.0], [1.0, 1.0, 1.0]
    )
    assert np.all(np.isfinite(f))
    np.testing.assert_allclose(f, 0.0, atol=1e-12)  # r = 0: φ̇ moves nothing


# --- non-linear Coulomb, eq. (14) ------------------------------------------------------------

FAST = 10.0  # rad/s or m/s, so tanh(q̇/scale) = 1 to machine precision


def test_coulomb_coefficients_follow_sinusoid() -> None:
    p = CoulombParams(
        amplitude=(1.0, 2.0, 8.0), offset=(3.0, 4.0, 12.0), frequency_hz=(0.5, 0.25, 0.2)
    )
    ve = NonlinearCoulomb(p)
    np.testing.assert_allclose(ve.coefficients(0.0), [3.0, 4.0, 12.0])
    # t = 1 s: sin(π) = 0, sin(π/2) = 1, sin(0.4π)
    np.testing.assert_allclose(
        ve.coefficients(1.0), [3.0, 6.0, 12.0 + 8.0 * math.sin(0.4 * math.pi)], atol=1e-12
    )
    # t = 1.5 s: sin(1.5π) = −1, sin(0.75π) = √½, sin(0.6π)
    np.testing.assert_allclose(
        ve.coefficients(1.5), [2.0, 4.0 + 2.0 * S2, 12.0 + 8.0 * math.sin(0.6 * math.pi)]
    )


def test_coulomb_linear_axis() -> None:
    ve = NonlinearCoulomb()
    # t = 1.25 s: sin(2π·0.2·1.25) = 1 -> c_r = 12 + 8 = 20 N; e_r = x at q = (0, 0, 0.5).
    f = ve.force(1.25, [0.0, 0.0, 0.5], [0.0, 0.0, FAST])
    np.testing.assert_allclose(f, [-20.0, 0.0, 0.0], atol=1e-9)
    f = ve.force(1.25, [0.0, 0.0, 0.5], [0.0, 0.0, -FAST])
    np.testing.assert_allclose(f, [20.0, 0.0, 0.0], atol=1e-9)


def test_coulomb_pitch_axis_is_torque_over_r() -> None:
    ve = NonlinearCoulomb()
    # t = 0: c_φ = 3.5 N·m; r = 0.5 m -> 7 N along −e_φ = −z.
    f = ve.force(0.0, [0.0, 0.0, 0.5], [0.0, FAST, 0.0])
    np.testing.assert_allclose(f, [0.0, 0.0, -7.0], atol=1e-9)


def test_coulomb_yaw_axis_lever_is_r_cos_phi() -> None:
    ve = NonlinearCoulomb()
    # φ = 60°, r = 0.5 -> lever 0.25 m; c_θ(0) = 3.5 N·m -> 14 N along −e_θ; θ = 0: e_θ = y.
    f = ve.force(0.0, [0.0, math.pi / 3, 0.5], [-FAST, 0.0, 0.0])
    np.testing.assert_allclose(f, [0.0, 14.0, 0.0], atol=1e-9)


def test_coulomb_joint_effort_is_jt_f() -> None:
    from bam_control.kinematics import jacobian

    ve = NonlinearCoulomb()
    q, qd = [0.4, -0.6, 0.8], [0.03, -0.01, 0.02]
    f = ve.force(2.3, q, qd)
    np.testing.assert_allclose(jacobian(q).T @ f, ve.joint_effort(2.3, qd), atol=1e-9)


def test_coulomb_sign_opposes_each_joint_velocity() -> None:
    from bam_control.kinematics import jacobian

    ve = NonlinearCoulomb()
    q = [0.2, 0.3, 0.7]
    for qd in ([0.5, -0.2, 0.1], [-0.5, 0.2, -0.1], [0.0, 0.4, -0.3]):
        tau = jacobian(q).T @ ve.force(0.7, q, qd)
        for i in range(3):
            assert tau[i] * qd[i] <= 0.0
            if qd[i] != 0.0:
                assert tau[i] * qd[i] < 0.0


def test_coulomb_continuous_through_zero_velocity() -> None:
    ve = NonlinearCoulomb()
    q = [0.1, 0.2, 0.6]
    f0 = ve.force(1.0, q, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(f0, 0.0, atol=1e-12)
    eps = 1e-7
    for i in range(3):
        up, down = np.zeros(3), np.zeros(3)
        up[i], down[i] = eps, -eps
        assert np.linalg.norm(ve.force(1.0, q, up) - ve.force(1.0, q, down)) < 1e-3
    # At the velocity scale the smooth sign is tanh(1) ≈ 0.76 of the full value.
    tau = ve.joint_effort(0.0, [0.0, 0.0, 0.01])
    assert tau[2] == pytest.approx(-12.0 * math.tanh(1.0))


@pytest.mark.parametrize(
    ("q", "zeroed"),
    [
        ([0.3, 0.2, 0.0], (0, 1)),  # r = 0: yaw and pitch levers vanish
        ([0.3, math.pi / 2, 0.8], (0,)),  # φ = 90°: yaw lever r cos φ = 0
        ([0.3, -math.pi / 2, 0.8], (0,)),
        ([0.3, 0.2, 0.01], (0, 1)),  # below min_lever_arm_m = 0.05
    ],
)
def test_coulomb_singular_jacobian_zeroes_that_axis(
    q: list[float], zeroed: tuple[int, ...]
) -> None:
    from bam_control.kinematics import attitude

    ve = NonlinearCoulomb()
    qd = [FAST, FAST, FAST]
    f = ve.force(0.0, q, qd)
    assert np.all(np.isfinite(f))
    e = attitude(q)[:, (1, 2, 0)]  # (e_θ, e_φ, e_r)
    comps = e.T @ f
    for i in zeroed:
        assert comps[i] == pytest.approx(0.0, abs=1e-9)
    # The linear axis is never singular: −c_r along e_r.
    assert comps[2] == pytest.approx(-12.0, abs=1e-9)


def test_coulomb_rejects_negative_coefficients() -> None:
    with pytest.raises(ValueError, match="offset"):
        CoulombParams(amplitude=(5.0, 2.5, 8.0), offset=(3.0, 3.5, 12.0))


# --- wall ------------------------------------------------------------------------------------


def _wall() -> Wall:
    # Plane x = 0.6 m, free space towards the base (n = −x), k = 1000 N/m.
    return Wall(
        WallParams(
            point_m=(0.6, 0.0, 0.0),
            normal=(-2.0, 0.0, 0.0),
            stiffness_n_per_m=1000.0,
            max_force_n=200.0,
        )
    )


def test_wall_outside_is_zero() -> None:
    np.testing.assert_allclose(_wall().force(0.0, [0.0, 0.0, 0.5], [0.0, 0.0, 1.0]), 0.0)


def test_wall_resists_inward_motion() -> None:
    w = _wall()
    q = [0.0, 0.0, 0.65]  # 5 cm inside
    assert w.signed_distance(q) == pytest.approx(-0.05)
    np.testing.assert_allclose(w.force(0.0, q, [0.0, 0.0, 0.2]), [-50.0, 0.0, 0.0], atol=1e-9)
    # holding still: still resists (the brakes hold)
    np.testing.assert_allclose(w.force(0.0, q, [0.0, 0.0, 0.0]), [-50.0, 0.0, 0.0], atol=1e-9)


def test_wall_releases_outward_motion() -> None:
    w = _wall()
    np.testing.assert_allclose(w.force(0.0, [0.0, 0.0, 0.65], [0.0, 0.0, -0.2]), 0.0)


def test_wall_force_is_capped() -> None:
    f = _wall().force(0.0, [0.0, 0.0, 1.0], [0.0, 0.0, 0.1])  # 0.4 m deep -> 400 N, capped
    np.testing.assert_allclose(f, [-200.0, 0.0, 0.0], atol=1e-9)


def test_wall_tangential_motion_holds_penetration_force() -> None:
    # Sliding along the plane (ṗ·n = 0) counts as holding; f·ṗ = 0.
    w = _wall()
    q = [0.0, 0.0, 0.65]
    f = w.force(0.0, q, [0.1, 0.0, 0.0])  # θ̇ -> ṗ along y
    np.testing.assert_allclose(f, [-50.0, 0.0, 0.0], atol=1e-9)


# --- free ------------------------------------------------------------------------------------


def test_free_is_zero() -> None:
    ve = Free()
    assert ve.kind == "free"
    np.testing.assert_array_equal(ve.force(3.0, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0]), np.zeros(3))
    ve.reset()


@pytest.mark.parametrize("ve", [Free(), ViscousField(), NonlinearCoulomb(), _wall()])
def test_inputs_are_validated(ve) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="q"):
        ve.force(0.0, [0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="qd"):
        ve.force(0.0, [0.0, 0.0, 0.5], [0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match="t"):
        ve.force(float("inf"), [0.0, 0.0, 0.5], [0.0, 0.0, 0.0])
