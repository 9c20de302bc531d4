"""The config files checked against their specs, and their comments read (no ROS import).

:func:`yaml_mismatches` lists every file key that no spec has, every spec field the file lacks,
every value that differs from the spec's default, every key a file restates although another
file holds it (:attr:`bam_bringup.config_registry.Section.elsewhere`: the device description,
the guard's file) and every device-description value a spec default does not take; a test
requires none. :func:`file_rows` reads each key's value and comment (its unit and source), for
the keys no spec covers and for the source column of docs/CONFIG.md.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bam_bringup.config_registry import FILES, Section
from bam_msgs_py.config import config_dir
from bam_msgs_py.config_edit import split_comment
from bam_msgs_py.device import DEVICE_FILE, load_device
from bam_msgs_py.settings import SettingsError, load_yaml

__all__ = ["file_rows", "yaml_mismatches"]


_KEY = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_/*][\w/*.-]*):(?P<rest>.*)$")


def file_rows(path: Path) -> list[tuple[str, str, str]]:
    """(dotted key, value, description) for every scalar or inline-list key of one file, from
    its comments (``ros__parameters`` levels are left out of the key)."""
    rows: list[tuple[str, str, str]] = []
    stack: list[tuple[int, str]] = []
    pending: list[str] = []
    in_list: int | None = None  # indent of the "- " items being skipped
    for line in path.read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if not stripped:
            pending = []
            continue
        if stripped.startswith("#"):
            pending.append(stripped.lstrip("#").strip())
            continue
        indent = len(line) - len(line.lstrip(" "))
        if in_list is not None and indent >= in_list:
            continue  # inside a list of mappings (e.g. CAN frames): documented in the file
        in_list = None
        if stripped.startswith("- "):
            in_list = indent
            if stack:
                parents = [k for _, k in stack if k != "ros__parameters"]
                rows.append(
                    (
                        ".".join(parents),
                        "(list)",
                        " ".join(pending) or "a list of entries; see the file's own comments",
                    )
                )
            pending = []
            continue
        m = _KEY.match(line)
        if not m:
            pending = []
            continue
        if not rows and not stack:
            pending = []  # the comment block before the first key is the file's header
        while stack and stack[-1][0] >= indent:
            stack.pop()
        value, comment, _ = split_comment(m["rest"])
        value = value.strip()
        key = m["key"]
        if value in ("", "|", ">"):
            stack.append((indent, key))
            pending = []
            continue
        parents = [k for _, k in stack if k != "ros__parameters"]
        dotted = ".".join([*parents, key])
        description = " ".join([*pending, comment]).strip()
        rows.append((dotted, value, description))
        pending = []
    return rows


def _section_mapping(doc: Mapping[str, Any], section: Section) -> Mapping[str, Any] | None:
    node = doc.get(section.key)
    if section.ros:
        if not isinstance(node, Mapping) or "ros__parameters" not in node:
            return None
        node = node["ros__parameters"] or {}
    return node if isinstance(node, Mapping) else None


def _flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in mapping.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _same(value: Any, default: Any) -> bool:
    """YAML value equals the spec default, with the same types (1.0 is not 1, lists = tuples)."""
    if isinstance(default, tuple):
        return (
            isinstance(value, list)
            and len(value) == len(default)
            and all(_same(v, d) for v, d in zip(value, default, strict=True))
        )
    return type(value) is type(default) and value == default


def _device_problems(folder: Path) -> tuple[list[str], dict[str, Any]]:
    """(the device description's refusals, its values by key) of ``folder``."""
    try:
        device = load_device(folder / DEVICE_FILE)
    except (SettingsError, OSError) as exc:
        return [str(exc)], {}
    return [], {k: getattr(device, k) for k in device.__dataclass_fields__}


def yaml_mismatches(folder: Path | None = None) -> list[str]:
    """Every difference between ``config/*.yaml`` and the specs of :data:`FILES`: a missing or
    unknown key, a value (or its type) other than the spec's default, a key stated although
    another file holds it, a spec default other than the device description's value. Empty
    when they agree."""
    folder = folder or config_dir()
    problems, device = _device_problems(folder)
    for cf in FILES:
        if not cf.sections:
            continue
        doc = load_yaml(folder / cf.name)
        for sec in cf.sections:
            where = f"{cf.name}: {sec.key}"
            mapping = _section_mapping(doc, sec)
            if mapping is None:
                problems.append(f"{where}: section missing")
                continue
            actual = _flatten(mapping)
            fields = sec.fields()
            expected = {f.name: f.default for f in fields if sec.source_of(f.name) is None}
            elsewhere = {f.name: sec.source_of(f.name) for f in fields}
            problems += [
                f"{where}.{k}: stated here, but its one source is {elsewhere[k]}"
                for k in actual
                if elsewhere.get(k) is not None
            ]
            problems += [
                f"{where}.{k}: missing (default {expected[k]!r})"
                for k in expected
                if k not in actual
            ]
            problems += [
                f"{where}.{k}: no spec has this key"
                for k in actual
                if k not in expected and elsewhere.get(k) is None
            ]
            problems += [
                f"{where}.{k}: {actual[k]!r} in the file, {v!r} in the spec"
                for k, v in expected.items()
                if k in actual and not _same(actual[k], v)
            ]
            for f in fields:
                source = sec.source_of(f.name) or ""
                name, _, key = source.partition(":")
                if (
                    name == DEVICE_FILE
                    and key
                    and device
                    and not _same_value(f.default, device[key])
                ):
                    problems.append(
                        f"{where}.{f.name}: spec default {f.default!r}, but {source} is "
                        f"{device[key]!r}"
                    )
    return problems


def _same_value(default: Any, value: Any) -> bool:
    """A spec default equals a loaded device value (both already normalised: tuples, floats)."""
    return type(default) is type(value) and default == value
