"""The configuration reference (docs/CONFIG.md), generated from the config files themselves.

Every key of ``config/*.yaml`` carries its unit and source in a comment, on its line or on the
comment lines right above it; this module turns those into one Markdown table per file, so the
reference is documented from one source. ``python -m bam_experiments.config_reference`` prints
it; a test checks docs/CONFIG.md is current.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from bam_msgs_py.config import config_dir

FILES = (
    ("controller.yaml",
     "ROS 2 params file of `bam_controller` (bam_control.params.ControllerParams)"),
    ("driver.yaml", "ROS 2 params file of `bam_driver` (bam_driver.driver_core.DriverParams)"),
    ("ve.yaml", "ROS 2 params file, one section per VE node `bam_ve_<kind>`"),
    ("sim.yaml", "the simulated BAM, its operator and the batch protocols (plain YAML)"),
    ("can_map.yaml", "the CAN frame map of the real device (bam_driver.can.frame_map)"),
)
_KEY = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_/*][\w/*.-]*):(?P<rest>.*)$")


def _split_comment(rest: str) -> tuple[str, str]:
    """(value, comment) of what follows ``key:``; a '#' inside brackets or quotes stays."""
    depth, quote = 0, ""
    for i, ch in enumerate(rest):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "#" and depth == 0:
            return rest[:i].strip(), rest[i + 1:].strip()
    return rest.strip(), ""


def file_rows(path: Path) -> list[tuple[str, str, str]]:
    """(dotted key, value, description) for every scalar or inline-list key of one file."""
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
                rows.append((".".join(parents), "(list)", " ".join(pending) or
                             "a list of entries; see the file's own comments"))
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
        value, comment = _split_comment(m["rest"])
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


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def render(folder: Path | None = None) -> str:
    """The whole reference as Markdown."""
    folder = folder or config_dir()
    out = [
        "# Configuration reference",
        "",
        "Generated from the comments of `config/*.yaml` by "
        "`python -m bam_experiments.config_reference` (a test keeps it current). Each node reads "
        "its section of a ROS 2 params file (`--ros-args --params-file config/<file>`); dotted "
        "keys are nested mappings (ROS parameter `a.b`). Values marked *confirm* must come from "
        "the lab's datasheets or calibration (docs/REAL_DEVICE.md).",
        "",
    ]
    for name, what in FILES:
        path = folder / name
        if not path.is_file():
            continue
        out += [f"## `{name}`", "", what + ".", "", "| key | default | meaning |", "|---|---|---|"]
        out += [f"| `{k}` | `{_cell(v)}` | {_cell(d)} |" for k, v, d in file_rows(path)]
        out.append("")
    return "\n".join(out)


def main() -> int:
    """Print the reference."""
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":
    sys.exit(main())
