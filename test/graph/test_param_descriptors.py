"""Every node publishes each parameter's spec in its ParameterDescriptor: asked over the real
``describe_parameters`` service of each node process, from a test node."""

from __future__ import annotations

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import DescribeParameters, ListParameters
from rclpy.parameter import Parameter

from bam_bringup.config_registry import NODE_PARAMETERS
from bam_msgs_py.parameters import ParameterSpec, parameter_specs

pytestmark = pytest.mark.ros

NODES = {
    "bam_driver": ["driver", *DRIVER_ARGS],
    "bam_controller": ["controller", *CONTROLLER_ARGS],
    "bam_ve_viscous": ["viscous", *VE_ARGS],
    "bam_ve_coulomb": ["coulomb", *VE_ARGS],
    "bam_ve_wall": ["wall", *VE_ARGS],
    "bam_ve_free": ["free", *VE_ARGS],
    "bam_task": ["task", "--ros-args", "--params-file", "config/task.yaml"],
}
ROS_OWN = {"use_sim_time", "start_type_description_service"}
"""Parameters rclpy declares on every node (not ours)."""
_NUMERIC = {Parameter.Type.DOUBLE, Parameter.Type.INTEGER}
_NUMERIC_ARRAY = {Parameter.Type.DOUBLE_ARRAY, Parameter.Type.INTEGER_ARRAY}


def describe(ros_context, node: str) -> dict[str, ParameterDescriptor]:
    """Every parameter of ``node`` (list_parameters) with its descriptor (describe_parameters)."""
    listed = ros_context.call(
        ListParameters,
        f"/{node}/list_parameters",
        ListParameters.Request(prefixes=[], depth=0),
        resend_s=5.0,
    )
    names = list(listed.result.names)
    resp = ros_context.call(
        DescribeParameters,
        f"/{node}/describe_parameters",
        DescribeParameters.Request(names=names),
        resend_s=5.0,
    )
    return dict(zip(names, resp.descriptors, strict=True))


def assert_publishes_spec(d: ParameterDescriptor, s: ParameterSpec) -> None:
    f = s.field
    assert d.type == s.type_.value, s.name
    assert d.read_only == f.read_only, s.name
    assert d.description == s.description and f.description, s.name
    if s.type_ in _NUMERIC:  # every numeric scalar has its range in the descriptor
        rng = d.floating_point_range if s.type_ == Parameter.Type.DOUBLE else d.integer_range
        assert len(rng) == 1, f"{s.name}: no range in {d}"
        assert (rng[0].from_value, rng[0].to_value) == (f.bound.lo, f.bound.hi), s.name
        if f.bound.is_open:
            assert f"in {f.bound.text}: {f.bound.open_note()}" in d.additional_constraints
    elif s.type_ in _NUMERIC_ARRAY:  # arrays: per-element ranges in the constraints text
        assert not d.floating_point_range and not d.integer_range
        want = " / ".join(b.text for b in f.element_bounds) if f.element_bounds else f.bound.text
        assert want in d.additional_constraints, f"{s.name}: {d.additional_constraints!r}"
    if f.choices is not None:
        assert "one of " + ", ".join(map(repr, f.choices)) in d.additional_constraints
    if f.constraints:
        assert f.constraints in d.additional_constraints


@pytest.mark.parametrize("node", list(NODES))
def test_every_parameter_publishes_its_spec(launch, ros_context, node):
    proc = launch(NODES[node])
    proc.wait_for_output("ready")
    descriptors = describe(ros_context, node)
    specs = [s for cls in NODE_PARAMETERS[node] for s in parameter_specs(cls)]
    assert set(descriptors) - ROS_OWN == {s.name for s in specs}, "undeclared or unspecified"
    for s in specs:
        assert_publishes_spec(descriptors[s.name], s)
    structural = [s for s in specs if s.read_only]
    if node == "bam_driver":  # everything is fixed at start-up
        assert structural == specs
    elif node == "bam_task":
        assert {s.name for s in structural} == {"rate_hz", "sim_config"}
    elif node == "bam_controller":  # lifting the bound (6) is a start-up decision (README)
        assert {s.name for s in structural} == {"allow_kc_above_bound"}
    else:
        assert structural == []
    if structural:  # a set of a structural parameter is refused, the value stays
        s = structural[0]
        value = list(s.default) if s.is_array else s.default
        [res] = ros_context.set_parameters(node, {s.name: value})
        assert not res.successful and "read-only" in res.reason, res.reason
    assert proc.stop() == 0


def test_kc_range_published_and_enforced(launch, ros_context):
    proc = launch(["controller", *CONTROLLER_ARGS])
    proc.wait_for_output("ready")
    node = "bam_controller"
    resp = ros_context.call(
        DescribeParameters,
        f"/{node}/describe_parameters",
        DescribeParameters.Request(names=["kc"]),
        resend_s=5.0,
    )
    [d] = resp.descriptors
    print(f"describe {node} kc: {d}")  # shown with -s; the report quotes it
    assert d.type == Parameter.Type.DOUBLE.value and not d.read_only
    [rng] = d.floating_point_range
    assert (rng.from_value, rng.to_value, rng.step) == (0.0, 1.0, 0.0)
    assert d.additional_constraints.startswith(
        "in (0, 1]: 0 itself is refused; at most the passivity bound (6)"
    )
    assert d.description.startswith("compensation gain Kc of (2)")
    [zero] = ros_context.set_parameters(node, {"kc": 0.0})  # inside ROS's closed range
    assert not zero.successful and zero.reason == "kc: must be in (0, 1], got 0.0"
    [above] = ros_context.set_parameters(node, {"kc": 1.5})  # rclpy refuses from the range
    assert not above.successful and "out of range" in above.reason
    [bound] = ros_context.set_parameters(node, {"kc": 0.9})  # in range, above the bound (6)
    assert not bound.successful and "passivity bound (6)" in bound.reason
    assert ros_context.get_parameters(node, ["kc"])["kc"] == pytest.approx(0.704)
    [ok] = ros_context.set_parameters(node, {"kc": 0.5})
    assert ok.successful, ok.reason
    assert ros_context.get_parameters(node, ["kc"])["kc"] == pytest.approx(0.5)
    assert proc.stop() == 0
