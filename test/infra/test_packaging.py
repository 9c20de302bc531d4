"""Packaging proof: ``colcon build`` of the repository gives what ``ros2 run <pkg> <exe>`` looks up.

The session's workspace (fixture ``colcon_ws``: the repository copied into ``ws/src/bam`` and
built with ``colcon build`` from ``ws/``, test/support/colcon_ws.py) is checked for each package
under src/: the ament index marker, ``share/<pkg>/package.xml``, the Python package, and each
``console_scripts`` entry of its setup.py (read from the file, so executables added later are
checked) as an executable under ``lib/<pkg>/``. Then the installed copy is what runs, and it
finds its config in ``share/bam_msgs_py/config``. test/labpc/ starts the executables.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from colcon_ws import console_scripts

REPO = Path(__file__).resolve().parents[2]
PACKAGES = (
    "bam_msgs_py",
    "bam_control",
    "bam_driver",
    "bam_sim",
    "bam_virtual_env",
    "bam_session",
    "bam_experiments",
    "bam_bringup",
    "bam_description",
)


def test_console_scripts_parser():
    assert console_scripts(REPO / "src/bam_experiments/setup.py")[:1] == ["bam"]


def site_packages(prefix: Path) -> Path:
    """``lib/pythonX.Y/site-packages`` of an install prefix (X.Y of the Python that built it)."""
    found = sorted(prefix.glob("lib/python3*/site-packages"))
    assert len(found) == 1, f"{prefix}: expected one site-packages, found {found}"
    return found[0]


@pytest.mark.slow
def test_every_package_is_indexed_with_its_package_xml(colcon_ws):
    found = sorted(p.parent.name for p in REPO.glob("src/*/package.xml"))
    assert set(PACKAGES) <= set(found)
    for pkg in found:
        prefix = colcon_ws.install / pkg
        index = prefix / "share/ament_index/resource_index/packages"
        assert (index / pkg).is_file(), f"ament index marker of {pkg} missing"
        assert (prefix / "share" / pkg / "package.xml").is_file()
        assert (site_packages(prefix) / pkg / "__init__.py").is_file()
    config = colcon_ws.install / "bam_msgs_py/share/bam_msgs_py/config"

    # every config file and the example studies (config/studies/*.yaml), nothing else
    def files(root: Path) -> list[str]:
        return sorted(
            str(p.relative_to(root))
            for p in root.rglob("*")
            if p.is_file() and p.suffix in (".yaml", ".xml")
        )

    assert files(config) == files(REPO / "config")
    assert "studies/paper.yaml" in files(config)
    launch = colcon_ws.install / "bam_bringup/share/bam_bringup/launch"
    assert {"graph.launch.py", "composed.launch.py"} <= {p.name for p in launch.iterdir()}


@pytest.mark.slow
def test_every_console_script_is_where_ros2_run_looks(colcon_ws):
    checked = []
    for setup_py in sorted(REPO.glob("src/*/setup.py")):
        pkg = setup_py.parent.name
        for exe in console_scripts(setup_py):
            path = colcon_ws.install / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), f"{pkg}: {path} missing"
            checked.append(f"{pkg}/{exe}")
    assert "bam_experiments/bam" in checked
    # The lookup ros2 run does (ament_index_python), with the workspace's setup.bash sourced.
    probe = (
        "import json, sys; from ament_index_python.packages import get_package_prefix as p;"
        "print(json.dumps({k: p(k) for k in sys.argv[1:]}))"
    )
    out = colcon_ws.run(
        f"{sys.executable} -c '{probe}' {' '.join(PACKAGES)}", cwd=colcon_ws.home
    ).stdout
    prefixes = json.loads(out.strip().splitlines()[-1])
    assert prefixes == {k: str(colcon_ws.install / k) for k in PACKAGES}


@pytest.mark.slow
def test_the_installed_copy_runs_and_finds_its_config(colcon_ws):
    """What the workspace's executables import is the install, and its config is the installed
    share/bam_msgs_py/config (not the source tree, not the interpreter's prefix)."""
    exe = colcon_ws.install / "bam_experiments/lib/bam_experiments/bam"
    interpreter = exe.read_text().splitlines()[0].removeprefix("#!").strip()
    probe = (
        "import json, bam_experiments, bam_msgs_py.config as c, bam_sim.params as s;"
        "print(json.dumps([bam_experiments.__file__, str(c.config_dir()),"
        " str(s.default_sim_yaml())]))"
    )
    proc = colcon_ws.run(f"{interpreter} -c '{probe}'", cwd=colcon_ws.home)
    assert proc.returncode == 0, proc.stdout
    module, config, sim = json.loads(proc.stdout.strip().splitlines()[-1])
    share = colcon_ws.install / "bam_msgs_py/share/bam_msgs_py/config"
    assert Path(module).is_relative_to(site_packages(colcon_ws.install / "bam_experiments"))
    assert Path(config) == share
    assert Path(sim) == share / "sim.yaml"
