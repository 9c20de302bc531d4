"""Typed settings from YAML mappings (no ROS import).

Cores describe their parameters as frozen dataclasses; this module builds them from nested
mappings (plain YAML or a ROS 2 params file's ``ros__parameters``), refusing unknown keys and values
of the wrong shape with an error that names the dotted key. Each field's type, range and choices
are its spec (:mod:`bam_msgs_py.param_spec`), checked by ``check_fields`` in the dataclass's
``__post_init__``, which also holds the rules that involve several fields.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar

import yaml

from bam_msgs_py.names import ContractError
from bam_msgs_py.param_spec import SpecError


class _Dataclass(Protocol):
    """Any dataclass instance (what :func:`dataclasses.is_dataclass` checks)."""

    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]


T = TypeVar("T", bound=_Dataclass)


class SettingsError(ContractError):
    """A configuration value or key that is not acceptable; the message names the dotted key."""


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML file into a dict (an empty file is an empty dict)."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        raise SettingsError(f"{path}: not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SettingsError(f"{path}: top level must be a mapping")
    return data


def ros_parameters(document: Mapping[str, Any], node_name: str) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of one node in a ROS 2 params file (``/**`` also matches)."""
    for key in (node_name, f"/{node_name}", "/**"):
        section = document.get(key)
        if isinstance(section, Mapping) and "ros__parameters" in section:
            return dict(section["ros__parameters"] or {})
    raise SettingsError(f"no '{node_name}: ros__parameters:' section")


def _coerce(value: Any, hint: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise SettingsError(f"{key}: expected a mapping, got {value!r}")
        return build(hint, value, prefix=key)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SettingsError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise SettingsError(f"{key}: must be finite, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingsError(f"{key}: expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise SettingsError(f"{key}: expected true/false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise SettingsError(f"{key}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, list | tuple):
            raise SettingsError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise SettingsError(f"{key}: expected {len(args)} values, got {len(value)}")
        pairs = enumerate(zip(value, args, strict=True))
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in pairs)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a, key)
            except SettingsError as exc:
                errors.append(str(exc))
        raise SettingsError("; ".join(errors))
    if origin is typing.Literal:
        if value not in typing.get_args(hint):
            choices = ", ".join(map(repr, typing.get_args(hint)))
            raise SettingsError(f"{key}: must be one of {choices}, got {value!r}")
        return value
    return value


def build(cls: type[T], mapping: Mapping[str, Any], prefix: str = "") -> T:
    """A ``cls`` instance from its defaults updated by ``mapping`` (nested dataclasses recurse).

    Unknown keys raise :class:`SettingsError`; so do values that do not fit the field's type.
    """
    return merge(cls(), mapping, prefix)


def merge(instance: T, mapping: Mapping[str, Any], prefix: str = "") -> T:
    """A copy of dataclass ``instance`` with the keys of ``mapping`` replaced (recursively)."""
    if not dataclasses.is_dataclass(instance):
        raise TypeError("merge() needs a dataclass instance")
    hints = typing.get_type_hints(type(instance))
    fields = {f.name for f in dataclasses.fields(instance)}
    changes: dict[str, Any] = {}
    for name, value in mapping.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in fields:
            raise SettingsError(f"unknown key '{key}' (known: {', '.join(sorted(fields))})")
        current = getattr(instance, name)
        nested = dataclasses.is_dataclass(current) and not isinstance(current, type)
        if nested and isinstance(value, Mapping):
            changes[name] = merge(current, value, key)
        else:
            changes[name] = _coerce(value, hints[name], key)
    try:
        return dataclasses.replace(instance, **changes)
    except (ValueError, TypeError) as exc:
        if isinstance(exc, SettingsError):
            raise
        if isinstance(exc, SpecError):  # names the field: prefix it to the dotted key
            raise SettingsError(f"{prefix}.{exc}" if prefix else str(exc)) from exc
        raise SettingsError(f"{prefix or type(instance).__name__}: {exc}") from exc


def to_dict(instance: Any) -> dict[str, Any]:
    """A dataclass as plain nested dicts and lists (for YAML/JSON dumps and ROS parameters)."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple | list):
            return [plain(x) for x in v]
        return v

    return plain(instance)
