"""Where the project's configuration files live (no ROS import).

Search order: ``$BAM_CONFIG_DIR``; the source tree's ``config/`` (editable installs and tests);
``share/bam_msgs_py/config`` of an installed prefix (colcon on the lab PC).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def config_dir() -> Path:
    """The folder holding ``sim.yaml``, ``controller.yaml`` and the other config files."""
    env = os.environ.get("BAM_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "config"
        if (candidate / "controller.yaml").is_file():
            return candidate
    share = Path(sys.prefix) / "share" / "bam_msgs_py" / "config"
    if share.is_dir():
        return share
    raise FileNotFoundError("no bam config folder found; set BAM_CONFIG_DIR")


def config_file(name: str) -> Path:
    """Path of one config file by name (e.g. ``"sim.yaml"``); raises if it does not exist."""
    path = config_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    return path
