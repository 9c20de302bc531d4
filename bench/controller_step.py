"""Microbenchmark: µs per InteractionController.step (goal ≤ 20 µs at the 1 kHz loop).

Prints the median over several batches of the controller step (``step``, numpy arrays out, and
``step_lists``, the path the controller node and the batch loop call), a bare Python loop over
the same inputs measured in the same run (the machine's speed), and their ratio; in wall time
(perf_counter) and in the thread's CPU time (thread_time: less sensitive to other load on the
host). Inputs are numpy arrays, as the node passes them, and vary so that the controlled,
saturated and free branches all run. ``--paper``: the paper's controller
(``ControllerParams.paper()``, no stage) instead of the defaults.

    .venv/bin/python bench/controller_step.py [--batches 7] [--steps 20000] [--paper]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams

GOAL_US = 20.0


def make_inputs(n: int, seed: int = 0) -> list[tuple]:
    """n (dt, q, qd, f_u, f_ve) tuples of numpy arrays: the hand mostly pushes against the VE."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        q = np.array([rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(0.3, 1.0)])
        qd = rng.normal(0.0, 0.3, 3)
        f_ve = rng.normal(0.0, 20.0, 3)
        f_u = rng.normal(0.0, 5.0, 3) - rng.uniform(0.5, 1.2) * f_ve  # ~ A f_u ≈ −f_ve (not exact)
        out.append((0.001, q, qd, f_u, None if k % 10 == 9 else f_ve))
    return out


def bench(
    batches: int, steps: int, lists: bool = False, params: ControllerParams | None = None
) -> dict[str, float]:
    """Median µs per step of the controller and of a bare loop over the same inputs
    (``lists``: :meth:`InteractionController.step_lists`, the node's and batch loop's path);
    ``cpu_us``: the median in the thread's CPU time."""
    inputs = make_inputs(steps)
    ctrl = InteractionController(params if params is not None else ControllerParams())
    step = ctrl.step_lists if lists else ctrl.step
    for args in inputs[:1000]:  # warm up
        step(*args)
    ctl, cpu, bare = [], [], []
    for _ in range(batches):
        t0, c0 = time.perf_counter(), time.thread_time()
        for args in inputs:
            step(*args)
        ctl.append((time.perf_counter() - t0) / steps * 1e6)
        cpu.append((time.thread_time() - c0) / steps * 1e6)
        t0 = time.perf_counter()
        for _args in inputs:
            pass
        bare.append((time.perf_counter() - t0) / steps * 1e6)
    step_us = statistics.median(ctl)
    loop_us = statistics.median(bare)
    return {
        "step_us": step_us,
        "step_min_us": min(ctl),
        "cpu_us": statistics.median(cpu),
        "cpu_min_us": min(cpu),
        "loop_us": loop_us,
        "ratio": step_us / loop_us,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=7)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--paper", action="store_true", help="ControllerParams.paper()")
    args = parser.parse_args(argv)
    params = ControllerParams.paper() if args.paper else ControllerParams()
    r = bench(args.batches, args.steps, params=params)
    fast = bench(args.batches, args.steps, lists=True, params=params)
    print(
        f"controller step: {r['step_us']:.2f} µs median of {args.batches} batches × "
        f"{args.steps} steps (min {r['step_min_us']:.2f} µs; goal ≤ {GOAL_US:.0f} µs); CPU "
        f"{r['cpu_us']:.2f} µs (min {r['cpu_min_us']:.2f})"
    )
    print(
        f"controller step_lists (the node's path): {fast['step_us']:.2f} µs median "
        f"(min {fast['step_min_us']:.2f} µs); CPU {fast['cpu_us']:.2f} µs "
        f"(min {fast['cpu_min_us']:.2f})"
    )
    print(f"bare Python loop: {r['loop_us'] * 1000:.1f} ns per iteration (same run)")
    print(f"ratio step / bare loop: {r['ratio']:.0f}; step_lists / bare loop: {fast['ratio']:.0f}")
    print("OK" if max(r["step_us"], fast["step_us"]) <= GOAL_US else "SLOWER THAN GOAL")
    return 0


if __name__ == "__main__":
    sys.exit(main())
