"""Enable ramp: compensation and force feedback ramp in, never step (no bump felt)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams

Q = (0.0, 0.3, 0.8)
QD = (0.0, 0.0, 0.2)
F_U = (12.0, 0.0, 0.0)  # the hand pushes outward along r
F_VE = (-10.0, 0.0, -4.0)  # base frame; opposes the motion


@pytest.mark.parametrize("mode", ["on", "off"])
def test_commands_ramp_in_smoothly_after_enable(mode):
    params = ControllerParams(mode=mode, enable_ramp_s=0.2)
    steady = InteractionController(params)
    ramped = InteractionController(params)
    ramped.start_ramp()
    assert ramped.ramp == 0.0
    dt = 1e-3
    history = []
    for _ in range(400):
        full = steady.step(dt, Q, QD, F_U, F_VE).actuator
        out = ramped.step(dt, Q, QD, F_U, F_VE).actuator
        history.append((out, full))
    first_out, first_full = history[0]
    assert np.all(np.abs(first_out) <= 1e-4 * np.abs(first_full) + 1e-12)
    ratios = [np.max(np.abs(o)) / max(np.max(np.abs(f)), 1e-12) for o, f in history]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(ratios))
    # The largest change of any command between two periods stays a small part of its size.
    steps = np.max(np.abs(np.diff([o for o, _ in history[:200]], axis=0)), axis=0)
    assert np.all(steps <= 0.01 * np.max(np.abs([f for _, f in history]), axis=0) + 1e-12)
    np.testing.assert_allclose(history[-1][0], history[-1][1])
    assert ramped.ramp == 1.0


def test_zero_ramp_time_means_a_step():
    ctrl = InteractionController(ControllerParams(enable_ramp_s=0.0))
    ctrl.start_ramp()
    assert ctrl.ramp == 1.0


def test_negative_ramp_time_is_rejected():
    with pytest.raises(ValueError, match="enable_ramp_s"):
        ControllerParams(enable_ramp_s=-1.0)
