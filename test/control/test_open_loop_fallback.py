"""The open-loop fallback (bam_control.open_loop_fallback): its residual and weight, the blend's
invariants, and the stage inside the controller (docs/CONTROLLER.md, "Open-loop fallback")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import attitude
from bam_control.open_loop_fallback import OpenLoopFallback
from bam_control.params import ControllerParams

DT = 0.001
ON = ControllerParams().with_changes(
    fallback_tau_s=[0.1, 0.1, 0.1], fallback_onset=0.3, fallback_full=0.6, fallback_entry_s=0.0
)
LEVER = (0.76, 0.76, 1.0)
ENGAGED = [False, False, False]


def _observe(f: OpenLoopFallback, steps: int, felt_minus_asked: float) -> None:
    """Each joint resists τ_ve = −10 (N·m, N) with the loop asking b = 12; the user feels
    b + ``felt_minus_asked`` (no inertia)."""
    tau_ve, b = -10.0, 12.0
    for _ in range(steps):
        asked = [b + w * (10.0 - b) for w in f.weights]
        error = [tau_ve + (a + felt_minus_asked) for a in asked]  # e = τ_ve + τ_u, felt = −τ_u
        f.observe(DT, (tau_ve,) * 3, error, (b, b, b), (0.0, 0.0, 0.0), LEVER, ENGAGED)


def test_a_new_brake_starts_at_the_open_loop_and_earns_the_closed_loop() -> None:
    f = OpenLoopFallback(ON)
    assert f.weights == [1.0, 1.0, 1.0] and f.residuals == [0.6, 0.6, 0.6]
    _observe(f, 2000, 0.0)  # renders what it is asked: R decays to 0, w to 0
    assert f.weights == [0.0, 0.0, 0.0] and max(f.residuals) < 1e-6
    _observe(f, 2000, 8.0)  # now 8 more than asked: ρ = 8 / (10 + l·5) ≥ 0.53
    assert all(w > 0.7 for w in f.weights[:2]) and f.weights[2] > 0.5


def test_a_brake_started_at_no_evidence_gets_the_loops_command_until_it_renders_badly() -> None:
    f = OpenLoopFallback(ON.with_changes(fallback_start=0.0))
    assert f.weights == [0.0, 0.0, 0.0] and f.residuals == [0.0, 0.0, 0.0]
    brakes = [0.3, 0.2, 0.1, -0.4]
    assert f.blend(brakes, (0.9, 0.9, 0.9), [False] * 3) == brakes  # the loop's, exactly
    _observe(f, 2000, 0.0)  # renders what it is asked: no evidence stays no evidence
    assert f.weights == [0.0, 0.0, 0.0]
    _observe(f, 2000, 8.0)  # renders 8 more than asked: the weight rises as from R_full
    assert all(w > 0.7 for w in f.weights[:2]) and f.weights[2] > 0.5


def test_a_start_between_sets_its_weight_and_restart_goes_back_to_it() -> None:
    p = ON.with_changes(fallback_start=0.75)  # R = 0.45: halfway between onset 0.3 and full 0.6
    f = OpenLoopFallback(p)
    assert f.residuals == pytest.approx([0.45, 0.45, 0.45], abs=1e-12)
    assert f.weights == pytest.approx([0.5, 0.5, 0.5], abs=1e-12)
    c = InteractionController(p)
    q, qd, f_ve = (0.1, 0.2, 0.8), (0.0, 0.0, 0.0), (-6.0, 5.0, -4.0)
    held = (-attitude(q).T @ np.array(f_ve)).tolist()
    for _ in range(500):
        c.step_lists(DT, q, qd, held, f_ve)
    assert c.fallback_weights[0] < 0.5
    c.restart()
    assert c.fallback_weights == pytest.approx((0.5, 0.5, 0.5), abs=1e-12)


def test_off_is_the_paper_and_the_blend_the_identity() -> None:
    off = OpenLoopFallback(ControllerParams.paper())
    assert off.joints == () and off.weights == [0.0, 0.0, 0.0]
    assert OpenLoopFallback(ControllerParams()).joints == (0, 1)  # the default: the brakes
    assert off.blend([0.3, 0.2, 0.1, -0.4], (0.9, 0.9, 0.9), [False] * 3) == [0.3, 0.2, 0.1, -0.4]
    c = InteractionController(ControllerParams.paper())
    assert "open-loop fallback" not in c.stages
    assert "open-loop fallback" in InteractionController(ON).stages


def test_the_controller_starts_on_mode_off_commands_and_restart_goes_back_there() -> None:
    q, qd, f_u, f_ve = (0.1, 0.2, 0.8), (0.3, -0.2, 0.1), (4.0, -2.0, 3.0), (-6.0, 5.0, -4.0)
    on = InteractionController(ON)
    off = InteractionController(ON.with_changes(mode="off"))
    first = on.step_lists(DT, q, qd, f_u, f_ve)
    assert first.actuator == off.step_lists(DT, q, qd, f_u, f_ve).actuator  # w = 1: off exactly
    assert first.actuator[3] == 0.0  # the motor scaled to 0
    held = (-attitude(q).T @ np.array(f_ve)).tolist()  # the hand feels exactly the VE: e = 0
    for _ in range(3000):
        on.step_lists(DT, q, (0.0, 0.0, 0.0), held, f_ve)
    weights = on.fallback_weights  # linear: |F_comp| holds gravity too, its residual is not 0
    assert weights[:2] == (0.0, 0.0)
    on.reset()  # the weights belong to the brake: a reset keeps them
    assert on.fallback_weights == weights
    on.restart()
    assert on.fallback_weights == (1.0, 1.0, 1.0)


def test_a_joint_in_free_mode_keeps_the_loops_released_brake() -> None:
    """w = 1 (a new brake) but the user pulls away: the free joints get the loop's own command
    (brakes released, the linear axis its motor), not the open loop's, and w stays."""
    q, qd, f_ve = (0.1, 0.2, 0.8), (0.3, -0.2, 0.1), (-6.0, 5.0, -4.0)
    on = InteractionController(ON)
    without = InteractionController(ON.with_changes(fallback_tau_s=(0.0, 0.0, 0.0)))
    off = InteractionController(ON.with_changes(mode="off"))
    leaving = (-4.0, 2.0, -3.0)
    out = on.step_lists(DT, q, qd, leaving, f_ve)
    assert out.free == (True, True, True)
    assert out.actuator == without.step_lists(DT, q, qd, leaving, f_ve).actuator
    assert out.actuator[:2] == [0.0, 0.0]
    assert out.actuator != off.step_lists(DT, q, qd, leaving, f_ve).actuator
    assert on.fallback_weights == (1.0, 1.0, 1.0)


def test_a_contact_after_free_space_is_an_entry_and_gets_the_window() -> None:
    """T_e = 4.5 ms, T_a = 2.5 ms at 1 ms steps: a start in contact and a contact after a gap
    shorter than T_a are no entry; after 3 steps of τ_ve = 0 the next 5 steps of the contact are
    gated (the flags that :meth:`blend` and :meth:`observe` take as free), then the joint's own
    free flag again; a joint that does not fall back is never gated."""
    f = OpenLoopFallback(
        ON.with_changes(
            fallback_tau_s=(0.1, 0.1, 0.0), fallback_entry_s=0.0045, fallback_entry_after_s=0.0025
        )
    )
    contact, out, engaged = (-10.0, 4.0, -3.0), (0.0, 0.0, 0.0), [False, False, False]

    def steps(ff: tuple[float, float, float], n: int) -> list[list[bool]]:
        return [f.gate(DT, ff, engaged) for _ in range(n)]

    assert steps(contact, 3) == [engaged] * 3  # a start in contact
    assert steps(out, 2) + steps(contact, 2) == [engaged] * 4  # 2 ms of free space: too short
    assert steps(out, 3) == [engaged] * 3
    assert steps(contact, 7) == [[True, True, False]] * 5 + [engaged] * 2
    assert f.gate(DT, contact, [True, False, True]) == [True, False, True]  # its free flags
    steps(out, 3)
    assert f.gate(DT, (-10.0, 0.0, -3.0), engaged) == [True, False, False]  # only yaw enters
    f.reset()
    assert steps(contact, 1) == [engaged]  # a restart is no free space


def test_a_contact_is_entered_on_the_loops_command_then_blended() -> None:
    """w = 1 (a new brake): during the entry window the controller commands what it does without
    the fallback (the loop's state does not depend on the stage) and its residuals stay; after
    it, the open loop's brakes (mode "off"'s) and no motor; a step without a VE arms the next
    contact's window."""
    p = ON.with_changes(fallback_entry_s=0.0045, fallback_entry_after_s=0.0025)
    q, qd, f_u, f_ve = (0.1, 0.2, 0.8), (0.3, -0.2, 0.1), (4.0, -2.0, 3.0), (-6.0, 5.0, -4.0)
    on = InteractionController(p)
    without = InteractionController(p.with_changes(fallback_tau_s=(0.0, 0.0, 0.0)))
    off = InteractionController(p.with_changes(mode="off"))

    def both(ve: tuple[float, float, float] | None) -> tuple[list[float], list[float]]:
        return (
            on.step_lists(DT, q, qd, f_u, ve).actuator,
            without.step_lists(DT, q, qd, f_u, ve).actuator,
        )

    for _ in range(3):  # the hand starts outside the VE
        both(None)
    for _ in range(5):
        got, loop = both(f_ve)
        assert got == loop and got != off.step_lists(DT, q, qd, f_u, f_ve).actuator
    assert on.fallback_weights == (1.0, 1.0, 1.0)  # R not updated in the window
    got, loop = both(f_ve)
    assert got[:3] == off.step_lists(DT, q, qd, f_u, f_ve).actuator[:3] and got[3] == 0.0
    assert got != loop
    for _ in range(3):  # the hand leaves the VE: the next contact is an entry again
        both(None)
    for _ in range(5):
        got, loop = both(f_ve)
        assert got == loop
    got, loop = both(f_ve)
    assert got != loop


def test_fallback_parameters_are_checked() -> None:
    with pytest.raises(ValueError, match="fallback_full"):
        ControllerParams(fallback_onset=0.6, fallback_full=0.6)
    with pytest.raises(ValueError, match="fallback_tau_s"):
        ControllerParams(fallback_tau_s=(-1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="fallback_entry_s"):
        ControllerParams(fallback_entry_s=-0.1)
    with pytest.raises(ValueError, match="fallback_entry_after_s"):
        ControllerParams(fallback_entry_after_s=11.0)


LIMIT = 1.7
command = st.floats(0.0, LIMIT)


@settings(max_examples=200, deadline=None)
@given(
    brakes=st.tuples(command, command, command),
    open_loop=st.tuples(command, command, command),
    motor=st.floats(-0.5, 0.5),
    free=st.tuples(st.booleans(), st.booleans(), st.booleans()),
    pushes=st.lists(
        st.tuples(st.floats(-30.0, 30.0), st.floats(0.0, 30.0), st.floats(-20.0, 20.0)),
        min_size=1,
        max_size=40,
    ),
    tau_s=st.floats(0.001, 2.0),
    onset=st.floats(0.0, 2.0),
    span=st.floats(0.01, 2.0),
)
def test_weights_stay_in_0_1_and_the_blend_never_raises_the_motor_or_leaves_the_commands(
    brakes: tuple[float, float, float],
    open_loop: tuple[float, float, float],
    motor: float,
    free: tuple[bool, bool, bool],
    pushes: list[tuple[float, float, float]],
    tau_s: float,
    onset: float,
    span: float,
) -> None:
    p = ControllerParams(
        fallback_tau_s=(tau_s, tau_s, tau_s), fallback_onset=onset, fallback_full=onset + span
    )
    f = OpenLoopFallback(p)
    for tau_ve, b, err in pushes:
        f.observe(DT, (tau_ve,) * 3, [err] * 3, (b, b, b), (err / 2,) * 3, LEVER, ENGAGED)
        assert all(0.0 <= w <= 1.0 for w in f.weights)
        assert all(r >= 0.0 for r in f.residuals)
        out = f.blend([*brakes, motor], open_loop, list(free))
        for j in range(3):  # between its two commands, so within [0, limit]
            assert min(brakes[j], open_loop[j]) <= out[j] <= max(brakes[j], open_loop[j])
        assert abs(out[3]) <= abs(motor) and out[3] * motor >= 0.0  # never more motor
        for j in range(3):
            if free[j] or f.weights[j] == 0.0:  # a free joint keeps the loop's command
                assert out[j] == brakes[j]
            elif f.weights[j] == 1.0:
                assert out[j] == open_loop[j]
        if free[2]:
            assert out[3] == motor
