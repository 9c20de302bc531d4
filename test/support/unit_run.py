"""``make unit`` (``pytest --unit``): the ROS-free, in-process tests, in well under a minute.

A unit run leaves out every test marked ``ros`` (uses rclpy: a context in this process or node
processes) or ``slow`` (more than about a second on 2 cores: a long simulation, a bam run, a
build; test/README.md), and proves that what is left needs no ROS: ``rclpy`` is made
unimportable in this process (an import hook, :class:`RclpyBlocker`, first on ``sys.meta_path``)
and in every child (a package of that name that raises ImportError, first on ``$PYTHONPATH``),
and the ``colcon_ws`` fixture refuses to build. So an unmarked test that uses
rclpy fails the unit run instead of passing unnoticed. Test modules marked ``ros`` or ``slow`` as a
whole (``pytestmark``) are not even imported; any other test module must import without rclpy.
"""

from __future__ import annotations

import ast
import importlib.abc
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

UNIT_EXCLUDED = ("ros", "slow")
"""Markers a unit run leaves out."""

BLOCKED_MESSAGE = (
    "rclpy is blocked in the unit run (make unit / pytest --unit): a test that uses rclpy must "
    "be marked @pytest.mark.ros (test/support/unit_run.py)"
)


def module_marks(path: Path) -> set[str]:
    """Names of the ``pytest.mark.<name>`` markers of the module-level ``pytestmark`` in ``path``
    (read from the source, without importing it)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets
        ):
            return {
                n.attr
                for n in ast.walk(node.value)
                if isinstance(n, ast.Attribute)
                and isinstance(n.value, ast.Attribute)
                and n.value.attr == "mark"
            }
    return set()


def block_rclpy(folder: Path) -> Path:
    """Write a package ``rclpy`` into ``folder`` whose import raises ImportError; returns
    ``folder`` (put it first on the children's ``$PYTHONPATH``)."""
    pkg = folder / "rclpy"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text(f"raise ImportError({BLOCKED_MESSAGE!r})\n", encoding="utf-8")
    return folder


class RclpyBlocker(importlib.abc.MetaPathFinder):
    """An import hook (first on ``sys.meta_path``) under which ``import rclpy`` raises
    ImportError with :data:`BLOCKED_MESSAGE`."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> None:
        if fullname == "rclpy" or fullname.startswith("rclpy."):
            raise ImportError(BLOCKED_MESSAGE)
        return None
