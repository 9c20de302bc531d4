"""The driver's brake table (bam_driver.brake_lut) and its measurement on the simulated brake
(bam_sim.brake_dynamometer): what every backend uses to turn torques into currents."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bam_driver.brake_lut import BrakeLut, BrakeLutParams
from bam_driver.node_settings import load_driver_config
from bam_msgs_py.settings import SettingsError
from bam_sim.backend import SimBackend
from bam_sim.brake_dynamometer import lut_errors, measure_lut
from bam_sim.params import BrakeParams, SimParams

TABLE = BrakeLutParams((0.01, 0.11, 1.01), (0.0, 0.1, 0.5))


def test_interpolates_and_clamps() -> None:
    lut = BrakeLut(TABLE)
    assert lut.current(0.0) == 0.0  # below the drag: no current
    assert lut.current(float("nan")) == 0.0
    assert lut.current(0.06) == pytest.approx(0.05)
    assert lut.current(0.56) == pytest.approx(0.3)
    assert lut.current(5.0) == 0.5  # clamped to the table
    for t in (0.02, 0.3, 0.9):
        assert lut.torque(lut.current(t)) == pytest.approx(t)
    assert lut.max_torque_nm == 1.01 and lut.max_current_a == 0.5


@pytest.mark.parametrize(
    ("torque", "current", "message"),
    [
        ((0.0, 1.0), (0.0,), "same length"),
        ((0.5, 0.5), (0.0, 0.1), "strictly ascending"),
        ((0.0, 1.0), (0.2, 0.1), "ascending"),
        ((0.0, -1.0), (0.0, 0.1), "must be in"),
    ],
)
def test_bad_tables_are_refused(torque, current, message) -> None:
    with pytest.raises(ValueError, match=message):
        BrakeLutParams(torque, current)


def test_measured_table_is_the_conditioned_rising_branch() -> None:
    brake = BrakeParams(torque_scale=(1.0, 1.0, 1.0))  # the unit the table is measured on
    m = measure_lut(brake, points=11, sweep_s=20.0)
    t, c = m.table.torque_nm, m.table.current_a
    assert all(b > a for a, b in itertools.pairwise(t))
    assert c[0] == 0.0 and c[-1] == pytest.approx(brake.rated_current_A)
    # after conditioning the brake keeps a remanence at 0 A: the first entry is above the drag
    assert t[0] > brake.residual_drag_nm
    # the table renders right on a rising command, too strong on a falling one (hysteresis)
    errs = lut_errors(brake, m.table)
    assert errs["rising_mean"] == pytest.approx(1.0, abs=0.03)
    assert errs["falling_mean"] > 1.05
    # deterministic for a seed, not for another
    again = measure_lut(brake, points=11, sweep_s=20.0)
    assert again.table == m.table
    assert measure_lut(brake, points=11, sweep_s=20.0, seed=1).table != m.table


def test_a_weaker_unit_renders_less_than_its_table() -> None:
    brake = BrakeParams()
    table = measure_lut(brake, points=11, sweep_s=20.0).table
    weak = dataclasses.replace(brake, torque_scale=(0.6, 0.6, 0.6))
    assert lut_errors(weak, table)["rising_mean"] == pytest.approx(0.6, abs=0.05)


def test_sim_backend_turns_torques_into_currents_through_the_table() -> None:
    be = SimBackend(SimParams(), seed=0, operator_enabled=False, brake_lut=TABLE)
    be.apply(np.array([0.06, 0.56, 5.0, 0.01]))
    be.advance(0.001)
    cur = be.read().currents
    assert cur[:3] == pytest.approx([0.05, 0.3, 0.5])
    be.apply_currents([0.2, 0.0, 0.1], 0.0)  # the brake board's path: currents as they are
    be.advance(0.001)
    assert be.read().currents[:3] == pytest.approx([0.2, 0.0, 0.1])


def test_a_table_below_the_brake_limit_is_refused_at_load() -> None:
    low = {"brake_max_torque_nm": 1.7, "brake_lut": {"torque_nm": [0.0, 1.0], "current_a": [0, 1]}}
    with pytest.raises(SettingsError, match="below brake_max_torque_nm"):
        load_driver_config(low)
    params, settings = load_driver_config({**low, "brake_max_torque_nm": 1.0})
    assert settings.brake_lut.torque_nm[-1] >= params.brake_max_torque_nm


@given(
    torque=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(BrakeLutParams().torque_nm),
        st.floats(-0.1, 2.0),
    )
)
def test_the_table_law_is_the_bisection_over_the_array_form_too(torque: float) -> None:
    """lut_current (the law the batch kernel calls on arrays) = the segment bisect_right finds,
    for the lists the table keeps and the arrays the kernel passes; NaN gets the first current."""
    from bisect import bisect_right

    from bam_driver.brake_lut import lut_current

    lut = BrakeLut()
    t, c, s = lut._t, lut._c, lut._slope
    if not torque > t[0]:
        want = c[0]
    else:
        k = bisect_right(t, torque) - 1
        want = c[-1] if k >= len(t) - 1 else c[k] + (torque - t[k]) * s[k]
    assert lut.current(torque) == want
    assert lut_current(np.array(t), np.array(c), np.array(s), torque) == want
