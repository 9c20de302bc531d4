"""Write values into a commented, block-style YAML config file in place (no ROS import).

The files of ``config/`` are written by hand: one key per line, a comment after each value
saying its unit and source. Tools that measure or fit a value (``bam brake-lut``,
``bam calibrate``) must change that value and its comment and nothing else, so this is a line
editor rather than a YAML dump: :func:`set_values` finds each dotted key by indentation,
replaces the value (written in YAML flow style) and, when given, the comment, then re-reads the
file with PyYAML and checks that every written key reads back as written.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from bam_msgs_py.settings import SettingsError

__all__ = ["flow", "set_values", "split_comment"]

_KEY = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_][\w.-]*):(?P<rest>.*)$")


def flow(value: Any) -> str:
    """``value`` as a one-line YAML flow scalar or list (floats with repr precision)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"cannot write a non-finite value {value!r}")
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):  # quoted by PyYAML only where YAML needs it
        return yaml.safe_dump([value], default_flow_style=True, width=10**6).strip()[1:-1]
    if isinstance(value, Sequence):
        return "[" + ", ".join(flow(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} as a YAML flow value")


def split_comment(rest: str) -> tuple[str, str, int]:
    """(value text, comment text without '#', index of the '#' in ``rest`` or -1) of what
    follows ``key:`` on a line: a '#' starts a comment only outside brackets and quotes and after
    whitespace (YAML)."""
    depth = 0
    quote = ""
    for i, ch in enumerate(rest):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "#" and depth == 0 and (i == 0 or rest[i - 1].isspace()):
            return rest[:i].rstrip(), rest[i + 1 :].strip(), i
    return rest.rstrip(), "", -1


def set_values(
    path: str | Path, values: Mapping[str, Any], comments: Mapping[str, str] | None = None
) -> None:
    """Replace the values of the dotted ``values`` keys (e.g. ``"plant.brake.hysteresis_A"``)
    in ``path``; ``comments`` (same keys) replace their comments. Every key must already be in
    the file with a value on its own line; the file keeps its layout and every other line.
    Raises :class:`SettingsError` for a missing key or a file that does not read back."""
    comments = dict(comments or {})
    p = Path(path)
    lines = p.read_text(encoding="utf-8").splitlines(keepends=True)
    stack: list[tuple[int, str]] = []
    found: set[str] = set()
    for n, line in enumerate(lines):
        m = _KEY.match(line.rstrip("\n"))
        if m is None or line.lstrip().startswith("#"):
            continue
        indent = len(m["indent"])
        while stack and stack[-1][0] >= indent:
            stack.pop()
        dotted = ".".join([k for _, k in stack] + [m["key"]])
        stack.append((indent, m["key"]))
        if dotted not in values:
            continue
        value_text, comment, hash_at = split_comment(m["rest"])
        if not value_text.strip():
            raise SettingsError(f"{p}: '{dotted}' is a section, not a value")
        comment = comments.get(dotted, comment)
        new = f"{m['indent']}{m['key']}: {flow(values[dotted])}"
        if comment:
            # keep the comment column of the original line when the new value fits before it
            column = len(m["indent"]) + len(m["key"]) + 1 + max(hash_at, 0)
            new = new.ljust(max(column, len(new) + 1)) + f"# {comment}"
        lines[n] = new + "\n"
        found.add(dotted)
    missing = sorted(set(values) - found)
    if missing:
        raise SettingsError(f"{p}: key(s) not found: {', '.join(missing)}")
    text = "".join(lines)
    doc = yaml.safe_load(text)
    for dotted, value in values.items():
        node: Any = doc
        for k in dotted.split("."):
            node = node[k]
        expect = list(value) if isinstance(value, tuple) else value
        if node != expect:
            raise SettingsError(f"{p}: '{dotted}' would read back as {node!r}, not {expect!r}")
    p.write_text(text, encoding="utf-8")
