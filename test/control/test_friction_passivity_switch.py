"""Friction model (1), compensator (2), gravity (8), total (12), bound (6), hybrid switch (9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_control.friction import (
    compensator,
    friction_model,
    gravity_compensation,
    linear_axis_total,
    sigmoid_coulomb,
    static_friction_assist,
)
from bam_control.hybrid_switch import HybridSwitch
from bam_control.passivity import cancelled_ratio, kc_bound

FC, B, ALPHA, S2 = 15.81, 7.59, 19.72, 5.47


def paper_sigmoid(rdot: float) -> float:
    """The paper's form of (1), 2/(1 + e^(−αṙ)) − 1, written out independently."""
    return 2.0 / (1.0 + math.exp(-ALPHA * rdot)) - 1.0


def test_friction_model_hand_values() -> None:
    # ṙ = 0.1 m/s: αṙ = 1.972; 2/(1+e^-1.972) - 1 = 0.75565...; F = 15.81·that + 0.759
    assert paper_sigmoid(0.1) == pytest.approx(0.755652, abs=1e-6)
    assert friction_model(0.1, FC, B, ALPHA) == pytest.approx(15.81 * 0.755652 + 0.759, abs=1e-4)
    assert friction_model(0.0, FC, B, ALPHA) == 0.0
    # odd in ṙ
    assert friction_model(-0.3, FC, B, ALPHA) == pytest.approx(-friction_model(0.3, FC, B, ALPHA))
    # large speed: Coulomb saturates at F̂c
    assert friction_model(5.0, FC, B, ALPHA) == pytest.approx(FC + B * 5.0, rel=1e-12)


def test_sigmoid_equals_paper_form_and_never_overflows() -> None:
    for v in (-1.0, -0.05, 0.0, 0.01, 0.2, 2.0):
        assert sigmoid_coulomb(v, FC, ALPHA) == pytest.approx(FC * paper_sigmoid(v), abs=1e-12)
    assert sigmoid_coulomb(-1e6, FC, ALPHA) == -FC  # exp form would overflow
    arr = sigmoid_coulomb(np.array([-0.1, 0.0, 0.1]), FC, ALPHA)
    np.testing.assert_allclose(arr, [FC * paper_sigmoid(v) for v in (-0.1, 0.0, 0.1)])


def test_compensator_applies_kc_to_coulomb_only() -> None:
    v = 0.1
    expected = 0.704 * FC * paper_sigmoid(v) + B * v  # (2)
    assert compensator(v, FC, B, ALPHA, 0.704) == pytest.approx(expected, rel=1e-12)
    assert compensator(v, FC, B, ALPHA, 1.0) == pytest.approx(friction_model(v, FC, B, ALPHA))


def test_gravity_is_mg_sin_phi_along_r() -> None:
    # m g sin φ at φ = 30°: 3.56 · 9.81 · 0.5 = 17.4618 N (no r: (8) prints m g r sin φ, a torque)
    assert gravity_compensation(math.pi / 6, 3.56, 9.81) == pytest.approx(17.4618, abs=1e-9)
    assert gravity_compensation(0.0, 3.56, 9.81) == 0.0


def test_linear_axis_total_is_sum_of_12() -> None:
    total = linear_axis_total(
        0.1,
        math.pi / 6,
        -5.0,
        fc_hat_n=FC,
        b_hat_nspm=B,
        alpha_spm=ALPHA,
        kc=0.704,
        mass_kg=3.56,
        gravity_mps2=9.81,
    )
    assert total == pytest.approx(0.704 * FC * paper_sigmoid(0.1) + 0.759 + 17.4618 - 5.0, abs=1e-9)


def test_table_one_passivity_bound_and_ratio() -> None:
    bound = kc_bound(FC, S2)
    assert bound == pytest.approx(1.0 - 2.0 * math.sqrt(5.47) / 15.81, rel=1e-15)
    assert bound == pytest.approx(0.7042, abs=1e-4)  # 0.70414
    assert round(bound, 3) == 0.704  # the paper's value
    ratio = cancelled_ratio(FC, S2)
    assert ratio == pytest.approx((15.81 - 2 * math.sqrt(5.47)) / (15.81 + 2 * math.sqrt(5.47)))
    assert round(ratio, 2) == 0.54  # the paper's value


def test_passivity_rejects_bad_inputs() -> None:
    with pytest.raises(ValueError, match="fc_hat_n"):
        kc_bound(0.0, 1.0)
    with pytest.raises(ValueError, match="sigma2"):
        kc_bound(10.0, -1.0)
    with pytest.raises(ValueError, match="fc_hat_n"):
        cancelled_ratio(float("nan"), 1.0)
    assert kc_bound(10.0, 0.0) == 1.0


def test_hybrid_switch_motor_and_brake() -> None:
    switch = HybridSwitch(3.0, 0.002125, 0.0085)
    # F_comp = 10 N, F_r = 2 N: product 20 >= 3 -> motor Km·F_comp = 0.02125 N·m
    motor, brake, motor_mode = switch(10.0, 2.0)
    assert motor_mode and brake == 0.0
    assert motor == pytest.approx(0.02125)
    # F_r = 0.2 N: product 2 < 3 -> brake Kb·|F_comp| = 0.085 N·m
    motor, brake, motor_mode = switch(10.0, 0.2)
    assert not motor_mode and motor == 0.0
    assert brake == pytest.approx(0.085)
    # resistive compensation (opposite signs) -> brake with |F_comp|
    motor, brake, _ = switch(-20.0, 5.0)
    assert brake == pytest.approx(0.17) and motor == 0.0
    # exactly δ -> motor (9.a uses >=)
    assert switch(3.0, 1.0)[2]
    # negative motor torque allowed (drives r inward)
    assert switch(-10.0, -1.0)[0] == pytest.approx(-0.02125)


def test_hybrid_switch_clamps_and_validates() -> None:
    assert HybridSwitch(3.0, 0.002125, 0.0085, 0.13)(1000.0, 5.0)[0] == 0.13
    assert HybridSwitch(3.0, 0.002125, 0.0085, 0.13)(-1000.0, -5.0)[0] == -0.13
    assert HybridSwitch(3.0, 0.002125, 0.0085, 0.13, 1.69)(-1000.0, 5.0)[1] == 1.69
    with pytest.raises(ValueError, match="delta"):
        HybridSwitch(-1.0, 0.002125, 0.0085)
    with pytest.raises(ValueError, match="finite"):
        HybridSwitch(float("nan"), 0.002125, 0.0085)
    with pytest.raises(ValueError, match="gearings"):
        HybridSwitch(3.0, 0.0, 0.0085)
    with pytest.raises(ValueError, match="limits"):
        HybridSwitch(3.0, 0.002125, 0.0085, 0.0)


def test_static_friction_assist_follows_the_push_at_rest_and_fades_with_speed() -> None:
    fs, k, vs, band = 12.25, 0.71, 0.01, 2.0
    assert static_friction_assist(0.0, 5.0, fs, k, vs, band) == pytest.approx(k * fs)
    assert static_friction_assist(0.0, -5.0, fs, k, vs, band) == pytest.approx(-k * fs)
    assert static_friction_assist(0.0, 1.0, fs, k, vs, band) == pytest.approx(0.5 * k * fs)
    assert static_friction_assist(0.0, 0.0, fs, k, vs, band) == 0.0  # no push, no motor
    # fades linearly with |ṙ| whichever way the carriage slides, gone at v_s
    assert static_friction_assist(0.005, 5.0, fs, k, vs, band) == pytest.approx(0.5 * k * fs)
    assert static_friction_assist(-0.005, 5.0, fs, k, vs, band) == pytest.approx(0.5 * k * fs)
    assert static_friction_assist(0.01, 5.0, fs, k, vs, band) == 0.0
    assert static_friction_assist(-0.3, 5.0, fs, k, vs, band) == 0.0
    # off: no breakaway estimate or no gain
    assert static_friction_assist(0.0, 5.0, 0.0, k, vs, band) == 0.0
    assert static_friction_assist(0.0, 5.0, fs, 0.0, vs, band) == 0.0
    for push in np.linspace(-50.0, 50.0, 41):
        for v in np.linspace(-0.02, 0.02, 9):
            a = static_friction_assist(float(v), float(push), fs, k, vs, band)
            assert abs(a) <= k * fs + 1e-12 and a * push >= 0.0  # bounded, never against it
