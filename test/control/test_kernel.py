"""bam_control.kernel: a registered law compiles into a kernel with the interpreted numbers, the
engine can be forced to Python, and the cache folder follows the laws' sources."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from bam_control import kernel

numba = pytest.importorskip("numba")

HERE = Path(__file__).parent


def test_compiled_loop_is_bit_identical_to_the_interpreted_one(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    laws = importlib.import_module("kernel_laws")
    assert "kernel_laws.pair" in kernel.registered_laws()
    fast = kernel.compiled(laws.loop)
    assert fast is not laws.loop
    for n, x in ((1, 0.0), (1000, 0.3), (5000, -2.5)):
        assert fast(n, x) == laws.loop(n, x)
    assert type(laws.pair).__name__ == "function"  # the classes call the plain function
    assert any(tmp_path.joinpath("bam", "numba").iterdir())  # cached under the keyed folder


def test_python_engine_returns_the_loop_itself(monkeypatch) -> None:
    monkeypatch.setenv(kernel.ENGINE_ENV, "python")
    laws = importlib.import_module("kernel_laws")
    assert kernel.engine() == "python"
    assert kernel.compiled(laws.loop) is laws.loop
    monkeypatch.setenv(kernel.ENGINE_ENV, "fortran")
    with pytest.raises(ValueError, match="BAM_ENGINE"):
        kernel.engine()


PROBE = (
    "import edited_laws\n"
    "from bam_control.kernel import compiled\n"
    "k = compiled(edited_laws.loop)\n"
    "print(k(100, 0.5)[0], sum(k.stats.cache_hits.values()))\n"
)
"""A process that compiles (or loads) the probe's kernel: its result and its cache hits."""


def _edited_laws(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    src = tmp_path / "src"
    src.mkdir()
    law_file = src / "edited_laws.py"
    law_file.write_text((HERE / "kernel_laws.py").read_text())
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(src), "PATH": "/usr/bin"}
    return law_file, env


def test_processes_started_together_compile_the_kernel_once(tmp_path) -> None:
    """The first call holds a lock beside the cache: of three processes started at once on an
    empty cache, one compiles and the others wait and load its kernel from the cache."""
    _, env = _edited_laws(tmp_path)
    procs = [
        subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(3)
    ]
    outs = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert len({float(o[0]) for o in outs}) == 1
    assert sorted(int(o[1]) for o in outs) == [0, 1, 1]


def test_cache_hits_in_a_second_process_and_misses_after_an_edit(tmp_path) -> None:
    law_file, env = _edited_laws(tmp_path)
    probe = PROBE

    def run() -> tuple[float, int]:
        out = subprocess.run(
            [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
        ).stdout.split()
        return float(out[0]), int(out[1])

    first, hits_first = run()
    second, hits_second = run()
    assert (hits_first, hits_second) == (0, 1) and first == second
    law_file.write_text(law_file.read_text().replace("c * x * x", "c * x * x * 2.0"))
    edited, hits_edited = run()
    assert hits_edited == 0 and edited != first  # a new key: the edited law was compiled afresh
