"""Benchmark: the 3-DOF closed loop (DriverCore + plant + operator + VE + controller) at 1 kHz.

Prints µs per control period and the real-time factor (1 ms / time per period) for a bare loop
(same iteration count, a no-op call) and the closed loop with the viscous and Coulomb fields,
measured in the same run. Goal: >= 25x real time per core. Runs the engine that is there (the
mypyc-compiled one while tools/mypyc_build.py has built it, and says which); bench/compiled_loop.py
runs both.

    .venv/bin/python bench/closed_loop.py [--seconds S] [--repeats R] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import bam_sim.plant
from bam_control.interaction_controller import InteractionController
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

    cases = [("bare loop (no-op call)", bare)]
    for exp, axis in (("viscous", "pitch"), ("coulomb", "linear")):
        for mode in ("off", "on"):
            sim, ve = _trial_sim(cfg, exp, axis), _trial_ve(cfg, exp, axis)

            def body(sim=sim, ve=ve, mode=mode) -> None:
                run_closed_loop(
                    sim,
                    args.seconds,
                    0,
                    ve=ve,
                    controller=InteractionController(ControllerParams(mode=mode)),
                )

            cases.append((f"closed loop {exp} {axis} {mode}", body))
    compiled = not str(bam_sim.plant.__file__).endswith(".py")
    print(f"control period 1.0 ms, {n} periods per run, best of {args.repeats}")
    print(f"engine: {'compiled (mypyc, tools/mypyc_build.py)' if compiled else 'interpreted'}")
    print("wall = perf_counter; cpu = process_time (less sensitive to other load on the host)")
    print(f"{'case':<34}{'us/step':>10}{'x real time':>14}{'cpu us/step':>14}{'x (cpu)':>10}")
    results = {}
    for name, body in cases:
        runs = [_timed(body) for _ in range(args.repeats)]
        best = min(w for w, _ in runs) / n
        cpu = min(c for _, c in runs) / n
        print(
            f"{name:<34}{best * 1e6:>10.2f}{1e-3 / best:>14.1f}{cpu * 1e6:>14.2f}"
            f"{1e-3 / cpu:>10.1f}"
        )
        results[name] = {"wall_us": best * 1e6, "cpu_us": cpu * 1e6}
    if args.json is not None:
        doc = {
            "seconds": args.seconds,
            "repeats": args.repeats,
            "compiled": compiled,
            "cases": results,
        }
        args.json.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


def _timed(body) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    body()
    return time.perf_counter() - t0, max(time.process_time() - c0, 1e-9)


if __name__ == "__main__":
    main()
