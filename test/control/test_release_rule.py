"""The "filtered" release rule's state machine, stepped with fake time (pitch axis, r = 1 m).

At q = (0, 0, 1) the VE force F along +z is along e_φ, so (Jᵀ f_ve)_pitch = F·r > 0; the hand
pushing into the wall has f_u,z = −push (sensor z = e_φ), and the rule's g equals push (N)."""

from __future__ import annotations

import numpy as np

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams

DT = 0.001
Q = (0.0, 0.0, 1.0)
QD0 = (0.0, 0.0, 0.0)  # the brake holds the arm: zero velocity throughout
F_VE = (0.0, 0.0, 20.0)


def _run(c: InteractionController, pushes: list[float]) -> list[bool]:
    """Step with the hand pushing `push` N into the wall each period; pitch free flags."""
    return [c.step(DT, Q, QD0, (0.0, 0.0, -p), F_VE).free[1] for p in pushes]


def _filtered(**kw: float) -> InteractionController:
    return InteractionController(ControllerParams(release_rule="filtered", **kw))


def test_starts_engaged_and_holds_while_pushing() -> None:
    c = _filtered()
    assert not any(_run(c, [10.0] * 500))
    assert c.release_state[1][1] is True


def test_hysteresis_small_pull_does_not_release() -> None:
    c = _filtered()
    _run(c, [10.0] * 200)
    assert not any(_run(c, [-0.3] * 1000))  # above release_release_n = −0.5 N


def test_release_at_zero_velocity_after_filter_and_dwell() -> None:
    c = _filtered(release_tau_s=0.0, release_dwell_s=0.05)
    _run(c, [10.0] * 100)
    free = _run(c, [-2.0] * 100)
    k = free.index(True)
    assert 48 <= k <= 51, k  # the dwell (50 periods) with no filter lag
    out = c.step(DT, Q, QD0, (0.0, 0.0, 2.0), F_VE)
    assert out.u[1] == 0.0 and out.actuator[1] == 0.0
    assert c.integrators[0][1] == 0.0 and c.integrators[1][1] == 0.0


def test_filter_time_constant_delays_release() -> None:
    c = _filtered(release_tau_s=0.02, release_dwell_s=0.0)
    _run(c, [0.0] * 50)
    k = _run(c, [-2.0] * 200).index(True)
    # y = −2 (1 − e^{−t/τ}) reaches −0.5 at t = τ ln(4/3) ≈ 5.8 ms
    assert 4 <= k <= 8, k


def test_short_pull_shorter_than_dwell_does_not_release() -> None:
    c = _filtered(release_tau_s=0.0, release_dwell_s=0.05)
    _run(c, [10.0] * 50)
    assert not any(_run(c, [-3.0] * 40 + [5.0] * 10 + [-3.0] * 40))


def test_reengage_needs_the_engage_threshold() -> None:
    c = _filtered(release_tau_s=0.0, release_dwell_s=0.0)
    _run(c, [-2.0] * 10)
    assert all(_run(c, [1.5] * 200))  # between release (−0.5) and engage (2.0): stays free
    assert not _run(c, [2.5] * 3)[-1]


def test_no_chatter_on_noisy_push_near_zero() -> None:
    """A light, noisy contact (mean 0.5 N, 1 N white noise): the paper's sign test toggles
    hundreds of times, the filtered rule at most once."""
    rng = np.random.default_rng(4)
    pushes = (0.5 + rng.normal(0.0, 1.0, 3000)).tolist()
    paper = _run(InteractionController(ControllerParams()), pushes)
    filt = _run(_filtered(), pushes)
    sw = lambda x: int(np.count_nonzero(np.diff(np.array(x, dtype=int))))  # noqa: E731
    assert sw(paper) > 100
    assert sw(filt) <= 1


def test_paper_rule_is_the_default_and_ignores_filter_settings() -> None:
    rng = np.random.default_rng(1)
    a = InteractionController(ControllerParams())
    b = InteractionController(
        ControllerParams(release_tau_s=0.3, release_engage_n=9.0, release_dwell_s=1.0)
    )
    for _ in range(300):
        fu = rng.normal(0.0, 8.0, 3)
        fve = rng.normal(0.0, 20.0, 3)
        qd = rng.normal(0.0, 0.2, 3)
        oa, ob = a.step(DT, Q, qd, fu, fve), b.step(DT, Q, qd, fu, fve)
        assert np.array_equal(oa.actuator, ob.actuator) and oa.free == ob.free
