"""The tree's structure rules (docs/ARCHITECTURE.md, "Structure"), checked on every file.

- a node file (``*_node.py``) is a thin ROS shell: at most :data:`NODE_LINES` lines;
- a module of ``src/`` over :data:`MODULE_LINES` lines says why in its module docstring, in a
  sentence starting "Over 500 lines because";
- no tracker reference ("issue #14") in ``src/`` or ``bench/``: it means nothing to a reader of
  the code;
- no ``sys.path`` insertion in ``test/``: shared helpers live in ``test/support``, which
  pyproject.toml puts on the path.

The literal values of Table I and the mass have their own check (test/bringup/test_one_source.py).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NODE_LINES = 300
MODULE_LINES = 500
REASON = "Over 500 lines because"
TRACKER = re.compile(r"\bissues?\s*#\s*\d+", re.IGNORECASE)
PATH_INSERT = re.compile(r"sys\.path\.(insert|append)\(")


def _python_files(top: str) -> list[Path]:
    skip = {"__pycache__", "build", "install", ".venv", ".venv-jazzy"}
    return [
        p
        for p in sorted((ROOT / top).rglob("*.py"))
        if not skip & set(p.relative_to(ROOT).parts)
        and not any(part.endswith(".egg-info") for part in p.parts)
    ]


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def test_the_scans_see_the_tree() -> None:
    src = _python_files("src")
    assert any(p.name == "driver_node.py" for p in src)
    assert any(p.name == "conftest.py" for p in _python_files("test"))
    assert _python_files("bench")


def test_node_files_are_thin_shells() -> None:
    nodes = [p for p in _python_files("src") if p.name.endswith("_node.py")]
    assert len(nodes) >= 5
    long = [f"{p.relative_to(ROOT)}: {_lines(p)} lines" for p in nodes if _lines(p) > NODE_LINES]
    assert not long, f"node files over {NODE_LINES} lines:\n" + "\n".join(long)


def test_long_modules_state_why() -> None:
    unexplained = []
    for p in _python_files("src"):
        n = _lines(p)
        if n <= MODULE_LINES:
            continue
        doc = ast.get_docstring(ast.parse(p.read_text(encoding="utf-8"))) or ""
        if REASON not in " ".join(doc.split()):
            unexplained.append(f"{p.relative_to(ROOT)}: {n} lines")
    assert not unexplained, (
        f'modules over {MODULE_LINES} lines without "{REASON} ..." in their docstring '
        "(split them by role, or say why not):\n" + "\n".join(unexplained)
    )


def test_no_tracker_references_in_code() -> None:
    found = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for top in ("src", "bench")
        for p in _python_files(top)
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if TRACKER.search(line)
    ]
    assert not found, "tracker references in src/ or bench/:\n" + "\n".join(found)


def test_tests_share_helpers_through_the_support_package() -> None:
    me = Path(__file__).resolve()
    found = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in _python_files("test")
        if p.resolve() != me
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if PATH_INSERT.search(line)
    ]
    assert not found, "sys.path changed in test/ (use test/support):\n" + "\n".join(found)
    assert (ROOT / "test" / "support" / "ros_helpers.py").is_file()
