"""The closed loop's per-period modules compiled with mypyc, in place: bench/compiled_loop.py's
compiled engine (a measurement: the project runs interpreted, the gain is about ×1.2).

``build`` compiles :data:`MODULES` (the typed sources as they are) into extension modules beside
the ``.py`` files in ``src/*/*/`` (one shared library ``bam_sim/_compiled__mypyc*.so`` and a shim
per module), which Python then imports instead of the ``.py`` files; ``clean`` removes them.
tools/interpreted.py runs the sources interpreted even while they are there. The build writes
the SHA-256 of the sources it compiled to :data:`STAMP`; ``check`` (and
test/sim/test_compiled_engine.py) fails while extension modules are present but a source changed
since, since the stale extension would shadow the edited ``.py``. ``MYPYC_OPT_LEVEL`` (default
3) sets gcc's -O level.

    .venv/bin/python tools/mypyc_build.py build | clean | check | exists | list
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "mypyc"
STAMP = BUILD / "sources.sha256"
GROUP = "bam_sim._compiled"
"""The shared library's module (``bam_sim/_compiled__mypyc*.so``)."""

MODULES = {
    "bam_sim": [
        "plant",
        "joint_friction",
        "energy_ledger",
        "brake",
        "sensors",
        "noise",
        "operator",
        "backend",
    ],
    "bam_control": [
        "interaction_controller",
        "command_stage",
        "force_tracking",
        "kinematics",
        "hybrid_switch",
        "sample_assembler",
        "actuator_maps",
        "band_modifiers",
        "brake_hysteresis",
        "feed_forward",
        "release_policy",
    ],
    "bam_driver": ["driver_core", "velocity", "passivity_guard"],
    "bam_virtual_env": ["base", "coulomb", "viscous", "free", "wall"],
}
"""The compiled modules, per package. Left interpreted on purpose: ``bam_control.friction`` (its
value-restricted TypeVar, float or array, does not type-check under mypyc) and
``bam_driver.backends`` (``@runtime_checkable`` refuses a compiled Protocol) and
``bam_driver.brake_lut`` (a compiled dataclass's annotations are plain runtime types, ``tuple``
for ``tuple[float, ...]``: the parameter specs, :func:`bam_msgs_py.param_spec.check_fields`,
refuse them; scalar fields, as ``GuardParams``', are unaffected) and ``bam_experiments.closed_loop``
(its loop calls the compiled cores through bound methods, so compiling it gains little, and the
``Trace`` dataclass's class constant would become a field)."""


def sources() -> list[Path]:
    """The ``.py`` files of :data:`MODULES`."""
    return [ROOT / "src" / pkg / pkg / f"{m}.py" for pkg, mods in MODULES.items() for m in mods]


def sources_digest() -> str:
    """SHA-256 over the names and contents of :func:`sources`."""
    h = hashlib.sha256()
    for p in sources():
        h.update(str(p.relative_to(ROOT)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def extensions() -> list[Path]:
    """The extension modules present in ``src/`` (what ``clean`` removes)."""
    return sorted(p for p in (ROOT / "src").glob("*/*/*.so"))


def build() -> None:
    from mypyc.build import mypycify
    from setuptools import setup

    os.chdir(ROOT)
    pkgs = sorted({p.parent.name for p in (ROOT / "src").glob("*/*/__init__.py")})
    paths = [str(p.relative_to(ROOT)) for p in sources()]
    digest = sources_digest()
    setup(
        name="bam-compiled",
        packages=[],
        package_dir={p: f"src/{p}/{p}" for p in pkgs},
        ext_modules=mypycify(
            ["--config-file", "pyproject.toml", *paths],
            group_name=GROUP,
            opt_level=os.environ.get("MYPYC_OPT_LEVEL", "3"),
        ),
        script_args=[
            "--quiet",
            "build_ext",
            "--inplace",
            "--force",  # the C files are the same at every opt level: rebuild anyway
            "--build-temp",
            str(BUILD / "temp"),
            "--build-lib",
            str(BUILD / "lib"),
        ],
    )
    STAMP.write_text(digest + "\n", encoding="utf-8")
    print(f"compiled {len(paths)} modules: {len(extensions())} extension modules in src/")


def clean() -> None:
    for p in extensions():
        p.unlink()
    STAMP.unlink(missing_ok=True)


def stale() -> str:
    """Why the extension modules in ``src/`` do not match the sources ('' when they do, or when
    there are none)."""
    if not extensions():
        return ""
    if not STAMP.exists():
        return f"extension modules in src/ but no {STAMP.relative_to(ROOT)}"
    if STAMP.read_text(encoding="utf-8").strip() != sources_digest():
        return "a compiled module's source changed since the build"
    return ""


def main(argv: list[str]) -> int:
    cmd = argv[0] if argv else "list"
    if cmd == "build":
        build()
    elif cmd == "clean":
        clean()
    elif cmd == "check":
        why = stale()
        if why:
            print(f"{why}: run `tools/mypyc_build.py build` again, or `clean`", file=sys.stderr)
            return 1
    elif cmd == "exists":
        return 0 if extensions() else 1
    elif cmd == "list":
        print("\n".join(f"{pkg}.{m}" for pkg, mods in MODULES.items() for m in mods))
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
