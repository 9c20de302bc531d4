"""Where the project's configuration files and executables live (no rclpy import).

One lookup for every config file (:func:`config_dir`), in this order:

1. ``$BAM_CONFIG_DIR``, if set (it must then be a folder);
2. ``share/bam_msgs_py/config`` of the install prefix the ament index names for ``bam_msgs_py``
   (a colcon workspace whose ``install/setup.bash`` is sourced: the lab PC, ``ros2 run``);
3. the source tree's ``config/`` above this file (editable installs: ``make setup``, the tests).

Executables of other bam packages (:func:`executable`): ``lib/<package>/<name>`` of the ament
prefix of that package (where ``ros2 run`` looks), else the console script beside the running
interpreter (``.venv/bin``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

CONFIG_ENV = "BAM_CONFIG_DIR"
CONFIG_PACKAGE = "bam_msgs_py"
"""The package whose ``share/<package>/config`` holds the installed config files."""
_MARKER = "controller.yaml"


def _ament_prefix(package: str) -> Path | None:
    """The install prefix the ament index gives for ``package``, or None (not installed there,
    no ``AMENT_PREFIX_PATH``)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        return None


def installed_config_dir() -> Path | None:
    """``share/bam_msgs_py/config`` of the ament-indexed install, if it exists (the package's
    share directory, as ``get_package_share_directory`` gives it)."""
    prefix = _ament_prefix(CONFIG_PACKAGE)
    if prefix is None:
        return None
    share = prefix / "share" / CONFIG_PACKAGE / "config"
    return share if (share / _MARKER).is_file() else None


def source_config_dir() -> Path | None:
    """The source tree's ``config/`` above this module (an editable install), if any."""
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "config"
        if (candidate / _MARKER).is_file():
            return candidate
    return None


def config_dir() -> Path:
    """The folder holding ``sim.yaml``, ``controller.yaml`` and the other config files.

    ``$BAM_CONFIG_DIR``, then the ament-indexed install, then the source tree (module doc).
    Raises FileNotFoundError if none is found or ``$BAM_CONFIG_DIR`` names no folder.
    """
    env = os.environ.get(CONFIG_ENV)
    if env:
        path = Path(env)
        if not path.is_dir():
            raise FileNotFoundError(f"{CONFIG_ENV}={env} is not a folder")
        return path
    for found in (installed_config_dir(), source_config_dir()):
        if found is not None:
            return found
    raise FileNotFoundError(
        f"no bam config folder found: set {CONFIG_ENV}, or source the colcon workspace's "
        f"install/setup.bash (share/{CONFIG_PACKAGE}/config)"
    )


def config_file(name: str) -> Path:
    """Path of one config file by name (e.g. ``"sim.yaml"``); raises if it does not exist."""
    path = config_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    return path


def executable(package: str, name: str) -> str:
    """Path of the bam executable ``name`` of ``package``, for starting it as a child process.

    ``lib/<package>/<name>`` under the package's ament prefix (what ``ros2 run`` starts), else the
    console script beside the running interpreter. Raises FileNotFoundError if neither exists.
    """
    prefix = _ament_prefix(package)
    candidates = [prefix / "lib" / package / name] if prefix is not None else []
    candidates.append(Path(sys.executable).with_name(name))
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return str(path)
    raise FileNotFoundError(
        f"executable {name} of {package} not found (looked in {', '.join(map(str, candidates))})"
    )
