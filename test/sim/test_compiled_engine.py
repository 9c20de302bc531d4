"""The optional compiled engine (tools/mypyc_build.py, ``make compiled``): the closed loop built
with mypyc gives the Traces of the interpreted sources bit for bit, and a stale build (a source
edited since) is caught instead of shadowing the edited ``.py``."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench" / "compiled_loop.py"


def _load(name: str) -> object:
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


build = _load("mypyc_build")


def test_the_extension_modules_match_their_sources() -> None:
    """No compiled module is older than its source (or none is built at all)."""
    assert build.stale() == "", f"{build.stale()}: run `make compiled` or `make interpreted`"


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


def _run(engine: str) -> dict:
    cmd = [sys.executable, str(BENCH), "--child", engine, "--seconds", "0.3"]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
    return json.loads(res.stdout.splitlines()[-1])


@pytest.mark.slow
@pytest.mark.skipif(not build.extensions(), reason="no compiled engine: `make compiled` builds it")
def test_compiled_and_interpreted_closed_loops_give_identical_traces() -> None:
    """Viscous pitch and Coulomb linear, controller on and off: every array of the Trace, the
    counters and the guard, the same bits in both engines (each in its own process)."""
    compiled, interpreted = _run("compiled"), _run("interpreted")
    assert compiled.pop("compiled") is True
    assert interpreted.pop("compiled") is False
    assert len(compiled) == 4
    for case, fig in compiled.items():
        assert fig["digest"] == interpreted[case]["digest"], case
