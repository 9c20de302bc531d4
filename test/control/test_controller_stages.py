"""The stages beyond the paper as plain functions and objects (docs/CONTROLLER.md): each one's
own law, apart from the controller (their effect inside it: test_controller_extensions,
test_release_rule (and the free-mode gate), test_gain_schedule, test/safety/test_enable_ramp)."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.actuator_maps import BrakeHysteresis, EnableRamp
from bam_control.band_modifiers import inertia_band
from bam_control.feed_forward import InertiaEstimate, inertia_efforts, inertia_feed_forward
from bam_control.force_tracking import paper_band
from bam_control.kinematics import joint_inertias, trig
from bam_control.params import ControllerParams

P = ControllerParams()


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 100.0), st.floats(0.0, 1.0), st.floats(-100.0, 100.0))
def test_inertia_band_widens_one_edge_on_the_side_of_the_inertia(
    magnitude: float, eta: float, widen: float
) -> None:
    lo0, hi0 = paper_band(magnitude, eta)
    lo, hi = inertia_band(magnitude, eta, widen)
    assert inertia_band(magnitude, eta, 0.0) == (lo0, hi0)  # no inertia: the paper's band
    if widen > 0.0:  # decelerating: more brake allowed, the lower edge kept
        assert lo == lo0 and hi == pytest.approx((1.0 + eta) * (magnitude + widen))
    else:  # accelerating: less brake allowed, never below 0, the upper edge kept
        assert hi == hi0 and 0.0 <= lo <= lo0


def test_inertia_efforts_are_signed_for_the_brake() -> None:
    # q̇ > 0 and q̈ < 0: decelerating, + on the brake's side; q̇·q̈ > 0: accelerating, −
    assert inertia_efforts((1.0, 1.0, -1.0), (-2.0, 2.0, 3.0)) == (2.0, -2.0, 3.0)


def test_inertia_feed_forward_is_resistance_only() -> None:
    ff = inertia_feed_forward((10.0, -10.0, 0.0), (5.0, 20.0, 7.0), 1.0)
    assert ff == [15.0, 0.0, 0.0]  # more against +; a push through 0 is cut; no τ_ve, nothing


def test_inertia_estimate_converges_to_the_inertia_times_a_constant_acceleration() -> None:
    est, dt, accel = InertiaEstimate(P), 0.001, (0.5, -1.0, 2.0)
    phi, r = 0.2, 0.8
    cs = trig(0.0, phi)
    out = [0.0, 0.0, 0.0]
    for k in range(2000):  # 2 s: many time constants of the 15 Hz filter
        out = est.update(dt, tuple(a * k * dt for a in accel), phi, r, cs)  # type: ignore[arg-type]
    m = joint_inertias(phi, r, 0.6, 0.5, P.schedule_mass_kg, P.mass_kg)
    assert out == pytest.approx([m[j] * accel[j] for j in range(3)], rel=1e-6)
    est.reset()  # the first step after a reset starts at rest: q̈ = 0
    assert est.update(dt, (1.0, 1.0, 1.0), phi, r, cs) == [0.0, 0.0, 0.0]


@settings(max_examples=50, deadline=None)
@given(st.floats(0.01, 2.0), st.floats(0.0005, 0.005))
def test_enable_ramp_rises_smoothly_from_0_to_1_in_its_time(ramp_s: float, dt: float) -> None:
    ramp = EnableRamp(P.with_changes(enable_ramp_s=ramp_s))
    assert ramp.apply(dt, 1.0, 1.0, 1.0, -1.0) == [1.0, 1.0, 1.0, -1.0]  # not started: identity
    ramp.start()
    scales = [ramp.apply(dt, 1.0, 1.0, 1.0, 1.0)[0] for _ in range(math.ceil(ramp_s / dt) + 2)]
    assert all(0.0 <= a <= b <= 1.0 for a, b in itertools.pairwise(scales))
    assert scales[-1] == 1.0 and ramp.progress == 1.0
    assert max(b - a for a, b in itertools.pairwise([0.0, *scales])) <= 1.5 * dt / ramp_s + 1e-12


def test_brake_hysteresis_of_width_0_is_the_identity() -> None:
    off = BrakeHysteresis(P.with_changes(brake_hysteresis_nm=[0.0, 0.0, 0.0]))
    assert not off.active
    assert off.apply(0.3, 0.0, 1.2) == (0.3, 0.0, 1.2)
    on = BrakeHysteresis(P)  # the defaults: yaw and pitch
    w = P.brake_hysteresis_nm[0]
    assert on.apply(0.5, 0.5, 0.5) == (0.5 + w, 0.5 + w, 0.5)  # rising: w more
