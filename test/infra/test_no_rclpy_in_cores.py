"""Cores never import rclpy: import every non-node module of src/*/ in a fresh interpreter.

ROS modules are recognised by file name only (docs/ARCHITECTURE.md): ``*_node.py``, ``qos.py``,
``convert.py``, ``diagnostics.py``, ``parameters.py``, ``container.py``. Every other module under
``src/<pkg>/<pkg>/`` is found by walking the tree, so modules added later are checked too.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ROS_MODULE_SUFFIXES = (
    "_node.py",
    "qos.py",
    "convert.py",
    "diagnostics.py",
    "parameters.py",
    "container.py",
)
SKIP_NAMES = ("__main__.py", "setup.py")

# Runs in the child: import each module; record which import pulled rclpy in and any failures.
PROBE = r"""
import importlib, json, sys, traceback

modules = json.loads(sys.argv[1])
result = {"first_culprit": None, "errors": {}}
for name in modules:
    try:
        importlib.import_module(name)
    except BaseException as exc:
        result["errors"][name] = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        continue
    if result["first_culprit"] is None and "rclpy" in sys.modules:
        result["first_culprit"] = name
result["rclpy_loaded"] = "rclpy" in sys.modules
print("PROBE_RESULT " + json.dumps(result))
"""


def core_modules() -> list[str]:
    """Dotted names of every non-ROS module of every package under src/."""
    names: list[str] = []
    for pkg_root in sorted(p.parent for p in REPO.glob("src/*/package.xml")):
        pkg_dir = pkg_root / pkg_root.name
        for path in sorted(pkg_dir.rglob("*.py")):
            rel = path.relative_to(pkg_root)
            if any(part in ("test", "tests") or part.startswith(".") for part in rel.parts):
                continue
            if path.name in SKIP_NAMES or path.name.endswith(ROS_MODULE_SUFFIXES):
                continue
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            names.append(".".join(parts))
    return names


def probe(modules: list[str]) -> dict:
    env_python = sys.executable
    proc = subprocess.run(
        [env_python, "-c", PROBE, json.dumps(modules)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("PROBE_RESULT ")]
    assert lines, f"probe failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return json.loads(lines[-1].removeprefix("PROBE_RESULT "))


def test_discovery_finds_the_cores_and_skips_ros_modules():
    modules = core_modules()
    for expected in (
        "bam_msgs_py",
        "bam_msgs_py.names",
        "bam_msgs_py.settings",
        "bam_msgs_py.rt_loop",
        "bam_msgs_py.config",
        "bam_control",
    ):
        assert expected in modules
    for ros_module in (
        "bam_msgs_py.qos",
        "bam_msgs_py.convert",
        "bam_msgs_py.diagnostics",
        "bam_msgs_py.parameters",
    ):
        assert ros_module not in modules


def test_no_core_module_imports_rclpy():
    modules = core_modules()
    result = probe(modules)
    assert not result["errors"], "core modules failed to import:\n" + "\n".join(
        f"  {m}: {e}" for m, e in result["errors"].items()
    )
    assert not result["rclpy_loaded"], (
        f"rclpy was imported, first seen after importing {result['first_culprit']!r}; cores must "
        "not import rclpy (put ROS code in a *_node.py module)"
    )


def test_the_probe_would_notice_rclpy():
    # A ROS module does import rclpy: the same probe must say so (guards against a blind probe).
    result = probe(["bam_msgs_py.names", "bam_msgs_py.qos"])
    assert result["rclpy_loaded"] and result["first_culprit"] == "bam_msgs_py.qos"
