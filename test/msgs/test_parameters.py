"""ROS 2 parameters from a settings dataclass: declare, override, read back, validate on set."""

from __future__ import annotations

import dataclasses
import json
import re
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import rclpy
from param_demo_node import NODE_NAME, DemoSettings, Limits
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from bam_msgs_py.param_spec import Bound, check_fields, spec
from bam_msgs_py.parameters import (
    ParameterBinding,
    ParameterSettingsError,
    parameter_specs,
    read_parameters,
)
from bam_msgs_py.settings import to_dict

pytestmark = pytest.mark.ros  # the module imports rclpy

DEMO_NODE = Path(__file__).with_name("param_demo_node.py")


@pytest.fixture
def make_node():
    """Nodes in a private context of the test process (no executor: set_parameters is direct)."""
    contexts: list[tuple[Context, list]] = []

    def make(overrides=None, args=None):
        ctx = Context()
        rclpy.init(context=ctx, args=args)
        node = rclpy.create_node("param_test", context=ctx, parameter_overrides=overrides)
        contexts.append((ctx, [node]))
        return node

    yield make
    for ctx, nodes in contexts:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=ctx)


def bind(node, **kwargs):
    changes: list[DemoSettings] = []
    binding = ParameterBinding(node, DemoSettings(), on_change=changes.append, **kwargs)
    return binding, changes


def test_declares_types_ranges_descriptions_read_only(make_node):
    node = make_node()
    binding, _ = bind(node)
    assert binding.value == DemoSettings()
    assert binding.names == [
        "gain",
        "rate_hz",
        "enabled",
        "mode",
        "weights",
        "tags",
        "limits.lo",
        "limits.hi",
    ]
    d = node.describe_parameter("gain")
    assert d.type == ParameterType.PARAMETER_DOUBLE and not d.read_only
    assert d.description == "stiffness [N/m]"
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0, 100)
    d = node.describe_parameter("rate_hz")
    assert d.type == ParameterType.PARAMETER_INTEGER and d.read_only
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 5000)
    d = node.describe_parameter("weights")
    assert d.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert d.additional_constraints == "each element in [0, 5]; yaw, pitch, linear"
    assert node.describe_parameter("tags").type == ParameterType.PARAMETER_STRING_ARRAY
    assert node.get_parameter("tags").value == []
    assert node.describe_parameter("mode").additional_constraints == "one of 'viscous', 'wall'"
    assert node.get_parameter("limits.lo").value == -1.0
    assert read_parameters(node, DemoSettings()) == binding.value


@dataclass(frozen=True)
class SpecDemo:
    """Declared with param_spec.spec: an open end, per-element ranges, a read-only int."""

    kc: float = spec(0.7, "gain", range=(0.0, 1.0), lo_open=True, constraints="below the bound")
    q: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.5),
        "pose",
        unit="rad, rad, m",
        range=((-3.0, 3.0), Bound(-1.5, 1.5, lo_open=True, hi_open=True), (0.0, 2.0)),
    )
    n: int = spec(3, "count", range=(1, 10), read_only=True)

    def __post_init__(self) -> None:
        check_fields(self)


def test_spec_descriptor_open_end_per_element_ranges_read_only(make_node):
    node = make_node()
    binding = ParameterBinding(node, SpecDemo())
    d = node.describe_parameter("kc")
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0, 1)
    assert d.additional_constraints == "in (0, 1]: 0 itself is refused; below the bound"
    assert not d.read_only and d.description == "gain"
    [res] = node.set_parameters([Parameter("kc", value=0.0)])  # in ROS's closed range, not ours
    assert not res.successful and res.reason == "kc: must be in (0, 1], got 0.0"
    [res] = node.set_parameters([Parameter("kc", value=1.5)])  # rclpy's own range check
    assert not res.successful and "out of range" in res.reason
    [res] = node.set_parameters([Parameter("kc", value=1.0)])
    assert res.successful and binding.value.kc == 1.0
    d = node.describe_parameter("q")
    assert not d.floating_point_range and d.description == "pose [rad, rad, m]"
    assert d.additional_constraints == "element i in [-3, 3] / (-1.5, 1.5) / [0, 2]"
    [res] = node.set_parameters([Parameter("q", value=[0.0, 1.5, 1.0])])
    assert not res.successful and res.reason == "q[1]: must be in (-1.5, 1.5), got 1.5"
    d = node.describe_parameter("n")
    assert d.read_only and (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 10)
    assert binding.value == SpecDemo(kc=1.0)


def test_overrides_replace_defaults_and_ints_widen_to_float(make_node):
    node = make_node(
        [
            Parameter("gain", value=5),  # an int for a float field
            Parameter("weights", value=[1, 2, 3]),
            Parameter("limits.hi", value=3.5),
            Parameter("tags", value=["a", "b"]),
            Parameter("rate_hz", value=500),  # read-only still takes its start-up override
        ]
    )
    binding, _ = bind(node)
    v = binding.value
    assert v.gain == 5.0 and isinstance(v.gain, float)
    assert v.weights == (1.0, 2.0, 3.0) and v.limits == Limits(-1.0, 3.5)
    assert v.tags == ("a", "b") and v.rate_hz == 500


def test_invalid_overrides_fail_at_start_up(make_node):
    with pytest.raises(InvalidParameterValueException):  # scalar range: rclpy itself
        bind(make_node([Parameter("gain", value=500.0)]))
    with pytest.raises(ParameterSettingsError, match=r"weights\[1\]: must be in \[0, 5\], got 7"):
        bind(make_node([Parameter("weights", value=[1.0, 7.0, 1.0])]))
    with pytest.raises(ParameterSettingsError, match=r"must be < limits\.hi"):  # __post_init__
        bind(make_node([Parameter("limits.lo", value=0.0), Parameter("limits.hi", value=0.0)]))
    with pytest.raises(ParameterSettingsError, match="one of"):
        bind(make_node([Parameter("mode", value="spring")]))


def test_accepted_set_updates_value_and_calls_hook(make_node):
    node = make_node()
    binding, changes = bind(node)
    [res] = node.set_parameters([Parameter("gain", value=3.0)])
    assert res.successful
    assert binding.value.gain == 3.0 and changes == [binding.value]
    [res] = node.set_parameters([Parameter("gain", value=4)])  # int widened by the pre-set hook
    assert res.successful and binding.value.gain == 4.0 and node.get_parameter("gain").value == 4.0
    res = node.set_parameters_atomically(
        [Parameter("mode", value="wall"), Parameter("limits.lo", value=-2.0)]
    )
    assert res.successful and binding.value.mode == "wall" and binding.value.limits.lo == -2.0
    assert len(changes) == 3


@pytest.mark.parametrize(
    ("params", "reason"),
    [
        ([Parameter("gain", value=-1.0)], "out of range"),  # rclpy's descriptor check
        ([Parameter("weights", value=[1.0, 9.0, 1.0])], r"weights\[1\]"),
        ([Parameter("mode", value="spring")], "one of"),
        ([Parameter("rate_hz", value=10)], "read-only"),
        ([Parameter("gain", value="high")], "Wrong parameter type"),
        ([Parameter("weights", value=[1.0, 1.0])], "expected 3 values"),
        ([Parameter("mode", value="wall"), Parameter("gain", value=0.5)], "wall mode needs gain"),
        ([Parameter("limits.lo", value=0.0), Parameter("limits.hi", value=0.0)], "must be <"),
    ],
)
def test_rejected_set_keeps_old_value(make_node, params, reason):
    node = make_node()
    binding, changes = bind(node)
    before = {p.name: node.get_parameter(p.name).value for p in params}
    res = node.set_parameters_atomically(params)
    assert not res.successful
    assert re.search(reason, res.reason), res.reason
    assert binding.value == DemoSettings() and changes == []
    assert {n: node.get_parameter(n).value for n in before} == before


def test_user_validate_and_unrelated_parameters(make_node):
    node = make_node()

    def validate(m):  # dataclasses.replace + an extra, node-specific rule
        if m["gain"] > 50.0:
            raise ValueError("gain above 50 needs the expert mode")
        return dataclasses.replace(DemoSettings(), **{**m, "limits": Limits(**m["limits"])})

    changes: list[DemoSettings] = []
    binding = ParameterBinding(node, DemoSettings(), validate=validate, on_change=changes.append)
    [res] = node.set_parameters([Parameter("gain", value=60.0)])
    assert not res.successful and "expert mode" in res.reason and binding.value.gain == 2.0
    node.declare_parameter("other", 1)
    [res] = node.set_parameters([Parameter("other", value=2)])
    assert res.successful and changes == []
    [res] = node.set_parameters([Parameter("gain", value=40.0)])
    assert res.successful and changes[-1].gain == 40.0 and isinstance(changes[-1].weights, tuple)


def test_prefix_and_close(make_node):
    node = make_node()
    b = ParameterBinding(node, Limits(), prefix="wall.limits")
    assert b.names == ["wall.limits.lo", "wall.limits.hi"]
    b.close()
    [res] = node.set_parameters([Parameter("wall.limits.lo", value=-3.0)])
    assert res.successful and b.value.lo == -1.0  # no longer tracked after close()


def test_unsupported_field_types():
    @dataclass(frozen=True)
    class Bad:
        x: float | None = None

    with pytest.raises(TypeError, match="cannot be a ROS parameter"):
        parameter_specs(Bad)

    @dataclass(frozen=True)
    class Mixed:
        t: tuple[float, int] = (1.0, 2)

    with pytest.raises(TypeError, match="only tuples of one"):
        parameter_specs(Mixed)

    @dataclass(frozen=True)
    class BadRange:
        x: float = field(default=1.0, metadata={"range": (2.0, 1.0)})

    with pytest.raises(TypeError, match="lo > hi"):
        parameter_specs(BadRange)


def test_params_file_via_ros_args_in_process(make_node, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("param_test:\n  ros__parameters:\n    gain: 9\n    limits:\n      lo: -4.0\n")
    binding, _ = bind(make_node(args=["--ros-args", "--params-file", str(f)]))
    assert binding.value.gain == 9.0 and binding.value.limits.lo == -4.0


PARAMS_YAML = f"""\
{NODE_NAME}:
  ros__parameters:
    gain: 7
    rate_hz: 500
    weights: [0.5, 1.5, 2.5]
    tags: ["x"]
    limits:
      hi: 4.0
"""


def test_params_file_overrides_defaults_in_a_real_node(launch, ros_context, tmp_path):
    params = tmp_path / "demo.yaml"
    params.write_text(PARAMS_YAML)
    proc = launch.python(DEMO_NODE, "--ros-args", "--params-file", params)
    settings = json.loads(proc.wait_for_output(r"SETTINGS (\{.*\})").group(1))
    expected = to_dict(
        dataclasses.replace(
            DemoSettings(),
            gain=7.0,
            rate_hz=500,
            weights=(0.5, 1.5, 2.5),
            tags=("x",),
            limits=Limits(-1.0, 4.0),
        )
    )
    assert settings == expected
    proc.wait_for_output("READY")

    got = ros_context.get_parameters(NODE_NAME, ["gain", "rate_hz", "weights", "limits.hi", "mode"])
    assert got["gain"] == 7.0 and got["rate_hz"] == 500 and got["limits.hi"] == 4.0
    assert list(got["weights"]) == [0.5, 1.5, 2.5] and got["mode"] == "viscous"

    # Over the parameter service: refused sets keep the value, an accepted one reaches the hook.
    bad_range, read_only = ros_context.set_parameters(NODE_NAME, {"gain": -5.0, "rate_hz": 10})
    assert not bad_range.successful and "out of range" in bad_range.reason
    assert not read_only.successful and "read-only" in read_only.reason
    [low] = ros_context.set_parameters(NODE_NAME, {"gain": 0.5})
    assert low.successful
    [wall] = ros_context.set_parameters(NODE_NAME, {"mode": "wall"})
    assert not wall.successful and "wall mode needs gain" in wall.reason
    [ok] = ros_context.set_parameters(NODE_NAME, {"gain": 9.0})
    assert ok.successful
    changed = json.loads(proc.wait_for_output(r"CHANGED (\{.*\"gain\": 9\.0.*\})").group(1))
    assert changed["mode"] == "viscous" and changed["rate_hz"] == 500
    assert ros_context.get_parameters(NODE_NAME, ["gain", "mode"]) == {
        "gain": 9.0,
        "mode": "viscous",
    }
    assert proc.stop() == 0  # SIGINT: a clean exit


def test_bad_params_file_stops_the_node_at_start_up(launch, tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text(
        textwrap.dedent(f"""\
        {NODE_NAME}:
          ros__parameters:
            limits: {{lo: 0.0, hi: 0.0}}
        """)
    )
    proc = launch.python(DEMO_NODE, "--ros-args", "--params-file", params)
    assert proc.wait() == 3
    assert re.search(r"SETTINGS ERROR: .*limits\.lo \(0\.0\) must be < limits\.hi", proc.output())
