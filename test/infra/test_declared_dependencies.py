"""Every module a package imports is declared where the lab PC's tools look for it.

``rosdep install --from-paths src`` installs what ``package.xml`` names, ``pip`` what ``setup.py``
``install_requires`` names. For each package under src/ the imports of its modules and launch
files (parsed with ``ast``, lazy imports inside functions included) are sorted into:

- first-party (``bam_*``) and ROS packages (found in an ament index): ``<exec_depend>NAME``;
- third-party: ``<exec_depend>`` with its public rosdep key (:data:`THIRD_PARTY`, the keys of
  ros/rosdistro ``rosdep/python.yaml``) and its pip name in ``install_requires``; where no rosdep
  key exists, ``install_requires`` and the pip line of the README's lab-PC section.

A module that is none of these fails the test until it is classified here.
"""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

THIRD_PARTY: dict[str, tuple[str | None, str]] = {
    # module: (rosdep key, or None where rosdistro has none; pip distribution name)
    "numpy": ("python3-numpy", "numpy"),
    "scipy": ("python3-scipy", "scipy"),
    "yaml": ("python3-yaml", "pyyaml"),
    "matplotlib": ("python3-matplotlib", "matplotlib"),
    "can": ("python3-can", "python-can"),
    "canopen": ("canopen-pip", "canopen"),
    "rosbags": (None, "rosbags"),
    "can_remote": (None, "python-can-remote"),
}
"""Checked against ros/rosdistro ``rosdep/python.yaml``: python3-numpy, python3-scipy,
python3-yaml, python3-matplotlib, python3-can and canopen-pip exist; rosbags, python-can-remote
and mcap have no key there."""

OPTIONAL: dict[str, tuple[str, str]] = {
    # module: (the extra of setup.py's extras_require that installs it, its pip requirement)
    "distributed": ("dask", "dask[distributed]"),
    "numba": ("numba", "numba"),
}
"""Modules only an optional feature imports, lazily, with a clear error when missing (Dask:
``bam sweep/calibrate --executor dask...``, bam_experiments.executors; numba: the batch engine's
compiler, bam_control.kernel, interpreted without it): not in
``install_requires`` nor package.xml, but in an ``extras_require`` of the package."""


def packages() -> list[Path]:
    return sorted(p.parent for p in REPO.glob("src/*/package.xml"))


def imported_modules(pkg_root: Path) -> set[str]:
    """Top-level names of every absolute import in the package's modules and launch files."""
    files = [*(pkg_root / pkg_root.name).rglob("*.py"), *(pkg_root / "launch").glob("*.py")]
    names: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"__future__"}


def exec_depends(pkg_root: Path) -> set[str]:
    root = ET.parse(pkg_root / "package.xml").getroot()
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag) if e.text}


def install_requires(pkg_root: Path) -> set[str]:
    """The ``install_requires`` list of setup.py (parsed, not run), lower case."""
    for node in ast.walk(ast.parse((pkg_root / "setup.py").read_text(encoding="utf-8"))):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return {re.split(r"[<>=!~ ;\[]", r)[0].lower() for r in ast.literal_eval(node.value)}
    return set()


def extras_require(pkg_root: Path) -> dict[str, list[str]]:
    """The ``extras_require`` mapping of setup.py (parsed, not run)."""
    for node in ast.walk(ast.parse((pkg_root / "setup.py").read_text(encoding="utf-8"))):
        if isinstance(node, ast.keyword) and node.arg == "extras_require":
            return dict(ast.literal_eval(node.value))
    return {}


def is_ros_package(name: str) -> bool:
    """True if ``name`` is a ROS package of the ament index this interpreter runs with."""
    marker = Path(sys.prefix) / "share/ament_index/resource_index/packages" / name
    return marker.is_file()


def readme_pip_line() -> str:
    """The ``pip install`` command of the README's lab-PC section."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Lab PC (apt ROS 2 Jazzy)", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if re.search(r"\bpip3? install\b", ln)]
    assert lines, "the README's lab-PC section has no pip install line"
    return " ".join(lines)


def test_the_parser_sees_lazy_imports():
    # bam_sim imports can_remote inside a function only (sim_firmware's remote transport).
    assert "can_remote" in imported_modules(REPO / "src/bam_sim")
    assert {"launch", "launch_ros"} <= imported_modules(REPO / "src/bam_bringup")


@pytest.mark.parametrize("pkg_root", packages(), ids=lambda p: p.name)
def test_every_import_is_declared(pkg_root: Path):
    declared = exec_depends(pkg_root)
    requires = install_requires(pkg_root)
    problems = []
    for module in sorted(imported_modules(pkg_root)):
        if module == pkg_root.name:
            continue
        if module in OPTIONAL:
            extra, requirement = OPTIONAL[module]
            if requirement not in extras_require(pkg_root).get(extra, []):
                problems.append(f"{module}: extras_require {extra!r} lacks {requirement!r}")
        elif module in THIRD_PARTY:
            key, pip_name = THIRD_PARTY[module]
            if key is not None and key not in declared:
                problems.append(f"{module}: <exec_depend>{key}</exec_depend> missing")
            if pip_name.lower() not in requires:
                problems.append(f"{module}: {pip_name!r} missing from install_requires")
        elif module.startswith("bam_") or is_ros_package(module):
            if module not in declared:
                problems.append(f"{module}: <exec_depend>{module}</exec_depend> missing")
        else:
            problems.append(
                f"{module}: unclassified (a ROS package, or add it to THIRD_PARTY "
                "with its rosdep key and pip name)"
            )
    assert not problems, f"{pkg_root.name}: " + "; ".join(problems)


def test_recorded_message_packages_are_declared():
    # The recorder imports the message modules of every bam topic by name (importlib).
    from bam_msgs_py.names import TOPIC_TYPES

    msg_packages = {t.split("/")[0] for t in TOPIC_TYPES.values()} | {"rcl_interfaces"}
    missing = msg_packages - exec_depends(REPO / "src/bam_session")
    assert not missing, f"bam_session: exec_depend missing for {sorted(missing)}"


def test_modules_without_a_rosdep_key_are_in_the_readme_pip_line():
    line = readme_pip_line()
    for module, (key, pip_name) in THIRD_PARTY.items():
        if key is None:
            assert re.search(rf"\b{re.escape(pip_name)}\b", line), (
                f"{module} has no rosdep key: the README's lab-PC pip line must install {pip_name}"
            )
