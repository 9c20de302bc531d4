"""One lookup for config files and executables: $BAM_CONFIG_DIR, the ament index, the source.

The ament prefixes here are folders made by the test (the marker file of the ament index and a
``share/bam_msgs_py/config``), exactly what a colcon install has; ``AMENT_PREFIX_PATH`` names
them as ``source install/setup.bash`` would.
"""

from __future__ import annotations

import os
import shutil
import stat
import sys
from pathlib import Path

import pytest

from bam_msgs_py.config import config_dir, config_file, executable, source_config_dir
from bam_sim.params import default_sim_yaml, load_sim_params

REPO_CONFIG = Path(__file__).resolve().parents[2] / "config"


def _prefix(root: Path, package: str, config: bool = False, exe: str | None = None) -> Path:
    """A colcon-install-like prefix holding ``package`` (and its config or an executable)."""
    index = root / "share/ament_index/resource_index/packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / package).write_text("")
    if config:
        cfg = root / "share" / package / "config"
        shutil.copytree(REPO_CONFIG, cfg)
    if exe:
        path = root / "lib" / package / exe
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("#!/bin/sh\n")
        path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return root


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    monkeypatch.delenv("BAM_CONFIG_DIR", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    return monkeypatch


def test_source_tree_without_an_install(clean_env):
    assert source_config_dir() == REPO_CONFIG
    assert config_dir() == REPO_CONFIG
    assert default_sim_yaml() == REPO_CONFIG / "sim.yaml"


def test_installed_share_folder_comes_before_the_source_tree(clean_env, tmp_path):
    prefix = _prefix(tmp_path / "install", "bam_msgs_py", config=True)
    other = _prefix(tmp_path / "other", "bam_driver")
    clean_env.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(other), str(prefix)]))
    share = prefix / "share/bam_msgs_py/config"
    assert config_dir() == share
    assert config_file("driver.yaml") == share / "driver.yaml"
    # The driver's sim.yaml (the file `ros2 run bam_driver driver` failed on) too.
    assert default_sim_yaml() == share / "sim.yaml"


def test_an_index_entry_without_config_falls_back_to_the_source(clean_env, tmp_path):
    clean_env.setenv("AMENT_PREFIX_PATH", str(_prefix(tmp_path / "install", "bam_msgs_py")))
    assert config_dir() == REPO_CONFIG


def test_bam_config_dir_comes_first(clean_env, tmp_path):
    prefix = _prefix(tmp_path / "install", "bam_msgs_py", config=True)
    clean_env.setenv("AMENT_PREFIX_PATH", str(prefix))
    mine = tmp_path / "mine"
    mine.mkdir()
    original = (REPO_CONFIG / "sim.yaml").read_text()
    sim = original.replace("linear_mass_kg: 3.56", "linear_mass_kg: 4.25")
    assert sim != original
    (mine / "sim.yaml").write_text(sim)
    clean_env.setenv("BAM_CONFIG_DIR", str(mine))
    assert config_dir() == mine
    assert default_sim_yaml() == mine / "sim.yaml"
    assert load_sim_params().plant.linear_mass_kg == 4.25
    with pytest.raises(FileNotFoundError, match=r"controller\.yaml"):
        config_file("controller.yaml")


def test_bam_config_dir_must_be_a_folder(clean_env, tmp_path):
    clean_env.setenv("BAM_CONFIG_DIR", str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="BAM_CONFIG_DIR"):
        config_dir()


def test_executable_from_the_ament_prefix_then_beside_the_interpreter(clean_env, tmp_path):
    here = Path(sys.executable).with_name("controller")
    assert executable("bam_control", "controller") == str(here)
    prefix = _prefix(tmp_path / "install", "bam_control", exe="controller")
    clean_env.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert executable("bam_control", "controller") == str(prefix / "lib/bam_control/controller")
    with pytest.raises(FileNotFoundError, match="no_such_exe"):
        executable("bam_control", "no_such_exe")
