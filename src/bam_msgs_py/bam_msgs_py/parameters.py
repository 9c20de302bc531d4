"""ROS 2 parameters from frozen settings dataclasses (declare, read back, validate on set).

A core's settings are a frozen dataclass (validated in ``__post_init__``). A node turns it into
ROS 2 parameters with one call and gets a validated instance back; a later ``ros2 param set`` is
checked against the same rules and either rejected (the old value stays) or handed to the node.

Field metadata convention (every key optional)::

    @dataclass(frozen=True)
    class ViscousSettings:
        damping: float = field(default=20.0, metadata={
            "description": "Viscous damping b of f = -b·v",   # → ParameterDescriptor.description
            "unit": "N·s/m",                                  # appended to the description
            "range": (0.0, 200.0),                            # inclusive; FloatingPointRange /
            "step": 0.0,                                      #   IntegerRange (0 = continuous)
            "read_only": False,                               # True: structural, set at start-up
            "constraints": "must stay below the passivity bound",  # additional_constraints text
        })
        axes: tuple[int, ...] = field(default=(0, 1, 2), metadata={"read_only": True})
        rate_hz: int = field(default=1000, metadata={"range": (1, 5000), "read_only": True})

Types: ``float`` → DOUBLE, ``int`` → INTEGER, ``bool`` → BOOL, ``str`` / ``Literal[...]`` →
STRING (or the literal's type), ``tuple[X, ...]`` / ``tuple[X, X, X]`` → X_ARRAY, a nested
dataclass → its fields under ``name.`` (YAML nesting in a params file means the same). Optional
fields are not supported (a ROS parameter cannot be None). Ranges are enforced by rclpy for
scalars and by this module for every element of an array. An integer given for a float parameter
(``gain: 2`` in YAML, ``-p gain:=2``, ``ros2 param set ... 2``) is accepted as 2.0.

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
import math
import typing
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
    """How one dataclass field maps to one ROS parameter."""

    name: str
    """Full parameter name (prefix and nested fields joined with ``.``)."""
    path: tuple[str, ...]
    """Field names from the top dataclass down to this field."""
    type_: Parameter.Type
    element: type
    """Python type of the value (of each element for arrays)."""
    is_array: bool
    default: Any
    range: tuple[float, float] | None
    read_only: bool
    description: str
    choices: tuple[Any, ...] | None = None
    """Allowed values of a Literal field."""
    constraints: str = ""
    """Free text from the ``constraints`` metadata key."""

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor declared for this parameter."""
        d = ParameterDescriptor()
        d.description = self.description
        d.read_only = self.read_only
        constraints = []
        if self.range is not None:
            lo, hi = self.range
            if self.type_ == Parameter.Type.DOUBLE:
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
                ]
            elif self.type_ == Parameter.Type.INTEGER:
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                constraints.append(f"every element in [{lo}, {hi}]")
        if self.choices is not None:
            constraints.append("one of " + ", ".join(repr(c) for c in self.choices))
        if self.constraints:
            constraints.append(self.constraints)
        d.additional_constraints = "; ".join(constraints)
        return d


def _element_of(hint: Any, where: str) -> tuple[type, bool, tuple[Any, ...] | None]:
    """(python element type, is_array, literal choices) of a field's type hint."""
    origin = typing.get_origin(hint)
    if hint in _SCALAR:
        return hint, False, None
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        kinds = {type(c) for c in choices}
        if len(kinds) != 1 or next(iter(kinds)) not in _SCALAR:
            raise TypeError(f"{where}: Literal values must share one of str/int/float/bool")
        return next(iter(kinds)), False, choices
    if origin is tuple:
        args = typing.get_args(hint)
        elems = {args[0]} if len(args) == 2 and args[1] is Ellipsis else set(args)
        if len(elems) == 1 and next(iter(elems)) in _ARRAY:
            return next(iter(elems)), True, None
        raise TypeError(f"{where}: only tuples of one of float/int/bool/str are supported")
    raise TypeError(f"{where}: type {hint!r} cannot be a ROS parameter")


def parameter_specs(cls: type, prefix: str = "") -> list[ParameterSpec]:
    """The parameters a settings dataclass (class or instance) declares, in field order."""
    instance = cls if not isinstance(cls, type) else None
    cls = type(cls) if instance is not None else cls
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    specs: list[ParameterSpec] = []

    def walk(klass: type, obj: Any, path: tuple[str, ...]) -> None:
        hints = typing.get_type_hints(klass)
        for f in dataclasses.fields(klass):
            if not f.init:
                continue
            sub = (*path, f.name)
            name = ".".join(((prefix,) if prefix else ()) + sub)
            hint = hints[f.name]
            if obj is not None:
                default = getattr(obj, f.name)
            elif f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                raise TypeError(f"{name}: a settings field needs a default")
            if dataclasses.is_dataclass(hint):
                walk(hint, default, sub)
                continue
            element, is_array, choices = _element_of(hint, name)
            meta = f.metadata or {}
            rng = meta.get("range")
            if rng is not None:
                lo, hi = rng
                if not lo <= hi:
                    raise TypeError(f"{name}: range {rng} has lo > hi")
            description = str(meta.get("description", ""))
            if meta.get("unit"):
                description = f"{description} [{meta['unit']}]".strip()
            spec = ParameterSpec(
                name=name,
                path=sub,
                type_=(_ARRAY if is_array else _SCALAR)[element],
                element=element,
                is_array=is_array,
                default=_to_python(default, element, is_array),
                range=None if rng is None else (rng[0], rng[1]),
                read_only=bool(meta.get("read_only", False)),
                description=description,
                choices=choices,
                constraints=str(meta.get("constraints", "")),
            )
            specs.append(spec)

    walk(cls, instance, ())
    return specs


def _to_python(value: Any, element: type, is_array: bool) -> Any:
    """A parameter value as the dataclass stores it (arrays as tuples, int → float widening)."""
    if is_array:
        return tuple(_to_python(v, element, False) for v in value)
    if element is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _check_value(spec: ParameterSpec, value: Any) -> str | None:
    """Why ``value`` is not acceptable for ``spec`` (None if it is)."""
    items = value if spec.is_array else (value,)
    for i, v in enumerate(items):
        where = f"{spec.name}[{i}]" if spec.is_array else spec.name
        if spec.element is float and not math.isfinite(v):
            return f"{where}: must be finite, got {v}"
        if spec.range is not None:
            lo, hi = spec.range
            if not lo <= v <= hi:
                return f"{where}: {v} is out of range [{lo}, {hi}]"
        if spec.choices is not None and v not in spec.choices:
            return f"{where}: must be one of {spec.choices}, got {v!r}"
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
    values = {s.name: _to_python(node.get_parameter(s.name).value, s.element, s.is_array)
              for s in specs}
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
        return [
            _widen(self._by_name[p.name], p) if p.name in self._by_name else p for p in params
        ]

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
