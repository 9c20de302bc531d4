"""Run a script or module interpreted even while tools/mypyc_build.py's extension modules exist.

tools/mypyc_build.py puts mypyc extension modules beside the sources in ``src/*/*/``; Python
imports an extension module before the ``.py`` of the same name. Under this
runner the finders of the folders under ``src/`` see only ``.py`` files, so every module of the
project is the interpreted one (the fallback: the same numbers, bit for bit)::

    .venv/bin/python tools/interpreted.py bench/closed_loop.py --seconds 2
    .venv/bin/python tools/interpreted.py -m bam_experiments.cli reproduce --seed 0

``hide_compiled()`` does the same inside a process that has imported nothing of the project yet.
"""

from __future__ import annotations

import importlib.machinery as machinery
import runpy
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def hide_compiled(src: Path = SRC) -> None:
    """From now on, folders under ``src`` import their ``.py`` files only (not the extension
    modules beside them); a project module imported before this call stays as it is."""
    source_only = machinery.FileFinder.path_hook(
        (machinery.SourceFileLoader, machinery.SOURCE_SUFFIXES),
        (machinery.SourcelessFileLoader, machinery.BYTECODE_SUFFIXES),
    )
    root = str(src.resolve())

    def hook(path: str) -> object:
        if not str(Path(path).resolve()).startswith(root):
            raise ImportError("not a project folder")
        return source_only(path)

    sys.path_hooks.insert(0, hook)
    sys.path_importer_cache.clear()


def main(argv: list[str]) -> None:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return
    hide_compiled()
    if argv[0] == "-m":
        sys.argv = argv[1:]
        runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
    else:
        sys.argv = argv
        sys.path.insert(0, str(Path(argv[0]).resolve().parent))
        runpy.run_path(argv[0], run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1:])
