"""``ros2 launch`` without an ament index: one line and exit 2 instead of a traceback.

With no ``AMENT_PREFIX_PATH`` (no workspace sourced: the venv of ``make setup`` has the ROS 2
command line but is no ament prefix for the bam packages), ``ros2 launch bam_bringup
graph.launch.py`` ends in ros2launch's own traceback ("OSError: Environment variable
'AMENT_PREFIX_PATH' is not set or empty"), and ``ros2 launch path/to/graph.launch.py`` fails
later, when launch_ros looks up the first node's package. Neither can work without the index.

:class:`AmentIndexCheck` is a ``ros2launch.option`` extension (entry point of this package): it
checks the package-or-file argument of ``ros2 launch`` while the command line is parsed and, when
there is no index, prints :data:`MESSAGE` as one line and exits 2, before anything is loaded. A
package name always needs the index; a launch file only if it is one of bam_bringup's (a file of
another project may well start plain processes). With a workspace sourced (the lab PC: ROS 2's
own ``setup.bash`` always sets the variable) it does nothing.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from ros2launch.option import OptionExtension

ENV = "AMENT_PREFIX_PATH"
MESSAGE = (
    f"{ENV} is not set, so no ROS package can be found: source the workspace first (colcon "
    "build, then source install/setup.bash; README 'Lab PC'), or start bam's graph from the "
    "venv without ros2 launch: tools/loopback-only .venv/bin/container --ve viscous"
)
"""What ``ros2 launch`` says, after ``ros2 launch: error: ``, when there is no ament index."""
PACKAGE_ARGUMENT = "package_name"
"""The dest of ros2launch's first positional argument: a package name or a launch file."""


def has_ament_index() -> bool:
    """True if ``AMENT_PREFIX_PATH`` names anything (ament_index_python raises otherwise)."""
    return bool(os.environ.get(ENV, "").strip(os.pathsep + " "))


def is_bam_launch_file(path: str) -> bool:
    """True for a launch file of bam_bringup (``.../bam_bringup/launch/*.launch.py``: the source
    tree's or an install's ``share/bam_bringup/launch``)."""
    p = Path(path).resolve()
    return (
        p.name.endswith(".launch.py")
        and p.parent.name == "launch"
        and (p.parent.parent.name == "bam_bringup")
    )


def needs_index(package_or_file: str) -> bool:
    """True if ``ros2 launch PACKAGE_OR_FILE`` cannot work without an ament index (module doc)."""
    if not os.path.isfile(package_or_file):
        return True  # package mode: the package's share folder comes from the index
    return is_bam_launch_file(package_or_file)


def checked_package_or_file(value: str) -> str:
    """The argparse type of ros2launch's ``package_name``: ``value``, or one line on stderr and
    exit 2 when it needs an ament index and there is none."""
    if not has_ament_index() and needs_index(value):
        print(f"ros2 launch: error: {MESSAGE}", file=sys.stderr)
        raise SystemExit(2)
    return value


class AmentIndexCheck(OptionExtension):
    """The ``ros2launch.option`` extension (module doc); adds no option of its own."""

    def add_arguments(self, parser: Any, cli_name: str, *, argv: Any = None) -> None:
        """Give ros2launch's package-or-file argument the check as its argparse type."""
        for action in parser._actions:  # argparse keeps the actions only there
            if action.dest == PACKAGE_ARGUMENT and action.type is None:
                action.type = checked_package_or_file
