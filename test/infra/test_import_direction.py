"""The import direction of docs/ARCHITECTURE.md's package table, checked on every module.

The table ("## Packages") says which packages each package may import and which of its modules
are ROS shells (besides every ``*_node.py``). Every other module is a core. This test reads the
table and every module of every package under ``src/`` (launch files aside) and checks:

- the package-level import graph (every ``import`` statement, also inside functions) is inside
  the table, and the table is acyclic;
- no core imports rclpy or a ROS interface package, and none imports a ROS shell at import time
  (a core may start ROS code only from inside a function: ``bam record`` runs the recorder);
- bam_driver imports bam_sim nowhere: the simulation reaches the driver as the ``sim`` backend of
  the entry-point group ``bam_driver.backends``;
- in a fresh interpreter every module imports, the cores without loading rclpy, the whole of
  bam_driver without loading bam_sim;
- ``make lint``'s type checker (pyproject.toml ``[tool.mypy]``) covers exactly the cores.
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from graphlib import CycleError, TopologicalSorter
from importlib.metadata import entry_points
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ARCHITECTURE = REPO / "docs" / "ARCHITECTURE.md"
ROS_PACKAGES = ("rclpy", "launch", "launch_ros", "rosidl_runtime_py", "builtin_interfaces")
"""Top-level names of the ROS runtime; message and service packages (``*_msgs``, ``*_srvs``,
``*_interfaces``) count too."""


@dataclass(frozen=True)
class Import:
    """One imported name: the module it names and whether it runs when the importer is imported."""

    module: str
    at_import_time: bool
    line: int


@dataclass(frozen=True)
class Module:
    name: str
    package: str
    path: Path
    imports: tuple[Import, ...]
    shell: bool


def package_table() -> dict[str, tuple[set[str], set[str]]]:
    """{package: (packages it may import, its ROS shell modules)} from ARCHITECTURE.md."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    section = text.split("\n## Packages\n", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("| `bam_")]
    header = next(ln for ln in section.splitlines() if ln.startswith("| package"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    may, shells = cols.index("may import"), cols.index("ROS shells")
    table = {}
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        (pkg,) = re.findall(r"`(\w+)`", cells[0])
        table[pkg] = (
            set(re.findall(r"`(bam_\w+)`", cells[may])),
            {m for m in re.findall(r"`([\w.]+)`", cells[shells])},
        )
    return table


def is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top in ROS_PACKAGES or top.endswith(("_msgs", "_srvs", "_interfaces"))


def _imports(tree: ast.Module, package: str, known: set[str]) -> list[Import]:
    found: list[Import] = []

    def visit(node: ast.AST, at_import_time: bool) -> None:
        for child in ast.iter_child_nodes(node):
            lazy = isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                visit(child, False)
                continue
            if isinstance(child, ast.Import):
                found.extend(Import(a.name, at_import_time, child.lineno) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:  # relative: inside the importer's own package
                    base = f"{package}.{base}".rstrip(".")
                for alias in child.names:
                    sub = f"{base}.{alias.name}"
                    found.append(
                        Import(sub if sub in known else base, at_import_time, child.lineno)
                    )
            visit(child, at_import_time and not lazy)

    visit(tree, True)
    return found


def modules() -> list[Module]:
    """Every module of every package under src/ (``src/<pkg>/<pkg>/**.py``; not launch files)."""
    table = package_table()
    paths: dict[str, tuple[str, Path]] = {}
    for pkg_root in sorted(p.parent for p in REPO.glob("src/*/package.xml")):
        for path in sorted((pkg_root / pkg_root.name).rglob("*.py")):
            parts = list(path.relative_to(pkg_root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            paths[".".join(parts)] = (pkg_root.name, path)
    known = set(paths)
    out = []
    for name, (pkg, path) in paths.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        local = name.removeprefix(pkg).lstrip(".")
        shell = path.name.endswith("_node.py") or local in table.get(pkg, (set(), set()))[1]
        out.append(Module(name, pkg, path, tuple(_imports(tree, pkg, known)), shell))
    return out


MODULES = modules()
BY_NAME = {m.name: m for m in MODULES}
TABLE = package_table()


def _where(m: Module, imp: Import) -> str:
    return f"{m.path.relative_to(REPO)}:{imp.line} imports {imp.module}"


def test_the_table_names_every_package_and_every_shell_exists():
    on_disk = {p.parent.name for p in REPO.glob("src/*/package.xml")}
    assert set(TABLE) == on_disk
    for pkg, (may, shells) in TABLE.items():
        assert may <= on_disk - {pkg}, f"{pkg}: unknown packages {may - on_disk}"
        missing = {s for s in shells if f"{pkg}.{s}" not in BY_NAME}
        assert not missing, f"{pkg}: ROS shells listed but not found: {missing}"


def test_the_table_is_acyclic():
    try:
        order = list(TopologicalSorter({p: may for p, (may, _) in TABLE.items()}).static_order())
    except CycleError as exc:
        pytest.fail(f"the package table has a cycle: {exc.args[1]}")
    assert order[0] == "bam_msgs_py"


def test_every_import_between_packages_is_in_the_table():
    wrong = [
        _where(m, imp)
        for m in MODULES
        for imp in m.imports
        if (top := imp.module.split(".")[0]) in TABLE
        and top != m.package
        and top not in TABLE[m.package][0]
    ]
    assert not wrong, "imports against docs/ARCHITECTURE.md's package table:\n" + "\n".join(wrong)


def test_cores_import_no_ros_and_no_shell_at_import_time():
    wrong = []
    for m in MODULES:
        if m.shell:
            continue
        for imp in m.imports:
            if is_ros(imp.module):
                wrong.append(_where(m, imp) + " (ROS in a core)")
            elif imp.at_import_time and (target := BY_NAME.get(imp.module)) and target.shell:
                wrong.append(_where(m, imp) + " (a ROS shell at import time)")
    assert not wrong, "cores must stay free of ROS (docs/ARCHITECTURE.md):\n" + "\n".join(wrong)


def test_the_driver_gets_the_simulation_only_through_its_backend_entry_point():
    assert "bam_sim" not in TABLE["bam_driver"][0]
    assert not [
        _where(m, imp)
        for m in MODULES
        if m.package == "bam_driver"
        for imp in m.imports
        if imp.module.split(".")[0] == "bam_sim"
    ]
    backends = {ep.name: ep for ep in entry_points(group="bam_driver.backends")}
    assert backends["sim"].value == "bam_sim.backend:from_node_settings"
    assert backends["can"].value == "bam_driver.can.backend:from_node_settings"


def test_the_checks_see_lazy_relative_and_type_checking_imports():
    tree = ast.parse(
        "from . import names\n"
        "if TYPE_CHECKING:\n    from bam_msgs_py.qos import SENSOR_QOS\n"
        "def f():\n    import rclpy\n"
    )
    got = _imports(tree, "bam_msgs_py", {"bam_msgs_py.names", "bam_msgs_py.qos"})
    assert got == [
        Import("bam_msgs_py.names", True, 1),
        Import("bam_msgs_py.qos", False, 3),
        Import("rclpy", False, 5),
    ]
    assert BY_NAME["bam_msgs_py.qos"].shell and BY_NAME["bam_control.controller_node"].shell
    assert not BY_NAME["bam_msgs_py.rt_loop"].shell


def test_mypy_checks_every_core_and_follows_no_shell():
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mypy"]
    # Every package's folder, and the one typed script outside them (stdlib only).
    assert set(cfg["files"]) == {f"src/{p}/{p}" for p in TABLE} | {"tools/docs_numbers.py"}
    excluded = {
        m.name
        for m in MODULES
        if any(re.search(rx, m.path.relative_to(REPO).as_posix()) for rx in cfg["exclude"])
    }
    assert excluded == {m.name for m in MODULES if m.shell}
    skipped = {
        name for o in cfg["overrides"] if o.get("follow_imports") == "skip" for name in o["module"]
    }
    assert skipped == excluded
    unchecked = [name for o in cfg["overrides"] if o.get("ignore_errors") for name in o["module"]]
    assert unchecked == [], f"cores whose type errors mypy ignores: {unchecked}"


# Runs in a fresh interpreter: import the modules phase by phase; after each phase, note which
# top-level packages are loaded.
PROBE = r"""
import importlib, json, sys, traceback

errors, loaded = {}, []
for phase in json.loads(sys.argv[1]):
    for name in phase:
        try:
            importlib.import_module(name)
        except BaseException as exc:
            errors[name] = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    loaded.append(sorted({m.split(".")[0] for m in sys.modules}))
print("PROBE_RESULT " + json.dumps({"errors": errors, "loaded": loaded}))
"""


def probe(*phases: list[str]) -> list[set[str]]:
    """Import ``phases`` in order in a fresh interpreter; the top-level packages loaded after
    each phase. Fails on any import error."""
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(phases)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("PROBE_RESULT ")]
    assert lines, f"probe failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    result = json.loads(lines[-1].removeprefix("PROBE_RESULT "))
    assert not result["errors"], "modules failed to import:\n" + "\n".join(
        f"  {m}: {e}" for m, e in result["errors"].items()
    )
    return [set(x) for x in result["loaded"]]


@pytest.mark.slow  # imports every core in a fresh interpreter: seconds
def test_every_core_imports_without_rclpy():
    (loaded,) = probe([m.name for m in MODULES if not m.shell])
    assert "rclpy" not in loaded, "importing the cores loaded rclpy"


@pytest.mark.ros  # the shells import rclpy
def test_every_module_imports_and_bam_driver_loads_no_simulation():
    driver = [m.name for m in MODULES if m.package == "bam_driver"]
    after_driver, after_all = probe(driver, [m.name for m in MODULES if m.package != "bam_driver"])
    assert "bam_sim" not in after_driver, "importing bam_driver loaded bam_sim"
    assert {"rclpy", "bam_sim"} <= after_all  # the probe sees what is loaded
