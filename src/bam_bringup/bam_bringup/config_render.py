"""docs/CONFIG.md, rendered from the specs and the config files' comments (no ROS import).

Per key its type, default, unit, range, read-only flag and description from the spec
(:data:`bam_bringup.config_registry.FILES`), and as its source either the other file that holds
it (the device description, the guard's file) or the config file's own comment on that key
where it names the value's source (paper table, section or equation, datasheet, "assumed",
"confirm"). Keys no spec covers (the device description, the CAN frame map itself, the
``protocol`` section of ``sim.yaml``) are listed from the file's own comments
(:func:`bam_bringup.config_lint.file_rows`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bam_bringup.config_lint import file_rows
from bam_bringup.config_registry import FILES, Section, spec_names
from bam_msgs_py.config import config_dir

__all__ = ["render"]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _value(v: Any) -> str:
    """A default as the YAML file writes it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v)


_SOURCE = re.compile(
    r"Table|Sec\.|[Pp]aper|Fig\.|\(\d+(\.[a-z])?\)|\[3\]|assumed|confirm|"
    r"design choice|datasheet|hardware\.md|ARCHITECTURE|docstring|Faulhaber|"
    r"Placid|B15|ATI|Mini45|3257|1/120"
)
"""Words by which a config comment names the source of its value (paper, datasheet, assumed)."""


def _source(comment: str) -> str:
    """The file's comment where it names a source (:data:`_SOURCE`), else ''."""
    return comment if _SOURCE.search(comment) else ""


def _source_cell(sec: Section, name: str, comments: Mapping[str, str]) -> str:
    """The source column: the other file that holds the value, else the file's comment where
    it names a source."""
    where = sec.source_of(name)
    if where is not None:
        file, _, key = where.partition(":")
        return f"`{file}`" + (f" `{key}`" if key else "") + " (its one source)"
    return _source(comments.get(f"{sec.key}.{name}", ""))


def _spec_table(sec: Section, comments: Mapping[str, str]) -> list[str]:
    out = [
        "| key | type | default | unit | range | ro | description | source (file comment) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for f in sec.fields():
        description = f.description + (f" (rule: {f.constraints})" if f.constraints else "")
        out.append(
            "| "
            + " | ".join(
                [
                    f"`{f.name}`",
                    _cell(f.type_text),
                    f"`{_cell(_value(f.default))}`",
                    _cell(f.unit),
                    _cell(f.range_text),
                    "ro" if f.read_only else "",
                    _cell(description),
                    _cell(_source_cell(sec, f.name, comments)),
                ]
            )
            + " |"
        )
    return out


def render(folder: Path | None = None) -> str:
    """The whole reference as Markdown."""
    folder = folder or config_dir()
    out = [
        "# Configuration reference",
        "",
        "Generated from the parameter specs by `bam config-doc --out docs/CONFIG.md` (module "
        "`bam_bringup.config_render`; a test keeps it current). Every settings dataclass "
        "field is declared once (`bam_msgs_py.param_spec.spec`) with its type, default, unit, "
        "range, read-only flag and description; the same spec validates every value (config "
        "file, `-p`, `ros2 param set`), gives the nodes' ParameterDescriptors "
        "(`ros2 param describe /bam_controller kc` shows the range and the read-only flag) and "
        "is checked against the config files key by key (every key, every default). The last "
        "column is the config file's own comment on that key where it names the value's source "
        "(a paper table, section or equation, a datasheet, *assumed*, *confirm*).",
        "",
        "Ranges: `[a, b]` closed, `(a, b]` open at a (a itself is refused); `each in` = every "
        "element of a list; `a / b / c` = one range per element (yaw / pitch / linear). *ro* = "
        "read-only: fixed at start-up, `ros2 param set` is refused. Each node reads its section "
        "of a ROS 2 params file (`--ros-args --params-file config/<file>`); dotted keys are "
        "nested mappings (ROS parameter `a.b`). Values marked *confirm* must come from the lab's "
        "datasheets or calibration (docs/REAL_DEVICE.md).",
        "",
        "One source per value: a key whose default another file holds is not restated; its "
        "source column names that file. The device's values (the Table I estimates, masses, "
        "gearings, torque capacities) are the device description's, `device.yaml`; the "
        "simulated plant's truth (`sim.yaml` `plant`) and the passivity guard's independent "
        "copy (`guard.yaml`) are other quantities, equal today by design.",
        "",
    ]
    for cf in FILES:
        path = folder / cf.name
        if not path.is_file():
            continue
        rows = file_rows(path)
        comments = {k: d for k, _v, d in rows}
        out += [f"## `{cf.name}`", "", cf.what + ".", ""]
        covered = []
        for sec in cf.sections:
            title = f"node `{sec.key}`" if sec.ros else f"section `{sec.key}`"
            out += [f"### {title}: {spec_names(*sec.specs)}", ""]
            if not sec.fields():
                out += ["No parameters.", ""]
                continue
            out += [*_spec_table(sec, comments), ""]
            covered.append(sec.key)
        if cf.others_from_comments:
            rest = [
                r for r in rows if not any(r[0] == c or r[0].startswith(c + ".") for c in covered)
            ]
            out += [
                "### Other keys (from the file's comments)",
                "",
                "| key | default | meaning |",
                "|---|---|---|",
            ]
            out += [f"| `{k}` | `{_cell(v)}` | {_cell(d)} |" for k, v, d in rest]
            out.append("")
    out.append("")
    return "\n".join(out)
