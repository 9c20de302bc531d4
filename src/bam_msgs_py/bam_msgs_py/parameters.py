"""ROS 2 parameters from frozen settings dataclasses (declare, read back, validate on set).

A core's settings are a frozen dataclass whose fields carry their spec
(:mod:`bam_msgs_py.param_spec`: description, unit, range, read-only, constraints; validated by
``check_fields`` in ``__post_init__``). A node turns it into ROS 2 parameters with one call and
gets a validated instance back; a later ``ros2 param set`` is checked against the same spec and
rules and either rejected (the old value stays) or handed to the node.

Declaring a field (one line each, see :func:`bam_msgs_py.param_spec.spec`)::

    @dataclass(frozen=True)
    class ViscousSettings:
        damping: float = spec(20.0, "viscous damping b of f = -b·v", unit="N·s/m",
                              range=(0.0, 200.0))
        axes: tuple[int, ...] = spec((0, 1, 2), "rendered axes", range=(0, 2), read_only=True)
        rate_hz: int = spec(1000, "loop rate", unit="Hz", range=(1, 5000), read_only=True)

        def __post_init__(self) -> None:
            check_fields(self)

Each parameter's ``ParameterDescriptor`` comes from that spec (:meth:`ParameterSpec.descriptor`):
``description`` (with the unit in brackets), ``read_only``, a ``FloatingPointRange`` /
``IntegerRange`` for a numeric scalar, and ``additional_constraints`` for what a ROS range
cannot say: an open end (``kc`` in (0, 1] publishes the closed range [0, 1] and "0 itself is
refused"), the range of every element of an array, a Literal's choices, the cross-field rules
(``constraints``). So ``ros2 param describe /bam_controller kc`` shows the range the validator
enforces.

Types: ``float`` → DOUBLE, ``int`` → INTEGER, ``bool`` → BOOL, ``str`` / ``Literal[...]`` →
STRING (or the literal's type), ``tuple[X, ...]`` / ``tuple[X, X, X]`` → X_ARRAY, a nested
dataclass → its fields under ``name.`` (YAML nesting in a params file means the same). Optional
fields are not supported (a ROS parameter cannot be None). Closed scalar ranges are enforced by
rclpy; open ends and the elements of arrays by the same spec check here. An integer given for a
float parameter (``gain: 2`` in YAML, ``-p gain:=2``, ``ros2 param set ... 2``) is accepted as
2.0. Raw ``field(metadata={...})`` with the keys ``description``, ``unit``, ``range``,
``lo_open``, ``hi_open``, ``read_only``, ``constraints`` means the same as :func:`spec`.

Usage in a node::

    self._params = ParameterBinding(
        self, ViscousSettings(),
        validate=lambda m: settings.merge(ViscousSettings(), m),  # the default; may raise
        on_change=self._on_params,          # called with the new instance after a set succeeded
    )
    self._params.value                      # the current, validated ViscousSettings

``validate`` receives the whole candidate as a nested mapping (same shape as the params file's
``ros__parameters``; arrays as tuples) and returns the dataclass or raises (``ValueError``,
``TypeError``, ``SettingsError``); the message becomes the rejection reason. Overrides from
``--ros-args --params-file FILE`` or ``-p name:=value`` replace the defaults at declaration; an
invalid override raises :class:`ParameterSettingsError` from the constructor, so a node fails at
start-up instead of running with a bad setting. ``on_change`` runs in the executor thread that
served the set request; hand the new instance to a real-time thread by a single attribute
assignment and do not raise.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from bam_msgs_py import settings as _settings
from bam_msgs_py.names import ContractError
from bam_msgs_py.param_spec import FieldSpec, SpecError, field_specs

T = TypeVar("T")

_SCALAR = {
    float: Parameter.Type.DOUBLE,
    int: Parameter.Type.INTEGER,
    bool: Parameter.Type.BOOL,
    str: Parameter.Type.STRING,
}
_ARRAY = {
    float: Parameter.Type.DOUBLE_ARRAY,
    int: Parameter.Type.INTEGER_ARRAY,
    bool: Parameter.Type.BOOL_ARRAY,
    str: Parameter.Type.STRING_ARRAY,
}


class ParameterSettingsError(ContractError):
    """Parameters that do not make a valid settings instance (message names the parameter)."""


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """How one dataclass field (its :class:`~bam_msgs_py.param_spec.FieldSpec`) maps to one ROS
    parameter."""

    field: FieldSpec
    type_: Parameter.Type

    @property
    def name(self) -> str:
        """Full parameter name (prefix and nested fields joined with ``.``)."""
        return self.field.name

    @property
    def path(self) -> tuple[str, ...]:
        """Field names from the top dataclass down to this field."""
        return self.field.path

    @property
    def element(self) -> type:
        """Python type of the value (of each element for arrays)."""
        return self.field.element

    @property
    def is_array(self) -> bool:
        return self.field.is_array

    @property
    def default(self) -> Any:
        return self.field.default

    @property
    def read_only(self) -> bool:
        return self.field.read_only

    @property
    def description(self) -> str:
        """The spec's description with its unit in brackets."""
        f = self.field
        return f"{f.description} [{f.unit}]".strip() if f.unit else f.description

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor declared for this parameter (module docstring)."""
        f = self.field
        d = ParameterDescriptor()
        d.description = self.description
        d.read_only = f.read_only
        constraints = []
        if not f.is_array and f.bound is not None:
            b = f.bound
            if self.type_ == Parameter.Type.DOUBLE:
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(b.lo), to_value=float(b.hi), step=0.0)
                ]
            elif self.type_ == Parameter.Type.INTEGER:
                d.integer_range = [IntegerRange(from_value=int(b.lo), to_value=int(b.hi), step=0)]
            if b.is_open:
                constraints.append(f"in {b.text}: {b.open_note()}")
        elif f.element_bounds is not None:
            constraints.append("element i in " + " / ".join(b.text for b in f.element_bounds))
        elif f.bound is not None:
            constraints.append(f"each element in {f.bound.text}")
        if f.choices is not None:
            constraints.append("one of " + ", ".join(repr(c) for c in f.choices))
        if f.constraints:
            constraints.append(f.constraints)
        d.additional_constraints = "; ".join(constraints)
        return d


def parameter_specs(cls: type, prefix: str = "") -> list[ParameterSpec]:
    """The parameters a settings dataclass (class or instance) declares, in field order."""
    return [
        ParameterSpec(f, (_ARRAY if f.is_array else _SCALAR)[f.element])
        for f in field_specs(cls, prefix)
    ]


def _to_python(value: Any, element: type, is_array: bool) -> Any:
    """A parameter value as the dataclass stores it (arrays as tuples, int → float widening)."""
    if is_array:
        return tuple(_to_python(v, element, False) for v in value)
    if element is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _check_value(spec: ParameterSpec, value: Any) -> str | None:
    """Why ``value`` is not acceptable for ``spec`` (None if it is): the spec's own check."""
    try:
        spec.field.check(value, spec.name)
    except SpecError as exc:
        return str(exc)
    return None


def _nest(flat_by_path: Mapping[tuple[str, ...], Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for path, value in flat_by_path.items():
        d = out
        for key in path[:-1]:
            d = d.setdefault(key, {})
        d[path[-1]] = value
    return out


def _widen(spec: ParameterSpec, param: Parameter) -> Parameter:
    """INTEGER(_ARRAY) given for a DOUBLE(_ARRAY) parameter → the same numbers as doubles."""
    if spec.type_ == Parameter.Type.DOUBLE and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if spec.type_ == Parameter.Type.DOUBLE_ARRAY and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


def declare_parameters(node: Node, defaults: Any, prefix: str = "") -> list[ParameterSpec]:
    """Declare one parameter per (nested) field of the dataclass instance ``defaults``.

    Overrides (params file, ``-p``) replace the defaults; rclpy rejects out-of-range scalars,
    wrong types and the like with its own exceptions. Returns the specs declared.
    """
    specs = parameter_specs(defaults, prefix)
    overrides: Mapping[str, Parameter] = getattr(node, "_parameter_overrides", {}) or {}
    for spec in specs:
        value: Any = list(spec.default) if spec.is_array else spec.default
        ignore_override = False
        if spec.name in overrides:
            widened = _widen(spec, overrides[spec.name])
            if widened is not overrides[spec.name]:
                value, ignore_override = widened.value, True
        if spec.is_array and len(value) == 0:
            # An empty list has no element type; declare the type, then set the empty value.
            node.declare_parameter(spec.name, spec.type_, spec.descriptor(), ignore_override)
            if node.get_parameter_or(spec.name).type_ == Parameter.Type.NOT_SET:
                node.set_parameters([Parameter(spec.name, spec.type_, [])])
        else:
            node.declare_parameter(spec.name, value, spec.descriptor(), ignore_override)
    return specs


def _default_validate(defaults: T) -> Callable[[Mapping[str, Any]], T]:
    def validate(mapping: Mapping[str, Any]) -> T:
        return _settings.merge(defaults, mapping)

    return validate


def read_parameters(
    node: Node,
    defaults: T,
    prefix: str = "",
    validate: Callable[[Mapping[str, Any]], T] | None = None,
) -> T:
    """The settings instance made of the node's (declared) parameters for ``defaults``' fields.

    Raises :class:`ParameterSettingsError` when a value is out of range or ``validate`` refuses.
    """
    specs = parameter_specs(defaults, prefix)
    values = {
        s.name: _to_python(node.get_parameter(s.name).value, s.element, s.is_array) for s in specs
    }
    return _build(specs, values, validate or _default_validate(defaults))


def _build(
    specs: Sequence[ParameterSpec],
    values: Mapping[str, Any],
    validate: Callable[[Mapping[str, Any]], T],
) -> T:
    for spec in specs:
        problem = _check_value(spec, values[spec.name])
        if problem:
            raise ParameterSettingsError(problem)
    try:
        return validate(_nest({s.path: values[s.name] for s in specs}))
    except (ValueError, TypeError) as exc:
        if isinstance(exc, ParameterSettingsError):
            raise
        raise ParameterSettingsError(str(exc)) from exc


class ParameterBinding(Generic[T]):
    """Declares ``defaults``' parameters on ``node``, keeps the validated instance, guards sets.

    - :attr:`value`: the current settings instance (replaced only after a successful set).
    - A set of any of these parameters builds a candidate from the current values plus the new
      ones, checks ranges, and calls ``validate``; on failure the set is refused with the reason
      (``SetParametersResult(successful=False, reason=...)``) and nothing changes.
    - After rclpy has stored an accepted set, ``on_change(new_instance)`` is called.
    """

    def __init__(
        self,
        node: Node,
        defaults: T,
        *,
        prefix: str = "",
        validate: Callable[[Mapping[str, Any]], T] | None = None,
        on_change: Callable[[T], None] | None = None,
    ) -> None:
        self._node = node
        self._validate = validate or _default_validate(defaults)
        self._on_change = on_change
        self.specs = declare_parameters(node, defaults, prefix)
        self._by_name = {s.name: s for s in self.specs}
        self._values = {
            s.name: _to_python(node.get_parameter(s.name).value, s.element, s.is_array)
            for s in self.specs
        }
        self._value: T = _build(self.specs, self._values, self._validate)
        self._pending: tuple[dict[str, Any], T] | None = None
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    @property
    def value(self) -> T:
        """The current validated settings."""
        return self._value

    @property
    def names(self) -> list[str]:
        """Names of the parameters this binding owns."""
        return list(self._by_name)

    def close(self) -> None:
        """Unregister the callbacks (the parameters stay declared)."""
        self._node.remove_pre_set_parameters_callback(self._pre_set)
        self._node.remove_on_set_parameters_callback(self._on_set)
        self._node.remove_post_set_parameters_callback(self._post_set)

    # -- callbacks (run in the executor thread serving the parameter service)

    def _pre_set(self, params: list[Parameter]) -> list[Parameter]:
        return [_widen(self._by_name[p.name], p) if p.name in self._by_name else p for p in params]

    def _candidate(self, params: Sequence[Parameter]) -> dict[str, Any] | None:
        mine = [p for p in params if p.name in self._by_name]
        if not mine:
            return None
        values = dict(self._values)
        for p in mine:
            spec = self._by_name[p.name]
            values[p.name] = _to_python(p.value, spec.element, spec.is_array)
        return values

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        try:
            values = self._candidate(params)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=f"invalid value: {exc}")
        if values is None:
            return SetParametersResult(successful=True)
        try:
            candidate = _build(self.specs, values, self._validate)
        except ParameterSettingsError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (values, candidate)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        values = self._candidate(params)
        if values is None:
            return
        pending, self._pending = self._pending, None
        if pending is not None and pending[0] == values:
            candidate = pending[1]
        else:  # another on-set callback ran between; rebuild from what was actually stored
            candidate = _build(self.specs, values, self._validate)
        self._values, self._value = values, candidate
        if self._on_change is not None:
            try:
                self._on_change(candidate)
            except Exception as exc:  # the set already happened; report, do not propagate
                self._node.get_logger().error(f"parameter on_change hook failed: {exc!r}")
