"""Benchmark: the closed loop interpreted and compiled with mypyc, in one run, and their Traces.

The cases of bench/closed_loop.py (viscous pitch and Coulomb linear, controller off and on) in
two engines: the interpreted one (tools/interpreted.py hides the extension modules) and the
per-period modules compiled by mypyc as they are (tools/mypyc_build.py; built in place for the
run when they are not there, a minute or two of gcc, and removed again unless ``--keep``). Each
engine runs in its own child process, the two alternating round by round (best of
``--repeats``), so both meet the same load on the host. Prints µs per control period (CPU time
of the process: less sensitive to other load), the real-time factor, the ratio interpreted /
compiled, and whether the two Traces are bit-identical (every array, the counters, the guard);
exit status 1 when they differ.

Measured (2-core VM under load, 2 s, best of 3): interpreted 84-97 µs, compiled 69-81 µs per
period, ×1.2, every Trace bit-identical: below the ×2 that would pay for a second build path,
so the project runs interpreted (the measurement is kept to re-check after a refactor).

    .venv/bin/python bench/compiled_loop.py [--seconds S] [--repeats R] [--keep] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CASES = [(exp, axis, mode) for exp, axis in (("viscous", "pitch"), ("coulomb", "linear"))
         for mode in ("off", "on")]  # fmt: skip


def trace_digest(trace: Any) -> str:
    """SHA-256 over every field of a Trace: each array's dtype, shape and bytes, the rest repr."""
    h = hashlib.sha256()
    for f in dataclasses.fields(trace):
        v = getattr(trace, f.name)
        h.update(f.name.encode())
        if hasattr(v, "tobytes"):
            h.update(f"{v.dtype}{v.shape}".encode())
            h.update(v.tobytes())
        else:
            h.update(repr(v).encode())
    return h.hexdigest()


def child(engine: str, seconds: float) -> None:
    """One round of every case in this process; prints one JSON line."""
    if engine == "interpreted":
        sys.path.insert(0, str(ROOT / "tools"))
        from interpreted import hide_compiled

        hide_compiled()
    import bam_sim.plant
    from bam_control.interaction_controller import InteractionController
    from bam_control.params import ControllerParams
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve, load_config

    cfg = load_config()
    out: dict[str, Any] = {"compiled": not str(bam_sim.plant.__file__).endswith(".py")}
    for exp, axis, mode in CASES:
        sim, ve = _trial_sim(cfg, exp, axis), _trial_ve(cfg, exp, axis)
        ctl = InteractionController(ControllerParams(mode=mode))
        t0, c0 = time.perf_counter(), time.process_time()
        trace = run_closed_loop(sim, seconds, 0, ve=ve, controller=ctl)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        out[f"{exp} {axis} {mode}"] = {"wall_s": wall, "cpu_s": cpu, "digest": trace_digest(trace)}
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    ap.add_argument("--keep", action="store_true", help="keep the extension modules it built")
    ap.add_argument("--child", choices=("interpreted", "compiled"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.seconds)
        return
    build = [sys.executable, str(ROOT / "tools" / "mypyc_build.py")]
    subprocess.run([*build, "check"], check=True)  # stale extension modules: rebuild first
    built = subprocess.run([*build, "exists"], check=False).returncode != 0
    if built:
        print("building the compiled engine (tools/mypyc_build.py build) ...", flush=True)
        subprocess.run([*build, "build"], check=True, cwd=ROOT, capture_output=True)
    try:
        measure(args)
    finally:
        if built and not args.keep:
            subprocess.run([*build, "clean"], check=True)


def measure(args: argparse.Namespace) -> None:
    rounds: dict[str, list[dict[str, Any]]] = {"interpreted": [], "compiled": []}
    for _ in range(args.repeats):
        for engine in rounds:
            cmd = [sys.executable, __file__, "--child", engine, "--seconds", str(args.seconds)]
            res = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
            rounds[engine].append(json.loads(res.stdout.splitlines()[-1]))
    n = round(args.seconds * 1000)
    compiled = all(r["compiled"] for r in rounds["compiled"])
    print(f"control period 1.0 ms, {n} periods per run, best of {args.repeats} rounds")
    print(f"compiled child: {'mypyc extension modules' if compiled else 'NOT compiled (no .so)'}")
    print(
        f"{'case':<24}{'interp us':>10}{'x rt':>7}{'compiled us':>13}{'x rt':>7}{'ratio':>7}"
        f"  {'wall us i/c':>15}  trace"
    )
    doc: dict[str, Any] = {"seconds": args.seconds, "repeats": args.repeats, "compiled": compiled}
    cases: dict[str, Any] = {}
    for exp, axis, mode in CASES:
        name = f"{exp} {axis} {mode}"
        fig = {}
        for engine, rs in rounds.items():
            fig[engine] = {
                "cpu_us": min(r[name]["cpu_s"] for r in rs) / n * 1e6,
                "wall_us": min(r[name]["wall_s"] for r in rs) / n * 1e6,
            }
        digests = {r[name]["digest"] for rs in rounds.values() for r in rs}
        same = len(digests) == 1
        i, c = fig["interpreted"]["cpu_us"], fig["compiled"]["cpu_us"]
        print(
            f"{name:<24}{i:>10.2f}{1e3 / i:>7.1f}{c:>13.2f}{1e3 / c:>7.1f}{i / c:>7.2f}"
            f"  {fig['interpreted']['wall_us']:>7.1f}/{fig['compiled']['wall_us']:<7.1f}"
            f"  {'bit-identical' if same else 'DIFFERENT'}"
        )
        cases[name] = {**fig, "ratio_cpu": i / c, "trace_identical": same}
    doc["cases"] = cases
    if args.json is not None:
        args.json.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    if not all(c["trace_identical"] for c in cases.values()):
        sys.exit("the compiled and interpreted Traces differ")


if __name__ == "__main__":
    main()
