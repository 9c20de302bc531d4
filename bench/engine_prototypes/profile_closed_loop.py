"""Where a closed-loop period's CPU goes: cProfile of ``run_closed_loop`` (viscous pitch and
Coulomb linear, controller on with the default stages), own time grouped by component.

    tools/loopback-only .venv/bin/python bench/engine_prototypes/profile_closed_loop.py [--seconds S]

cProfile inflates every Python call by a similar amount, so the shares (not the µs) are what
this reports; the engines' benchmark (compare_engines.py) measures the real costs.
"""

# ruff: noqa: E501  (prototype: long table lines; lambdas called in their loop turn)

from __future__ import annotations

import argparse
import cProfile
import pstats

from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_experiments.closed_loop import run_closed_loop
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config

GROUPS = (  # first match on the file path wins
    (
        "plant substeps (bam_sim.plant._substeps, joint_friction, noise)",
        ("joint_friction", "noise.py"),
    ),
    (
        "plant step (checks, brake hysteresis/curve, sensors)",
        ("bam_sim/plant", "brake.py", "sensors.py"),
    ),
    ("operator (bam_sim.operator, backend)", ("operator.py", "backend.py")),
    ("driver core (estimator, guard, gate)", ("bam_driver/",)),
    ("controller (interaction_controller + stages)", ("bam_control/",)),
    ("VE (bam_virtual_env)", ("bam_virtual_env",)),
    ("closed loop itself + recording", ("closed_loop.py",)),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    cfg = load_config()
    for exp, axis in (("viscous", "pitch"), ("coulomb", "linear")):
        sim, ve = _trial_sim(cfg, exp, axis), _trial_ve(cfg, exp, axis)
        prof = cProfile.Profile()
        prof.enable()
        run_closed_loop(
            sim,
            args.seconds,
            0,
            ve=ve,
            controller=InteractionController(ControllerParams(mode="on")),
        )
        prof.disable()
        stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
        shares: dict[str, float] = {}
        total = 0.0
        for (path, _line, func), (_cc, _nc, tt, _ct, _callers) in stats.items():
            total += tt
            name = "other (numpy, builtins)"
            for label, keys in GROUPS:
                if (
                    label.startswith("plant substeps")
                    and path.endswith("bam_sim/plant.py")
                    and func == "_substeps"
                ):
                    name = label
                    break
                if any(k in path for k in keys):
                    name = label
                    break
            shares[name] = shares.get(name, 0.0) + tt
        print(f"{exp} {axis} on: {total:.2f} s profiled")
        for name, tt in sorted(shares.items(), key=lambda kv: -kv[1]):
            print(f"  {100 * tt / total:5.1f} %  {name}")


if __name__ == "__main__":
    main()
