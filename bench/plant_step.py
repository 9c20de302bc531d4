"""Benchmark: µs per SimulatedBAM.step at the 1 kHz control rate, and the real-time factor.

Prints, measured in the same run: a bare loop (the same loop body calling a no-op with the same
arguments), the plant step with its default substeps, with 4 substeps, and plant + operator
(the batch-experiment inner loop without a controller). Real-time factor = 1 ms / time per step.

    .venv/bin/python bench/plant_step.py [--steps N] [--repeats R]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Callable

from bam_sim.operator import Operator, TargetTrajectory
from bam_sim.params import OperatorParams, PlantParams, TrajectoryParams
from bam_sim.plant import SimulatedBAM

DT = 0.001  # s, control period


def best_us(body: Callable[[int], None], steps: int, repeats: int) -> float:
    """Best-of-``repeats`` mean time per iteration (µs) of ``body`` over ``steps`` iterations."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        body(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    cmd = [0.05, 0.05, 0.02, 0.03]
    f_hand = [5.0, -3.0, 2.0]

    def noop(dt: float, c: list[float], f: list[float]) -> None:
        return None

    def bare(n: int) -> None:
        for _ in range(n):
            noop(DT, cmd, f_hand)

    def plant_loop(params: PlantParams) -> Callable[[int], None]:
        plant = SimulatedBAM(params, seed=0, qd0=[0.3, 0.2, 0.3])

        def body(n: int) -> None:
            step = plant.step
            for _ in range(n):
                step(DT, cmd, f_hand)

        return body

    params2 = PlantParams()
    params4 = dataclasses.replace(params2, max_substep_s=0.00025)
    plant = SimulatedBAM(params2, seed=0)
    op = Operator(OperatorParams(), TargetTrajectory(TrajectoryParams()), seed=0)

    def with_operator(n: int) -> None:
        for _ in range(n):
            f = op.force(plant.t, plant.grip_position(), plant.grip_velocity())
            plant.step(DT, cmd, f)

    rows = [
        ("bare loop (no-op call)", 0, best_us(bare, args.steps, args.repeats)),
        (
            "plant.step, default",
            math.ceil(DT / params2.max_substep_s - 1e-9),
            best_us(plant_loop(params2), args.steps, args.repeats),
        ),
        ("plant.step, 4 substeps", 4, best_us(plant_loop(params4), args.steps, args.repeats)),
        (
            "operator.force + plant.step",
            math.ceil(DT / params2.max_substep_s - 1e-9),
            best_us(with_operator, args.steps, args.repeats),
        ),
    ]
    print(f"control period {DT * 1e3:.1f} ms, {args.steps} steps, best of {args.repeats}")
    print(f"{'case':32s} {'substeps':>8s} {'us/step':>9s} {'x real time':>12s}")
    for name, sub, us in rows:
        rtf = DT * 1e6 / us
        print(f"{name:32s} {sub:8d} {us:9.2f} {rtf:12.0f}")


if __name__ == "__main__":
    main()
