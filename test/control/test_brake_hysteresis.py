"""bam_control.brake_hysteresis.InversePlay: the inverse of a play (backlash) operator on the
brake command (Sec. 3: the brakes' hysteresis)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.brake_hysteresis import TURN_FRACTION, InversePlay

W = 0.025
LIMIT = 1.69


def _play(width: float, commands: list[float]) -> list[float]:
    """The play operator y ← clip(y, c − w, c + w), y ≥ 0, from y = 0 (the brake's backlash)."""
    y, out = 0.0, []
    for c in commands:
        y = max(min(max(y, c - width), c + width), 0.0)
        out.append(y)
    return out


torques = st.lists(st.floats(0.0, 2.0 * LIMIT, allow_nan=False), min_size=1, max_size=200)


@settings(max_examples=60, deadline=None)
@given(desired=torques, width=st.floats(0.0, 0.2))
def test_commands_stay_in_range_and_zero_stays_zero(desired: list[float], width: float) -> None:
    inv = InversePlay(width, LIMIT)
    for b in desired:
        c = inv(b)
        assert 0.0 <= c <= LIMIT
        if b == 0.0:
            assert c == 0.0  # a released brake stays released


@settings(max_examples=60, deadline=None)
@given(desired=st.lists(st.floats(0.0, LIMIT, allow_nan=False), min_size=1, max_size=200))
def test_a_play_of_width_zero_is_the_identity_on_its_range(desired: list[float]) -> None:
    """What lets the controller skip the zero-width plays: on [0, limit] the command is the
    desired torque itself, bit for bit, whatever came before."""
    inv = InversePlay(0.0, LIMIT)
    for b in desired:
        assert inv(b).hex() == b.hex()


@settings(max_examples=60, deadline=None)
@given(desired=st.lists(st.floats(W, LIMIT - W, allow_nan=False), min_size=1, max_size=200))
def test_the_play_of_the_commands_follows_the_desired_torque_within_the_turn_margin(
    desired: list[float],
) -> None:
    """Away from the clamps, play(inverse(b)) = b up to the margin ε = TURN_FRACTION·w a turn
    needs before it is recognised."""
    inv = InversePlay(W, LIMIT)
    rendered = _play(W, [inv(b) for b in desired])
    for b, y in zip(desired, rendered, strict=True):
        assert abs(y - b) <= TURN_FRACTION * W + 1e-12


def test_rising_adds_w_falling_takes_it_and_small_noise_does_not_turn_it() -> None:
    inv = InversePlay(W, LIMIT)
    assert inv(0.5) == pytest.approx(0.5 + W)
    assert inv(0.6) == pytest.approx(0.6 + W)
    # noise below the turn margin around the level: still rising, no 2w steps
    for b in (0.6 - 0.2 * W, 0.6, 0.6 - 0.1 * W):
        assert inv(b) == pytest.approx(b + W)
    assert inv(0.5) == pytest.approx(0.5 - W)  # fell by more than ε: falling
    assert inv(0.5 + 0.2 * W) == pytest.approx(0.5 + 0.2 * W - W)  # still falling
    assert inv(0.55) == pytest.approx(0.55 + W)  # rose by more than ε from the low: rising
    assert inv(LIMIT) == LIMIT  # clamped to the brake's limit
    assert InversePlay(0.0, LIMIT)(0.3) == 0.3  # width 0: no compensation


@pytest.mark.parametrize("width, limit", [(-0.01, 1.0), (float("nan"), 1.0), (0.01, 0.0)])
def test_bad_settings_are_refused(width: float, limit: float) -> None:
    with pytest.raises(ValueError, match="inverse play"):
        InversePlay(width, limit)
