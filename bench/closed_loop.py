"""Benchmark: the 3-DOF closed loop (DriverCore + plant + operator + VE + controller) at 1 kHz.

Prints µs per control period and the real-time factor (1 ms / time per period) for a bare loop
(same iteration count, a no-op call) and the closed loop with the viscous and Coulomb fields,
control off and on, for both engines in the same run: the batch kernel (numba, one compiled loop
over all periods: bam_experiments.closed_loop_kernel) and the Python loop (``BAM_ENGINE=python``).
Goal: >= 100x real time per core with the kernel. Also prints the kernel's first-call time in a
fresh process with an empty cache (compilation) and with the cache filled (loading).

    .venv/bin/python bench/closed_loop.py [--seconds S] [--repeats R] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bam_control.interaction_controller import InteractionController
from bam_control.kernel import ENGINE_ENV, engine
from bam_control.params import ControllerParams
from bam_experiments.closed_loop import run_closed_loop
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    args = ap.parse_args()
    cfg = load_config()
    n = round(args.seconds * 1000)

    def noop(*a: object) -> None:
        return None

    def bare() -> None:
        for k in range(n):
            noop(k, None, k)

    cases = [("bare loop (no-op call)", "-", bare)]
    engines = ["numba", "python"] if engine() == "numba" else ["python"]
    for eng in engines:
        for exp, axis in (("viscous", "pitch"), ("coulomb", "linear")):
            for mode in ("off", "on"):
                sim, ve = _trial_sim(cfg, exp, axis), _trial_ve(cfg, exp, axis)

                def body(sim=sim, ve=ve, mode=mode, eng=eng) -> None:
                    os.environ[ENGINE_ENV] = eng
                    try:
                        run_closed_loop(
                            sim,
                            args.seconds,
                            0,
                            ve=ve,
                            controller=InteractionController(ControllerParams(mode=mode)),
                        )
                    finally:
                        os.environ.pop(ENGINE_ENV, None)

                cases.append((f"closed loop {exp} {axis} {mode}", eng, body))
    first = _first_calls() if "numba" in engines else {}
    print(f"control period 1.0 ms, {n} periods per run, best of {args.repeats}")
    print("engines: numba = the batch kernel, python = BAM_ENGINE=python (the Python loop)")
    print("wall = perf_counter; cpu = process_time (less sensitive to other load on the host)")
    for what, secs in first.items():
        print(f"kernel first call in a fresh process, {what}: {secs:.1f} s")
    head = f"{'case':<34}{'engine':>8}{'us/step':>10}{'x real time':>14}{'cpu us/step':>14}"
    print(f"{head}{'x (cpu)':>10}")
    results = {}
    for name, eng, body in cases:
        body()  # warm-up: the kernel compiled or loaded, the Python loop's imports done
        runs = [_timed(body) for _ in range(args.repeats)]
        best = min(w for w, _ in runs) / n
        cpu = min(c for _, c in runs) / n
        print(
            f"{name:<34}{eng:>8}{best * 1e6:>10.2f}{1e-3 / best:>14.1f}{cpu * 1e6:>14.2f}"
            f"{1e-3 / cpu:>10.1f}"
        )
        results[f"{name} [{eng}]"] = {"wall_us": best * 1e6, "cpu_us": cpu * 1e6}
    if args.json is not None:
        doc = {
            "seconds": args.seconds,
            "repeats": args.repeats,
            "first_call_s": first,
            "cases": results,
        }
        args.json.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


_FIRST = """
import time
t0 = time.perf_counter()
from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_experiments.closed_loop_kernel import run_closed_loop_kernel
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
cfg = load_config()
sim, ve = _trial_sim(cfg, "viscous", "pitch"), _trial_ve(cfg, "viscous", "pitch")
t1 = time.perf_counter()
assert run_closed_loop_kernel(sim, 0.01, 0, ve, InteractionController(ControllerParams()))
print(time.perf_counter() - t1)
"""


def _first_calls() -> dict[str, float]:
    """The kernel's first call (10 periods) in a fresh process: with an empty cache (compiled)
    and then with the cache that run filled (loaded), s (imports not counted)."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "XDG_CACHE_HOME": cache}
        env.pop(ENGINE_ENV, None)
        for what in ("empty cache (compile)", "cached (load)"):
            run = subprocess.run(
                [sys.executable, "-c", _FIRST], env=env, capture_output=True, text=True, check=True
            )
            out[what] = float(run.stdout.split()[-1])
    return out


def _timed(body) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    body()
    return time.perf_counter() - t0, max(time.process_time() - c0, 1e-9)


if __name__ == "__main__":
    main()
