"""One spec per settings field, and the one validator derived from it (no ROS import).

A settings class is a frozen dataclass; the dataclass *is* the spec. Each field is declared in
one line: its name, type and default are the field's, the rest is metadata written by
:func:`spec`::

    @dataclass(frozen=True)
    class Gains:
        kc: float = spec(0.704, "compensation gain Kc of (2)", range=(0.0, 1.0), lo_open=True)
        kp: Vec3 = spec((1.0, 1.0, 1.0), "Kp of (10), Table III", range=(0.0, 100.0))
        q_min: Vec3 = spec((-1.57, -0.7, 0.25), "lower end stops", unit="rad, rad, m",
                           range=((-pi, pi), Bound(-pi / 2, pi / 2, True, True), (0.0, 5.0)))
        mode: Literal["on", "off"] = spec("on", "control on or open loop")
        rate_hz: float = spec(1000.0, "loop rate", unit="Hz", range=(1.0, 1e4), read_only=True)
        guard: GuardParams = nested(GuardParams, "the passivity guard")

        def __post_init__(self) -> None:
            check_fields(self)          # types, finiteness, ranges, choices, lengths (the spec)
            ...                         # then only the rules that involve several fields

From that one declaration:

- :func:`check_fields` (called first in ``__post_init__``) normalises values (an int for a float
  field becomes a float, a list a tuple) and refuses a wrong type, a wrong length, a non-finite
  number, a value outside its range or a value not among a ``Literal``'s choices with a
  :class:`SpecError` (a ValueError) naming the field, the element and the bound, e.g.
  ``kc: must be in (0, 1], got 0.0``;
- :func:`field_specs` lists the (nested) fields as :class:`FieldSpec`: the ROS parameter binding
  (:mod:`bam_msgs_py.parameters`) declares each one with a ParameterDescriptor from it (range,
  read-only, description, unit); the configuration reference (docs/CONFIG.md) is rendered from
  it; the tests compare it with ``config/*.yaml`` key by key.

Ranges are closed unless ``lo_open`` / ``hi_open`` say otherwise (``kc`` is in (0, 1]); an
array's range applies to every element, or ``range`` is a tuple with one range per element. Every
bound is finite. Integer fields have closed ranges only (write ``(1, n)`` for "> 0").
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Bound",
    "FieldSpec",
    "SpecError",
    "check_fields",
    "field_specs",
    "fmt_number",
    "nested",
    "spec",
]

_SCALARS = (float, int, bool, str)


class SpecError(ValueError):
    """A field value the spec refuses; ``field`` is its name (``kp[1]`` for an element)."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


def fmt_number(value: float) -> str:
    """A bound as people write it, never rounded: ``0``, ``1``, ``0.704``, ``1000000``."""
    v = float(value)
    if v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    return repr(v)


@dataclass(frozen=True, slots=True)
class Bound:
    """A finite interval ``lo .. hi``, each end closed unless ``lo_open`` / ``hi_open``."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)):
            raise TypeError(f"range {self.text}: bounds must be finite")
        if self.lo > self.hi or (self.lo == self.hi and (self.lo_open or self.hi_open)):
            raise TypeError(f"range {self.text}: lo > hi (empty)")

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the interval (open ends excluded)."""
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    @property
    def text(self) -> str:
        """``(0, 1]``-style notation."""
        return (
            f"{'(' if self.lo_open else '['}{fmt_number(self.lo)}, "
            f"{fmt_number(self.hi)}{')' if self.hi_open else ']'}"
        )

    @property
    def is_open(self) -> bool:
        """Either end open."""
        return self.lo_open or self.hi_open

    def open_note(self) -> str:
        """What a closed ROS range does not say: which end values are refused (or '')."""
        ends = [fmt_number(v) for v, o in ((self.lo, self.lo_open), (self.hi, self.hi_open)) if o]
        if not ends:
            return ""
        return f"{' and '.join(ends)} itself {'is' if len(ends) == 1 else 'are'} refused"


RangeArg = tuple[float, float] | Bound | Sequence[tuple[float, float] | Bound]


def _bound(arg: Any, lo_open: bool, hi_open: bool) -> Bound:
    if isinstance(arg, Bound):
        return arg
    lo, hi = arg
    return Bound(float(lo), float(hi), lo_open, hi_open)


def _is_pair(arg: Any) -> bool:
    return (
        isinstance(arg, tuple | list)
        and len(arg) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in arg)
    )


def _bounds(meta: Mapping[str, Any], where: str) -> tuple[Bound | None, tuple[Bound, ...] | None]:
    """(bound of the value or of every element, per-element bounds) from field metadata."""
    rng = meta.get("range")
    if rng is None:
        return None, None
    lo_open, hi_open = bool(meta.get("lo_open", False)), bool(meta.get("hi_open", False))
    try:
        if isinstance(rng, Bound) or _is_pair(rng):
            return _bound(rng, lo_open, hi_open), None
        return None, tuple(_bound(r, lo_open, hi_open) for r in rng)
    except TypeError as exc:
        raise TypeError(f"{where}: {exc}") from None
    except ValueError:
        raise TypeError(
            f"{where}: range {rng!r} is not (lo, hi) nor one (lo, hi) per element"
        ) from None


def spec(
    default: Any = dataclasses.MISSING,
    description: str = "",
    *,
    unit: str = "",
    range: RangeArg | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    read_only: bool = False,
    constraints: str = "",
    default_factory: Callable[[], Any] | Any = dataclasses.MISSING,
) -> Any:
    """A dataclass field with its spec: ``default``, ``description``, ``unit``, ``range`` (with
    ``lo_open`` / ``hi_open`` ends; one range per element of a vector), ``read_only`` (fixed at
    start-up), ``constraints`` (text of the rules that involve other fields)."""
    meta: dict[str, Any] = {"description": description}
    if unit:
        meta["unit"] = unit
    if range is not None:
        meta["range"] = range
        meta["lo_open"], meta["hi_open"] = lo_open, hi_open
        bound, per = _bounds(meta, description or "spec")  # fail at import on a bad range
        if default is not dataclasses.MISSING:
            values = default if isinstance(default, tuple) else (default,)
            for i, v in enumerate(values):
                b = per[i] if per is not None and i < len(per) else bound
                numeric = isinstance(v, int | float) and not isinstance(v, bool)
                if b is not None and numeric and not b.contains(v):
                    raise TypeError(f"default {default!r} is outside its range {b.text}")
    if read_only:
        meta["read_only"] = True
    if constraints:
        meta["constraints"] = constraints
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def nested(cls: type, description: str, *, read_only: bool = False) -> Any:
    """A nested settings dataclass field (YAML sub-mapping, ROS parameters ``name.*``)."""
    return spec(description=description, default_factory=cls, read_only=read_only)


@dataclass(frozen=True)
class FieldSpec:
    """The spec of one (nested) field, as :func:`field_specs` reads it from the dataclass."""

    name: str
    """Dotted name (prefix and nested fields joined with ``.``): the YAML key / ROS parameter."""
    path: tuple[str, ...]
    """Field names from the top dataclass down to this field."""
    element: type
    """Python type of the value (of each element for arrays): float, int, bool or str."""
    is_array: bool
    length: int | None
    """Fixed number of elements (``tuple[float, float, float]``), None for ``tuple[X, ...]``."""
    default: Any
    bound: Bound | None
    """Range of the value, or of every element of an array."""
    element_bounds: tuple[Bound, ...] | None
    """One range per element (fixed-length arrays)."""
    read_only: bool
    description: str
    unit: str = ""
    choices: tuple[Any, ...] | None = None
    """Allowed values of a Literal field."""
    constraints: str = ""
    """Text of the cross-field rules (``__post_init__``)."""

    @property
    def numeric(self) -> bool:
        """An int or float field (scalar or array)."""
        return self.element in (int, float)

    @property
    def has_range(self) -> bool:
        """Whether a range is declared (for every element of an array)."""
        return self.bound is not None or self.element_bounds is not None

    def bound_of(self, index: int) -> Bound | None:
        """The range of element ``index`` (or of the scalar, index 0)."""
        if self.element_bounds is not None:
            return self.element_bounds[index] if index < len(self.element_bounds) else None
        return self.bound

    @property
    def type_text(self) -> str:
        """``float``, ``int``, ``float[3]``, ``str[]``, ``"on" | "off"``."""
        if self.choices is not None:
            return " | ".join(f'"{c}"' if isinstance(c, str) else repr(c) for c in self.choices)
        name = self.element.__name__
        if self.is_array:
            return f"{name}[{self.length if self.length is not None else ''}]"
        return name

    @property
    def range_text(self) -> str:
        """``(0, 1]``, ``each in [0, 5]``, ``[-3.14159, 3.14159] / ...`` or ''."""
        if self.element_bounds is not None:
            return " / ".join(b.text for b in self.element_bounds)
        if self.bound is None:
            return ""
        return f"each in {self.bound.text}" if self.is_array else self.bound.text

    def check(self, value: Any, name: str | None = None) -> Any:
        """``value`` normalised (float, tuple) if the spec accepts it; else :class:`SpecError`
        naming ``name`` (default: the field's), the element and the bound."""
        where = name or self.name
        if not self.is_array:
            return self._check_scalar(value, where, self.bound)
        if not isinstance(value, Sequence) and callable(getattr(value, "tolist", None)):
            value = value.tolist()  # a numpy array
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            raise SpecError(where, f"expected a list, got {value!r}")
        if self.length is not None and len(value) != self.length:
            raise SpecError(where, f"expected {self.length} values, got {len(value)}")
        return tuple(
            self._check_scalar(v, f"{where}[{i}]", self.bound_of(i)) for i, v in enumerate(value)
        )

    def _check_scalar(self, v: Any, where: str, bound: Bound | None) -> Any:
        if self.element is float:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise SpecError(where, f"expected a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise SpecError(where, f"must be finite, got {v!r}")
        elif self.element is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise SpecError(where, f"expected an integer, got {v!r}")
        elif self.element is bool:
            if not isinstance(v, bool):
                raise SpecError(where, f"expected true/false, got {v!r}")
        elif not isinstance(v, str):
            raise SpecError(where, f"expected a string, got {v!r}")
        if self.choices is not None and v not in self.choices:
            raise SpecError(
                where, f"must be one of {', '.join(map(repr, self.choices))}, got {v!r}"
            )
        if bound is not None and not bound.contains(v):
            raise SpecError(where, f"must be in {bound.text}, got {v!r}")
        return v


def _element_of(hint: Any, where: str) -> tuple[type, bool, int | None, tuple[Any, ...] | None]:
    """(element type, is_array, fixed length, literal choices) of a field's type hint."""
    origin = typing.get_origin(hint)
    if hint in _SCALARS:
        return hint, False, None, None
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        kinds = {type(c) for c in choices}
        if len(kinds) != 1 or next(iter(kinds)) not in _SCALARS:
            raise TypeError(f"{where}: Literal values must share one of str/int/float/bool")
        return next(iter(kinds)), False, None, choices
    if origin is tuple:
        args = typing.get_args(hint)
        variadic = len(args) == 2 and args[1] is Ellipsis
        elems = {args[0]} if variadic else set(args)
        if len(elems) == 1 and next(iter(elems)) in _SCALARS:
            return next(iter(elems)), True, None if variadic else len(args), None
        raise TypeError(f"{where}: only tuples of one of float/int/bool/str are supported")
    if origin in (typing.Union, types.UnionType):
        raise TypeError(f"{where}: type {hint!r} cannot be a ROS parameter (no None/unions)")
    raise TypeError(f"{where}: type {hint!r} cannot be a ROS parameter")


_CLASS_SPECS: dict[type, tuple[tuple[str, FieldSpec | type], ...]] = {}


def _own_fields(cls: type) -> tuple[tuple[str, FieldSpec | type], ...]:
    """Per init field of ``cls``: its FieldSpec, or the nested dataclass type (cached)."""
    cached = _CLASS_SPECS.get(cls)
    if cached is not None:
        return cached
    hints = typing.get_type_hints(cls)
    out: list[tuple[str, FieldSpec | type]] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            out.append((f.name, hint))  # type: ignore[arg-type]
            continue
        out.append((f.name, _make_spec(f, hint, f.name, (f.name,), _field_default(f, f.name))))
    _CLASS_SPECS[cls] = result = tuple(out)
    return result


def _field_default(f: dataclasses.Field[Any], where: str) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise TypeError(f"{where}: a settings field needs a default")


def _make_spec(
    f: dataclasses.Field[Any], hint: Any, name: str, path: tuple[str, ...], default: Any
) -> FieldSpec:
    element, is_array, length, choices = _element_of(hint, name)
    meta: Mapping[str, Any] = f.metadata
    bound, per = _bounds(meta, name)
    if per is not None and (not is_array or length is None or len(per) != length):
        raise TypeError(
            f"{name}: {len(per)} per-element ranges for a field that has "
            f"{length if is_array else 'no'} elements"
        )
    for b in (bound, *(per or ())):
        if b is not None and element is int and b.is_open:
            raise TypeError(f"{name}: an integer range must be closed, got {b.text}")
        if b is not None and element not in (int, float):
            raise TypeError(f"{name}: a range needs a numeric field")
    if is_array:
        default = tuple(float(v) if element is float else v for v in default)
    elif element is float and isinstance(default, int) and not isinstance(default, bool):
        default = float(default)
    return FieldSpec(
        name=name,
        path=path,
        element=element,
        is_array=is_array,
        length=length,
        default=default,
        bound=bound,
        element_bounds=per,
        read_only=bool(meta.get("read_only", False)),
        description=str(meta.get("description", "")),
        unit=str(meta.get("unit", "")),
        choices=choices,
        constraints=str(meta.get("constraints", "")),
    )


def field_specs(cls: Any, prefix: str = "") -> list[FieldSpec]:
    """Every (nested) field of a settings dataclass (class or instance), in field order; an
    instance gives its values as the defaults. Nested names are dotted (``guard.kc_max``)."""
    instance = None if isinstance(cls, type) else cls
    klass = type(cls) if instance is not None else cls
    if not dataclasses.is_dataclass(klass):
        raise TypeError(f"{klass!r} is not a dataclass")
    out: list[FieldSpec] = []

    def walk(k: type, obj: Any, path: tuple[str, ...], read_only: bool) -> None:
        hints = typing.get_type_hints(k)
        for f in dataclasses.fields(k):
            if not f.init:
                continue
            sub = (*path, f.name)
            name = ".".join(((prefix,) if prefix else ()) + sub)
            default = getattr(obj, f.name) if obj is not None else _field_default(f, name)
            ro = read_only or bool(f.metadata.get("read_only", False))
            if dataclasses.is_dataclass(hints[f.name]):
                walk(hints[f.name], default, sub, ro)
                continue
            s = _make_spec(f, hints[f.name], name, sub, default)
            out.append(dataclasses.replace(s, read_only=ro) if ro != s.read_only else s)

    walk(klass, instance, (), False)
    return out


def check_fields(obj: Any) -> None:
    """Validate and normalise every field of the dataclass instance ``obj`` against its spec
    (call it first in ``__post_init__``). Raises :class:`SpecError` naming the field."""
    for name, s in _own_fields(type(obj)):
        value = getattr(obj, name)
        if isinstance(s, FieldSpec):
            checked = s.check(value)
            if checked is not value:
                object.__setattr__(obj, name, checked)
        elif not isinstance(value, s):
            raise SpecError(name, f"expected {s.__name__}, got {value!r}")
