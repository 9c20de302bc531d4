"""The configuration reference (docs/CONFIG.md), generated from the parameter specs.

Every settings dataclass is the one spec of its fields (:mod:`bam_msgs_py.param_spec`: name,
type, default, unit, range, read-only, description). :data:`FILES` says which spec makes which
section of which file of ``config/``; from that one table:

- :func:`render` writes docs/CONFIG.md: per key its type, default, unit, range, read-only flag
  and description from the spec, and the config file's own comment on that key where it names
  the value's source (paper table, section or equation, datasheet, "assumed", "confirm");
- :func:`yaml_mismatches` lists every file key that no spec has, every spec field the file lacks
  and every value that differs from the spec's default (a test requires none);
- :data:`SHARED` lists the values that several files must agree on (a test compares them).

Keys no spec covers (the CAN frame map itself, the ``protocol`` section of ``sim.yaml``) are
listed from the file's own comments (:func:`file_rows`: each key carries its unit and source in a
comment on its line or on the comment lines right above it).

Regenerate with ``bam config-doc --out docs/CONFIG.md`` (or ``python -m
bam_bringup.config_reference > docs/CONFIG.md``); ``bam config-doc --check docs/CONFIG.md``
exits 1 when the file is stale.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bam_bringup.task_settings import TaskSettings
from bam_control.params import ControllerParams
from bam_driver.can.faults import CanFaultLimits
from bam_driver.driver_core import DriverParams
from bam_driver.node_settings import DriverNodeSettings
from bam_msgs_py.config import config_dir
from bam_msgs_py.config_edit import split_comment
from bam_msgs_py.param_spec import FieldSpec, field_specs
from bam_msgs_py.settings import load_yaml
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
from bam_virtual_env.params import (
    CoulombParams,
    FreeParams,
    VeNodeSettings,
    ViscousParams,
    WallParams,
)

__all__ = [
    "FILES",
    "NODE_PARAMETERS",
    "SHARED",
    "ConfigFile",
    "Section",
    "file_rows",
    "render",
    "shared_mismatches",
    "yaml_mismatches",
]


@dataclass(frozen=True)
class Section:
    """One mapping of a config file whose keys are exactly the fields of ``specs``."""

    key: str
    """Top-level key of the section: a node name (ROS params file) or e.g. ``plant``."""
    specs: tuple[type, ...]
    """Settings dataclasses whose (nested, dotted) fields together are the section's keys."""
    ros: bool = True
    """A ROS 2 params file section: the keys are under ``<key>: ros__parameters:``."""

    def fields(self) -> list[FieldSpec]:
        """Every field of the section, in declaration order (names relative to the section)."""
        return [f for cls in self.specs for f in field_specs(cls)]


@dataclass(frozen=True)
class ConfigFile:
    """One file of ``config/``, its spec'd sections, and whether other keys are listed from
    the file's comments."""

    name: str
    what: str
    sections: tuple[Section, ...]
    others_from_comments: bool = False


def _spec_names(*classes: type) -> str:
    return " + ".join(f"`{c.__module__}.{c.__qualname__}`" for c in classes)


FILES: tuple[ConfigFile, ...] = (
    ConfigFile(
        "controller.yaml",
        "ROS 2 params file of the controller node",
        (Section("bam_controller", (ControllerParams,)),),
    ),
    ConfigFile(
        "driver.yaml",
        "ROS 2 params file of the driver node: DriverCore's settings and "
        "the node's own, all read-only (fixed at start-up)",
        (Section("bam_driver", (DriverParams, DriverNodeSettings)),),
    ),
    ConfigFile(
        "ve.yaml",
        "ROS 2 params file, one section per VE node `bam_ve_<kind>`",
        (
            Section("bam_ve_viscous", (VeNodeSettings, ViscousParams)),
            Section("bam_ve_coulomb", (VeNodeSettings, CoulombParams)),
            Section("bam_ve_wall", (VeNodeSettings, WallParams)),
            Section("bam_ve_free", (VeNodeSettings, FreeParams)),
        ),
    ),
    ConfigFile(
        "task.yaml",
        "ROS 2 params file of the task node (its trajectory parameters "
        "default to `sim.yaml` `trajectory`, below)",
        (Section("bam_task", (TaskSettings,)),),
    ),
    ConfigFile(
        "sim.yaml",
        "the simulated BAM, its operator and the batch protocols (plain YAML, "
        "`bam_sim.params.load_sim_params`)",
        (
            Section("plant", (PlantParams,), ros=False),
            Section("operator", (OperatorParams,), ros=False),
            Section("trajectory", (TrajectoryParams,), ros=False),
        ),
        others_from_comments=True,
    ),
    ConfigFile(
        "can_map.yaml",
        "the CAN frame map of the real device "
        "(`bam_driver.can.frame_map`); its `faults` section is the CAN backend's spec",
        (Section("faults", (CanFaultLimits,), ros=False),),
        others_from_comments=True,
    ),
)
"""Every config file, and which spec makes which of its sections."""

NODE_PARAMETERS: dict[str, tuple[type, ...]] = {
    "bam_driver": (DriverNodeSettings, DriverParams),
    "bam_controller": (ControllerParams,),
    "bam_ve_viscous": (VeNodeSettings, ViscousParams),
    "bam_ve_coulomb": (VeNodeSettings, CoulombParams),
    "bam_ve_wall": (VeNodeSettings, WallParams),
    "bam_ve_free": (VeNodeSettings, FreeParams),
    "bam_task": (TaskSettings, TrajectoryParams),
}
"""The settings each node declares as ROS parameters (in this order)."""

SHARED: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "Table I Coulomb estimate F̂c (N)",
        (
            "controller.yaml:bam_controller.fc_hat",
            "driver.yaml:bam_driver.guard.fc_hat_n",
            "sim.yaml:plant.coulomb_friction[2]",
        ),
    ),
    (
        "Table I viscous estimate B̂ (N·s/m)",
        (
            "controller.yaml:bam_controller.b_hat",
            "driver.yaml:bam_driver.guard.b_hat_nspm",
            "sim.yaml:plant.viscous_friction[2]",
        ),
    ),
    (
        "Table I sigmoid slope α (s/m)",
        (
            "controller.yaml:bam_controller.alpha",
            "driver.yaml:bam_driver.guard.alpha_spm",
            "sim.yaml:plant.friction_alpha_spm",
        ),
    ),
    (
        "Table I residual variance σ² (N²)",
        (
            "controller.yaml:bam_controller.sigma2",
            "driver.yaml:bam_driver.guard.sigma2_n2",
            "sim.yaml:plant.linear_friction_noise_var_N2",
        ),
    ),
    (
        "Kc at the passivity bound (6)",
        ("controller.yaml:bam_controller.kc", "driver.yaml:bam_driver.guard.kc_max"),
    ),
    (
        "breakaway force at rest F̂s (N)",
        ("controller.yaml:bam_controller.fs_hat", "driver.yaml:bam_driver.guard.fs_hat_n"),
    ),
    (
        "static-friction assist gain K_s",
        (
            "controller.yaml:bam_controller.static_gain",
            "driver.yaml:bam_driver.guard.static_gain_max",
        ),
    ),
    (
        "static-friction assist fade-out speed (m/s)",
        (
            "controller.yaml:bam_controller.static_speed_mps",
            "driver.yaml:bam_driver.guard.static_speed_mps",
        ),
    ),
    (
        "static-friction assist force band (N)",
        (
            "controller.yaml:bam_controller.static_band_n",
            "driver.yaml:bam_driver.guard.static_band_n",
        ),
    ),
    (
        "linear-joint mass m, Sec. 2.2 (kg)",
        (
            "controller.yaml:bam_controller.mass_kg",
            "driver.yaml:bam_driver.guard.mass_kg",
            "sim.yaml:plant.linear_mass_kg",
        ),
    ),
    (
        "gravity g (m/s²)",
        (
            "controller.yaml:bam_controller.gravity_mps2",
            "driver.yaml:bam_driver.guard.gravity_mps2",
            "sim.yaml:plant.gravity_mps2",
        ),
    ),
    (
        "motor gearing Km (m)",
        (
            "controller.yaml:bam_controller.km_m",
            "driver.yaml:bam_driver.guard.km_m",
            "sim.yaml:plant.motor.km_m",
        ),
    ),
    (
        "brake gearing Kb yaw",
        ("controller.yaml:bam_controller.kb_yaw", "sim.yaml:plant.brake.kb[0]"),
    ),
    (
        "brake gearing Kb pitch",
        ("controller.yaml:bam_controller.kb_pitch", "sim.yaml:plant.brake.kb[1]"),
    ),
    (
        "brake gearing Kb linear (m)",
        ("controller.yaml:bam_controller.kb_linear_m", "sim.yaml:plant.brake.kb[2]"),
    ),
    (
        "motor torque limit (N·m)",
        (
            "controller.yaml:bam_controller.motor_torque_limit_nm",
            "driver.yaml:bam_driver.motor_torque_limit_nm",
            "sim.yaml:plant.motor.torque_limit_Nm",
        ),
    ),
    ("control rate (Hz)", ("driver.yaml:bam_driver.rate_hz", "can_map.yaml:rate_hz")),
    (
        "command / sensor timeout (s)",
        (
            "driver.yaml:bam_driver.command_timeout_s",
            "controller.yaml:bam_controller.sensor_timeout_s",
        ),
    ),
)
"""Values that several files state and that must agree. The driver's passivity guard keeps its
own copy of the Table I estimates on purpose (an independent safety layer: the controller's are
changeable at runtime and may be wrong; the guard's are fixed at start-up in the driver's own
file), and the simulated plant's friction is Table I by design; so the copies stay and a test
keeps the shipped values equal instead of one file referring to another."""


# --------------------------------------------------------------------------- YAML comments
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


# --------------------------------------------------------------------------- spec vs YAML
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


def yaml_mismatches(folder: Path | None = None) -> list[str]:
    """Every difference between ``config/*.yaml`` and the specs of :data:`FILES`: a missing or
    unknown key, a value (or its type) other than the spec's default. Empty when they agree."""
    folder = folder or config_dir()
    problems: list[str] = []
    for cf in FILES:
        doc = load_yaml(folder / cf.name)
        for sec in cf.sections:
            where = f"{cf.name}: {sec.key}"
            mapping = _section_mapping(doc, sec)
            if mapping is None:
                problems.append(f"{where}: section missing")
                continue
            actual = _flatten(mapping)
            expected = {f.name: f.default for f in sec.fields()}
            problems += [
                f"{where}.{k}: missing (default {expected[k]!r})"
                for k in expected
                if k not in actual
            ]
            problems += [f"{where}.{k}: no spec has this key" for k in actual if k not in expected]
            problems += [
                f"{where}.{k}: {actual[k]!r} in the file, {v!r} in the spec"
                for k, v in expected.items()
                if k in actual and not _same(actual[k], v)
            ]
    return problems


_INDEX = re.compile(r"^(?P<key>.*)\[(?P<i>\d+)\]$")


def _lookup(folder: Path, ref: str) -> Any:
    """The value of ``file.yaml:dotted.key[i]`` (``ros__parameters`` levels implied)."""
    name, dotted = ref.split(":", 1)
    node: Any = load_yaml(folder / name)
    for part in dotted.split("."):
        m = _INDEX.match(part)
        node = node[m["key"] if m else part]
        if isinstance(node, Mapping) and "ros__parameters" in node:
            node = node["ros__parameters"]
        if m:
            node = node[int(m["i"])]
    return node


def shared_mismatches(folder: Path | None = None) -> list[str]:
    """The :data:`SHARED` values that differ between their files (empty when all agree)."""
    folder = folder or config_dir()
    problems = []
    for what, refs in SHARED:
        values = {ref: _lookup(folder, ref) for ref in refs}
        first = next(iter(values.values()))
        if not all(v == first for v in values.values()):
            problems.append(f"{what}: " + ", ".join(f"{r} = {v!r}" for r, v in values.items()))
    return problems


# --------------------------------------------------------------------------- rendering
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
                    _cell(_source(comments.get(f"{sec.key}.{f.name}", ""))),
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
        "`bam_bringup.config_reference`; a test keeps it current). Every settings dataclass "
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
            out += [f"### {title}: {_spec_names(*sec.specs)}", ""]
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
    out += [
        "## Values shared between files",
        "",
        "The same quantity in several files (a test keeps them equal). The driver's passivity "
        "guard keeps its own copy of the Table I estimates on purpose: it is an independent "
        "safety layer, fixed at start-up in the driver's file, while the controller's copy "
        "can be changed at runtime; the simulated plant's friction is Table I by design.",
        "",
        "| quantity | keys |",
        "|---|---|",
    ]
    out += [f"| {_cell(what)} | {', '.join(f'`{r}`' for r in refs)} |" for what, refs in SHARED]
    out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Print the reference (``--out FILE`` writes it, ``--check FILE`` exits 1 if stale)."""
    import argparse

    parser = argparse.ArgumentParser(prog="config_reference", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: Any) -> None:
    """``--out FILE`` / ``--check FILE`` (shared with ``bam config-doc``)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--out", type=Path, help="write the reference to FILE")
    group.add_argument("--check", type=Path, help="exit 1 if FILE differs from the reference")


def run(args: Any) -> int:
    """Print, write or check the reference."""
    text = render()
    if args.check is not None:
        current = args.check.read_text(encoding="utf-8") if args.check.is_file() else ""
        if current != text:
            print(f"{args.check} is stale: run bam config-doc --out {args.check}", file=sys.stderr)
            return 1
        return 0
    if args.out is not None:
        try:
            args.out.write_text(text, encoding="utf-8")
        except OSError as exc:
            from bam_experiments.commands import error

            return error(f"cannot write {args.out}: {exc.strerror or exc}", "bam config-doc")
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
