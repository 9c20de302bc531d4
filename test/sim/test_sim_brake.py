"""The brake truth (bam_sim.brake): current in, capacity out — curve, hysteresis, lag, drag; and
that the brake only ever dissipates in the plant."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_sim.brake import BrakeBank, static_torque_nm
from bam_sim.params import BrakeParams, PlantParams
from bam_sim.plant import SimulatedBAM

P = BrakeParams(torque_scale=(1.0, 1.0, 1.0))
"""The unit the driver's table is measured on (the mounted units' torque_scale differ)."""


def settle(bank: BrakeBank, current: float, steps: int = 500) -> float:
    """Hold ``current`` on brake 0 until the lag has settled; its capacity (N·m)."""
    bank.set_current(current, current, current)
    cap = 0.0
    for _ in range(steps):
        cap = bank.advance(0.001)[0]
    return cap


def test_static_curve_threshold_linear_region_and_saturation() -> None:
    t = [static_torque_nm(P, x) for x in np.linspace(0.0, P.rated_current_A, 200)]
    assert t[0] == 0.0
    assert all(b > a for a, b in itertools.pairwise(t))  # strictly increasing
    # below the threshold little torque, above it the slope k, then saturation
    k = P.torque_per_amp_NmpA
    assert static_torque_nm(P, P.threshold_current_A) < 0.5 * k * P.threshold_current_A
    mid = [static_torque_nm(P, x) for x in (0.08, 0.09)]
    assert (mid[1] - mid[0]) / 0.01 == pytest.approx(k, rel=0.1)
    top = [static_torque_nm(P, x) for x in (0.49, 0.5)]
    assert (top[1] - top[0]) / 0.01 < 0.5 * k
    assert static_torque_nm(P, 100.0) == pytest.approx(P.saturation_torque_nm - P.residual_drag_nm)
    assert static_torque_nm(P, 0.2, scale=0.5) == pytest.approx(0.5 * static_torque_nm(P, 0.2))


def test_lag_reaches_63_percent_after_tau() -> None:
    bank = BrakeBank(P)
    bank.set_current(0.3, 0.3, 0.3)
    final = P.residual_drag_nm + static_torque_nm(P, bank.magnetizing_currents_A()[0])
    for _ in range(round(P.time_constant_s / 1e-4)):
        cap = bank.advance(1e-4)[0]
    frac = (cap - P.residual_drag_nm) / (final - P.residual_drag_nm)
    assert frac == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_major_loop_branches_are_the_hysteresis_width_apart_in_current() -> None:
    bank = BrakeBank(P)
    for _ in range(2):  # condition on the major loop
        settle(bank, P.rated_current_A, 50)
        settle(bank, 0.0, 50)
    rising = settle(bank, 0.25)
    x_rise = bank.magnetizing_currents_A()[0]
    settle(bank, P.rated_current_A)
    falling = settle(bank, 0.25)
    x_fall = bank.magnetizing_currents_A()[0]
    assert falling > rising
    assert x_fall - x_rise == pytest.approx(P.hysteresis_A, rel=1e-9)


def test_remanence_grows_with_the_peak_current() -> None:
    remanence = []
    for peak in (0.002, 0.01, 0.02, 0.1):
        bank = BrakeBank(P)
        settle(bank, peak, 10)
        remanence.append(settle(bank, 0.0))
    assert remanence[0] == pytest.approx(P.residual_drag_nm)  # a tiny peak leaves nothing
    assert all(b > a for a, b in itertools.pairwise(remanence))
    assert remanence[-1] == pytest.approx(
        P.residual_drag_nm + static_torque_nm(P, P.hysteresis_A / 2), rel=1e-6
    )


def test_amplifier_clamps_and_reports_the_coil_current() -> None:
    bank = BrakeBank(P)
    bank.set_current(0.1, 7.0, 0.0)
    np.testing.assert_allclose(bank.coil_currents_A(), [0.1, P.rated_current_A, 0.0])


@settings(max_examples=60, deadline=None)
@given(
    currents=st.lists(st.tuples(*[st.floats(0.0, 0.8)] * 3), min_size=1, max_size=40),
    scale=st.tuples(*[st.floats(0.05, 2.0)] * 3),
    hyst=st.floats(0.0, 0.1),
)
def test_capacity_stays_between_drag_and_the_unit_saturation(currents, scale, hyst) -> None:
    p = BrakeParams(torque_scale=scale, hysteresis_A=hyst)
    bank = BrakeBank(p)
    top = [p.residual_drag_nm + s * (p.saturation_torque_nm - p.residual_drag_nm) for s in scale]
    for c in currents:
        bank.set_current(*c)
        for _ in range(5):
            caps = bank.advance(0.002)
            for cap, hi in zip(caps, top, strict=True):
                assert p.residual_drag_nm <= cap <= hi + 1e-12


@settings(max_examples=40, deadline=None)
@given(
    currents=st.lists(st.tuples(*[st.floats(0.0, 0.5)] * 3), min_size=2, max_size=12),
    hand=st.tuples(st.floats(-40.0, 40.0), st.floats(-40.0, 40.0), st.floats(-40.0, 40.0)),
    qd0=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-1.5, 1.5)),
    seed=st.integers(0, 2**31),
)
def test_brakes_only_dissipate_and_the_ledger_closes(currents, hand, qd0, seed) -> None:
    """Any current sequence, any push: the brakes' work never increases, the ledger closes."""
    plant = SimulatedBAM(PlantParams(), seed=seed, qd0=qd0)
    prev = 0.0
    for k in range(600):
        c = currents[k * len(currents) // 600]
        plant.step(0.001, [*c, 0.0], hand)
        e = plant.energy()
        assert e.work_brakes_J <= prev + 1e-12
        prev = e.work_brakes_J
    assert abs(e.residual_J) < 1e-9
