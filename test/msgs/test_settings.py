"""Typed settings: defaults, overrides, unknown keys, wrong types, ROS params sections."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from bam_msgs_py.settings import SettingsError, build, load_yaml, merge, ros_parameters, to_dict


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    axes: tuple[float, float, float] = (1.0, 2.0, 3.0)


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    count: int = 3
    enabled: bool = True
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        if self.count < 0:
            raise ValueError(f"count must be >= 0, got {self.count}")


def test_defaults_and_nested_override() -> None:
    cfg = build(Outer, {"inner": {"gain": 2}, "count": 5})
    assert cfg.inner.gain == 2.0 and isinstance(cfg.inner.gain, float)
    assert cfg.inner.axes == (1.0, 2.0, 3.0)
    assert cfg.count == 5
    assert to_dict(cfg) == {
        "name": "x",
        "count": 5,
        "enabled": True,
        "inner": {"gain": 2.0, "axes": [1.0, 2.0, 3.0]},
    }
    assert merge(cfg, {"name": "y"}).name == "y"


@pytest.mark.parametrize(
    ("mapping", "match"),
    [
        ({"bogus": 1}, "unknown key 'bogus'"),
        ({"inner": {"bogus": 1}}, "unknown key 'inner.bogus'"),
        ({"count": 1.5}, "count: expected an integer"),
        ({"count": True}, "count: expected an integer"),
        ({"inner": {"gain": "fast"}}, "inner.gain: expected a number"),
        ({"inner": {"gain": float("nan")}}, "must be finite"),
        ({"inner": {"axes": [1, 2]}}, "expected 3 values"),
        ({"enabled": "yes"}, "expected true/false"),
        ({"count": -1}, "count must be >= 0"),
    ],
)
def test_rejections_name_the_key(mapping, match) -> None:
    with pytest.raises(SettingsError, match=match):
        build(Outer, mapping)


def test_ros_parameters_sections(tmp_path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(
        "node_a:\n  ros__parameters:\n    count: 4\n/**:\n  ros__parameters:\n    x: 1\n"
    )
    doc = load_yaml(path)
    assert ros_parameters(doc, "node_a") == {"count": 4}
    assert ros_parameters(doc, "other") == {"x": 1}
    with pytest.raises(SettingsError, match="no 'nope"):
        ros_parameters({"a": {}}, "nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(SettingsError, match="not valid YAML"):
        load_yaml(bad)
