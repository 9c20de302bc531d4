"""The mypyc build of bench/compiled_loop.py (tools/mypyc_build.py): extension modules left in
``src/`` by a build (``--keep``, an interrupted run) must match their sources, else the stale
extension would shadow the edited ``.py``. (The bench itself checks that the compiled and the
interpreted closed loops give bit-identical Traces.)"""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _load(name: str) -> object:
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


build = _load("mypyc_build")


def test_the_extension_modules_match_their_sources() -> None:
    """No compiled module is older than its source (or none is built at all)."""
    assert build.stale() == "", f"{build.stale()}: rebuild, or `tools/mypyc_build.py clean`"


def test_the_stamp_follows_every_compiled_source(tmp_path: Path, monkeypatch) -> None:
    """Editing any compiled source changes the digest ``check`` compares with the stamp."""
    copy = tmp_path / "src"
    for p in build.sources():
        dst = copy / p.relative_to(ROOT / "src")
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(p.read_bytes())
    monkeypatch.setattr(build, "ROOT", tmp_path)
    before = build.sources_digest()
    last = build.sources()[-1]  # in the copy now
    assert last.is_relative_to(copy)
    last.write_bytes(last.read_bytes() + b"\n")
    assert build.sources_digest() != before
