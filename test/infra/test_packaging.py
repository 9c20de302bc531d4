"""Packaging proof: ``colcon build`` of src/ gives what ``ros2 run <pkg> <exe>`` looks up.

Builds every package into a temporary merged install and checks, for each package found under
src/: the ament index marker, ``share/<pkg>/package.xml``, and each ``console_scripts`` entry of
its setup.py (read from the file, so executables added later are checked) as an executable under
``lib/<pkg>/``. Then runs ``lib/bam_experiments/bam --help`` from the install.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
PACKAGES = ("bam_msgs_py", "bam_control", "bam_driver", "bam_virtual_env", "bam_experiments")
PY_DIR = f"python{sys.version_info.major}.{sys.version_info.minor}"


def console_scripts(setup_py: Path) -> list[str]:
    """Executable names of the ``console_scripts`` entry points in a setup.py (parsed, not run)."""
    for node in ast.walk(ast.parse(setup_py.read_text())):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            entry_points = ast.literal_eval(node.value)
            return [s.split("=")[0].strip() for s in entry_points.get("console_scripts", [])]
    return []


def test_console_scripts_parser():
    assert console_scripts(REPO / "src/bam_experiments/setup.py")[:1] == ["bam"]


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    colcon = BIN / "colcon"
    if not colcon.exists():
        pytest.fail(f"{colcon} missing: run `make setup` (colcon is in requirements.txt)")
    tmp = tmp_path_factory.mktemp("colcon")
    cmd = [
        str(colcon), "--log-base", str(tmp / "log"), "build",
        "--base-paths", str(REPO / "src"),
        "--build-base", str(tmp / "build"), "--install-base", str(tmp / "install"),
        "--merge-install", "--executor", "sequential", "--event-handlers", "console_direct-",
    ]
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=900)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 0, (
        f"colcon build failed:\n{proc.stdout[-6000:]}\n{proc.stderr[-4000:]}"
    )
    print(f"colcon build of {len(PACKAGES)}+ packages took {elapsed:.1f} s")
    return tmp / "install"


@pytest.mark.slow
def test_every_package_is_indexed_with_its_package_xml(install):
    found = sorted(p.parent.name for p in REPO.glob("src/*/package.xml"))
    assert set(PACKAGES) <= set(found)
    index = install / "share/ament_index/resource_index/packages"
    for pkg in found:
        assert (index / pkg).is_file(), f"ament index marker of {pkg} missing"
        assert (install / "share" / pkg / "package.xml").is_file()
        assert (install / "lib" / PY_DIR / "site-packages" / pkg / "__init__.py").is_file()


@pytest.mark.slow
def test_every_console_script_is_where_ros2_run_looks(install):
    checked = []
    for setup_py in sorted(REPO.glob("src/*/setup.py")):
        pkg = setup_py.parent.name
        for exe in console_scripts(setup_py):
            path = install / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), f"{pkg}: {path} missing"
            checked.append(f"{pkg}/{exe}")
    assert "bam_experiments/bam" in checked
    # The lookup ros2 run does (ament_index_python), against this install only.
    probe = (
        "import json, sys; from ament_index_python.packages import get_package_prefix as p;"
        "print(json.dumps({k: p(k) for k in sys.argv[1:]}))"
    )
    env = {**os.environ, "AMENT_PREFIX_PATH": str(install)}
    out = subprocess.run([sys.executable, "-c", probe, *PACKAGES], env=env, check=True,
                         capture_output=True, text=True, timeout=120).stdout
    assert set(json.loads(out).values()) == {str(install)}


@pytest.mark.slow
def test_installed_bam_cli_runs(install):
    site = install / "lib" / PY_DIR / "site-packages"
    env = {**os.environ, "PYTHONPATH": str(site), "AMENT_PREFIX_PATH": str(install)}
    exe = install / "lib/bam_experiments/bam"
    proc = subprocess.run([str(exe), "--help"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "usage: bam" in proc.stdout
    # And the package it ran is the installed copy, not the source tree.
    where = subprocess.run(
        [sys.executable, "-c", "import bam_experiments; print(bam_experiments.__file__)"],
        env=env, capture_output=True, text=True, check=True, timeout=60,
    ).stdout.strip()
    assert Path(where).is_relative_to(site), where
    assert shutil.which("colcon", path=str(BIN))
