"""One law, interpreted or compiled: the registry behind the batch engine's numba kernels.

A per-period law of the simulated closed loop (a plant substep, a sensor, the velocity estimator,
a controller stage, a VE) is written once, as a plain function of floats, ints, bools and tuples
of them: no objects, no lists, no numpy beyond scalar math. ``@law`` marks it and returns it
unchanged, so the classes of the nodes call the very same function, interpreted, and importing a
module never imports numba (the lab PC's apt Jazzy has none).

Only the batch engine compiles. :func:`compiled` makes a numba ``njit`` kernel of a loop over
those laws: every registered law becomes callable from compiled code (``register_jitable``: the
Python function stays what it is), and the kernel is cached on disk under a folder keyed by a
hash of the sources of every module that holds a law and of the kernel's own module, so that an
edited law can never run through a stale cache (numba's own cache looks at the top function's
file only). The first call of a kernel in a process (numba compiles it, about a minute, or
loads it from the cache) holds an exclusive lock on a file beside that cache: processes started
together (a sweep's workers on a cold cache, CI's ``make kernel`` beside the tests) compile it
once, the others wait for it and load it. With ``BAM_ENGINE=python``, or without numba,
:func:`compiled` returns the loop itself: the same numbers, interpreted (a test checks that
they are identical).
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, overload

__all__ = ["ENGINE_ENV", "compiled", "engine", "law", "registered_laws"]

F = TypeVar("F", bound=Callable[..., Any])

ENGINE_ENV = "BAM_ENGINE"
"""Environment variable: "python" forces the interpreted engine; unset or "numba" compiles if
numba is importable."""

_LAWS: dict[str, Callable[..., Any]] = {}
_INLINE: set[str] = set()
_jitable: set[str] = set()
_kernels: dict[str, Callable[..., Any]] = {}


@overload
def law(fn: F, *, inline: bool = False) -> F: ...


@overload
def law(*, inline: bool = False) -> Callable[[F], F]: ...


def law(fn: Any = None, *, inline: bool = False) -> Any:
    """Register ``fn`` as a law the compiled engine may call; returns ``fn`` itself.

    ``@law(inline=True)``: numba inlines the law's body into its compiled callers instead of
    calling it, for the per-period laws that take or return large state and parameter tuples
    (a call copies them in and out every period): the plant's period, substeps, record and
    energy, the controller's period, the guard, the velocity estimator and the VE. Kernel time
    per 1 ms period on the 2-core VM (loaded): ~1.5 µs with no law inlined, ~1.1 µs with these;
    every law inlined gave ~0.9 µs but took ~9 min to compile (these: ~45 s)."""

    def register(f: F) -> F:
        name = f"{f.__module__}.{f.__qualname__}"
        _LAWS[name] = f
        if inline:
            _INLINE.add(name)
        return f

    return register if fn is None else register(fn)


def registered_laws() -> dict[str, Callable[..., Any]]:
    """Every law registered so far, by ``module.qualname``."""
    return dict(_LAWS)


def engine() -> str:
    """ "numba" when kernels compile in this process, else "python" (``BAM_ENGINE`` or no numba)."""
    wanted = os.environ.get(ENGINE_ENV, "numba").strip().lower()
    if wanted not in ("numba", "python"):
        raise ValueError(f"{ENGINE_ENV} must be 'numba' or 'python', got {wanted!r}")
    if wanted == "python":
        return "python"
    try:
        importlib.import_module("numba")
    except ImportError:
        return "python"
    return "numba"


def _sources_key(modules: set[str]) -> str:
    """sha256 over the source files of ``modules``, numba's and Python's versions."""
    import numba

    h = hashlib.sha256(f"{numba.__version__} {sys.version}".encode())
    for name in sorted(modules):
        file = getattr(sys.modules[name], "__file__", None)
        if file is not None:
            h.update(name.encode())
            h.update(Path(file).read_bytes())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """Where compiled kernels are cached: ``$XDG_CACHE_HOME/bam/numba`` (``~/.cache/bam/numba``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "bam" / "numba"


def compiled(loop: F) -> F:
    """``loop`` as a cached numba kernel over the registered laws, or ``loop`` itself when the
    engine is "python" (see the module docstring). Compilation happens on the first call."""
    if engine() == "python":
        return loop
    key = f"{loop.__module__}.{loop.__qualname__}"
    if key in _kernels:
        return _kernels[key]  # type: ignore[return-value]
    import numba
    from numba.core import config
    from numba.extending import register_jitable

    for name, fn in _LAWS.items():
        if name not in _jitable:
            register_jitable(inline="always" if name in _INLINE else "never")(fn)
            _jitable.add(name)
    modules = {fn.__module__ for fn in _LAWS.values()} | {loop.__module__}
    folder = cache_root() / _sources_key(modules)
    config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    kernel: Any = _FirstCallLocked(numba.njit(cache=True)(loop), folder / f"{key}.lock")
    _kernels[key] = kernel
    return kernel


class _FirstCallLocked:
    """A numba kernel whose first call in this process (compiling it, or loading it from the
    cache) holds an exclusive ``flock`` on ``lock_path``; later calls go straight through."""

    def __init__(self, kernel: Any, lock_path: Path) -> None:
        self.kernel = kernel
        self.lock_path = lock_path
        self._ready = False

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self._ready:
            return self.kernel(*args, **kwargs)
        import fcntl

        self.lock_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.lock_path, "a") as held:
            fcntl.flock(held, fcntl.LOCK_EX)
            try:
                out = self.kernel(*args, **kwargs)
            finally:
                fcntl.flock(held, fcntl.LOCK_UN)
        self._ready = True
        return out

    def __getattr__(self, name: str) -> Any:  # the dispatcher's own: stats, signatures, ...
        return getattr(self.kernel, name)
