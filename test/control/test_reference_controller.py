"""Differential test: InteractionController against the numpy reference of docs/CONTROLLER.md
(test/control/reference_controller.py) on random trajectories, random stage selections and
random parameters within their spec ranges (hypothesis).

Tolerance: 1e-9 relative + 1e-9 absolute (N·m, N). Not bit-exact, by design of the reference: it
forms Jᵀ and Jᵀ A as matrix products where the controller uses their closed forms (Jᵀ A = diag(r
cos φ, r, 1)), the sigmoid of (1) in the paper's exponential form where the controller uses tanh,
and the widened band edge as (1+η)(|τ|+w) where the controller adds (1+η)w to (1+η)|τ|: each
differs by an ulp or so, and the integrators carry that along a trajectory (the largest
difference seen is reported by ``test_reference_agreement_is_far_inside_the_tolerance``). The
inputs are continuous random values, so no comparison of the law sits on its threshold.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from controller_trajectories import trajectory
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_controller import ReferenceController

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams

RTOL = ATOL = 1e-9


def _vec(draw: Any, lo: float, hi: float) -> tuple[float, float, float]:
    return tuple(draw(st.floats(lo, hi)) for _ in range(3))  # type: ignore[return-value]


@st.composite
def controller_params(draw: Any) -> tuple[ControllerParams, bool]:
    """Random gains within their spec ranges, each stage on or off (with random settings), the
    mode off now and then; and whether the enable ramp is started."""
    kp, ki = _vec(draw, 0.0, 8.0), _vec(draw, 0.0, 40.0)
    extra = _vec(draw, 0.0, 100.0)
    ch: dict[str, Any] = {
        "kp": kp,
        "ki": ki,
        "kis": tuple(kp[j] * ki[j] + extra[j] for j in range(3)),
        "eta": _vec(draw, 0.0, 1.0),
        "mode": draw(st.sampled_from(["on"] * 9 + ["off"])),
        "derivative_filter_hz": draw(st.floats(1.0, 100.0)),
    }
    on = st.booleans()
    if draw(on):
        ch["inertia_ff_gain"] = draw(st.floats(0.01, 2.0))
    if draw(on):
        ch.update(
            fs_hat_n=draw(st.floats(1.0, 20.0)),
            static_gain=draw(st.floats(0.0, 1.0)),
            static_speed_mps=draw(st.floats(0.001, 0.1)),
            static_band_n=draw(st.floats(0.5, 5.0)),
        )
    if draw(on):
        ch["inertia_band_gain"] = _vec(draw, 0.0, 5.0)
    if draw(on):
        lo = draw(st.floats(0.1, 1.0))
        ch.update(
            gain_schedule="inertia",
            schedule_ratio_min=lo,
            schedule_ratio_max=lo + draw(st.floats(0.0, 2.0)),
            schedule_ref_radius_m=draw(st.floats(0.3, 1.2)),
        )
    if draw(on):
        release = draw(st.floats(-5.0, 1.0))
        ch.update(
            release_rule="filtered",
            release_tau_s=draw(st.floats(0.0, 0.05)),
            release_release_n=release,
            release_engage_n=release + draw(st.floats(0.1, 5.0)),
            release_dwell_s=draw(st.floats(0.0, 0.02)),
        )
    if draw(on):
        ch["free_speed_mps"] = draw(st.floats(0.0, 0.5))
    if draw(on):
        ch.update(
            brake_gain_tau_s=tuple(draw(st.sampled_from([0.0, 0.05, 0.25, 2.0])) for _ in "ypl"),
            brake_gain_min_speed_mps=draw(st.floats(0.0, 0.2)),
            brake_gain_floor_n=draw(st.floats(1.0, 10.0)),
        )
    if draw(on):
        ch["brake_hysteresis_nm"] = _vec(draw, 0.0, 0.1)
    if draw(on):
        onset = draw(st.floats(0.0, 1.0))
        ch.update(
            fallback_tau_s=tuple(draw(st.sampled_from([0.0, 0.01, 0.2, 1.0])) for _ in "ypl"),
            fallback_onset=onset,
            fallback_full=onset + draw(st.floats(0.05, 1.0)),
            fallback_floor_n=draw(st.floats(1.0, 10.0)),
            fallback_start=draw(st.sampled_from([0.0, 0.9, 1.0])),
            fallback_entry_s=draw(st.sampled_from([0.0, 0.0035, 0.02])),
            fallback_entry_after_s=draw(st.sampled_from([0.0, 0.0015])),
        )
    ramp = draw(on)
    if ramp:
        ch["enable_ramp_s"] = draw(st.floats(0.01, 0.2))
    return ControllerParams.paper(**ch), ramp


def _run(p: ControllerParams, ramp: bool, seed: int, dt: float, steps: int = 150) -> float:
    """Step both over one trajectory, assert agreement, return the largest relative deviation."""
    fast, ref = InteractionController(p), ReferenceController(p)
    if ramp:
        fast.start_ramp()
        ref.start_ramp()
    worst = 0.0
    for k, (q, qd, f_u, f_ve) in enumerate(trajectory(seed, steps, dt)):
        got = fast.step_lists(dt, q, qd, f_u, f_ve)
        want = ref.step(dt, q, qd, f_u, f_ve)
        where = f"step {k} of seed {seed}, stages {fast.stages}"
        assert got.free == want["free"], where
        assert got.motor_mode == want["motor_mode"], where
        for name in ("actuator", "u", "u_raw", "error", "f_comp"):
            a, b = np.asarray(getattr(got, name), float), np.asarray(want[name], float)
            np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=f"{name}, {where}")
            worst = max(worst, float(np.max(np.abs(a - b) / (np.abs(b) + 1.0))))
    return worst


@settings(max_examples=12, deadline=None)
@given(
    params=controller_params(),
    seed=st.integers(0, 2**32 - 1),
    dt=st.sampled_from([0.0005, 0.001, 0.002]),
)
def test_controller_agrees_with_the_reference(params: Any, seed: int, dt: float) -> None:
    p, ramp = params
    _run(p, ramp, seed, dt)


@pytest.mark.slow
def test_reference_agreement_is_far_inside_the_tolerance() -> None:
    """The defaults (most stages on) and every stage on, 2 s each: the deviation is near the
    ulp level, not near the tolerance."""
    every = ControllerParams().with_changes(
        inertia_ff_gain=0.5,
        gain_schedule="inertia",
        release_rule="filtered",
        brake_gain_tau_s=[0.25, 0.25, 0.25],
        fallback_tau_s=[0.2, 0.2, 0.2],
        fallback_onset=0.1,
        fallback_full=0.3,
        fallback_entry_s=0.05,
        fallback_entry_after_s=0.0015,
    )
    worst = max(
        _run(p, True, seed, 0.001, 2000) for p, seed in ((ControllerParams(), 1), (every, 2))
    )
    assert worst < 1e-12, worst
