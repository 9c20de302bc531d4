"""param_spec: one-line field specs, the generic validator, and what it refuses at import."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bam_msgs_py.param_spec import (
    Bound,
    SpecError,
    check_fields,
    field_specs,
    fmt_number,
    nested,
    spec,
)
from bam_msgs_py.settings import SettingsError, build


@dataclass(frozen=True)
class Inner:
    gain: float = spec(0.5, "a gain", range=(0.0, 1.0), lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Outer:
    rate_hz: int = spec(100, "rate", unit="Hz", range=(1, 1000), read_only=True)
    pose: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.5),
        "pose",
        unit="rad, rad, m",
        range=((-3.0, 3.0), Bound(-1.5, 1.5, lo_open=True, hi_open=True), (0.0, 2.0)),
    )
    weights: tuple[float, ...] = spec((1.0,), "weights", range=(0.0, 5.0))
    mode: Literal["a", "b"] = spec("a", "mode")
    name: str = spec("x", "name")
    inner: Inner = nested(Inner, "inner settings", read_only=True)

    def __post_init__(self) -> None:
        check_fields(self)


def test_bound_text_and_membership() -> None:
    b = Bound(0.0, 1.0, lo_open=True)
    assert b.text == "(0, 1]" and b.open_note() == "0 itself is refused"
    assert not b.contains(0.0) and b.contains(1e-12) and b.contains(1.0) and not b.contains(1.1)
    both = Bound(-1.5, 1.5, True, True)
    assert both.text == "(-1.5, 1.5)" and both.open_note() == "-1.5 and 1.5 itself are refused"
    assert fmt_number(1e9) == "1000000000" and fmt_number(1 / 120) == repr(1 / 120)
    with pytest.raises(TypeError, match="lo > hi"):
        Bound(1.0, 0.0)
    with pytest.raises(TypeError, match="finite"):
        Bound(0.0, float("inf"))


def test_field_specs_read_the_declaration() -> None:
    specs = {f.name: f for f in field_specs(Outer)}
    assert list(specs) == ["rate_hz", "pose", "weights", "mode", "name", "inner.gain"]
    assert specs["rate_hz"].read_only and specs["rate_hz"].unit == "Hz"
    assert specs["rate_hz"].range_text == "[1, 1000]" and specs["rate_hz"].type_text == "int"
    assert specs["pose"].range_text == "[-3, 3] / (-1.5, 1.5) / [0, 2]"
    assert specs["pose"].type_text == "float[3]" and specs["weights"].type_text == "float[]"
    assert specs["weights"].range_text == "each in [0, 5]"
    assert specs["mode"].type_text == '"a" | "b"' and specs["mode"].choices == ("a", "b")
    assert specs["inner.gain"].read_only  # inherited from the nested field
    assert specs["inner.gain"].range_text == "(0, 1]" and not specs["name"].numeric


def test_check_normalises_and_refuses_naming_field_element_and_bound() -> None:
    o = Outer(pose=[0, 0, 1], weights=[1, 2])  # type: ignore[arg-type]
    assert o.pose == (0.0, 0.0, 1.0) and isinstance(o.pose[0], float)
    assert o.weights == (1.0, 2.0)
    assert Outer(pose=np.array([0.0, 0.5, 1.0])).pose == (0.0, 0.5, 1.0)  # type: ignore[arg-type]
    cases = [
        ({"rate_hz": 0}, "rate_hz: must be in [1, 1000], got 0"),
        ({"rate_hz": 1.5}, "rate_hz: expected an integer, got 1.5"),
        ({"rate_hz": True}, "rate_hz: expected an integer, got True"),
        ({"pose": (0.0, 1.5, 1.0)}, "pose[1]: must be in (-1.5, 1.5), got 1.5"),
        ({"pose": (0.0, 0.0)}, "pose: expected 3 values, got 2"),
        ({"pose": (float("nan"), 0.0, 1.0)}, "pose[0]: must be finite, got nan"),
        ({"pose": "abc"}, "pose: expected a list, got 'abc'"),
        ({"weights": (1.0, 6.0)}, "weights[1]: must be in [0, 5], got 6.0"),
        ({"mode": "c"}, "mode: must be one of 'a', 'b', got 'c'"),
        ({"name": 3}, "name: expected a string, got 3"),
        ({"inner": {"gain": 1.0}}, "inner: expected Inner, got {'gain': 1.0}"),
    ]
    for kwargs, message in cases:
        with pytest.raises(SpecError) as err:
            Outer(**kwargs)  # type: ignore[arg-type]
        assert str(err.value) == message
    with pytest.raises(SpecError, match=r"^gain: must be in \(0, 1\], got 0\.0$"):
        Inner(gain=0.0)


def test_settings_errors_carry_the_dotted_key() -> None:
    assert build(Outer, {"inner": {"gain": 1}}).inner.gain == 1.0
    with pytest.raises(SettingsError, match=r"^inner\.gain: must be in \(0, 1\], got 0\.0$"):
        build(Outer, {"inner": {"gain": 0.0}})
    with pytest.raises(SettingsError, match=r"^pose\[2\]: must be in \[0, 2\], got 3\.0$"):
        build(Outer, {"pose": [0.0, 0.0, 3.0]})


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_gain_accepted_exactly_inside_its_range(v: float) -> None:
    if 0.0 < v <= 1.0:
        assert Inner(gain=v).gain == v
    else:
        with pytest.raises(SpecError, match=r"^gain: "):
            Inner(gain=v)


def test_bad_declarations_fail_at_import() -> None:
    with pytest.raises(TypeError, match="outside its range"):
        spec(2.0, "x", range=(0.0, 1.0))
    with pytest.raises(TypeError, match="outside its range"):
        spec((0.0, 3.0), "x", range=((0.0, 1.0), (0.0, 2.0)))
    with pytest.raises(TypeError, match="lo > hi"):
        spec(0.0, "x", range=(1.0, 0.0))

    @dataclass(frozen=True)
    class OpenInt:
        n: int = spec(1, "n", range=(0, 5), lo_open=True)

    with pytest.raises(TypeError, match="integer range must be closed"):
        field_specs(OpenInt)

    @dataclass(frozen=True)
    class WrongCount:
        v: tuple[float, float] = spec((0.0, 0.0), "v", range=((0.0, 1.0),) * 3)

    with pytest.raises(TypeError, match="3 per-element ranges for a field that has 2"):
        field_specs(WrongCount)

    @dataclass(frozen=True)
    class RangedString:
        s: str = spec("a", "s", range=(0.0, 1.0))

    with pytest.raises(TypeError, match="a range needs a numeric field"):
        field_specs(RangedString)
