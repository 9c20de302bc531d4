"""``bam brake-lut``: measure the driver's brake table on the simulated B15, as a lab would.

A slowly rising current sweep after conditioning cycles on the brake of ``config/sim.yaml``
(:func:`bam_sim.brake_dynamometer.measure_lut`); prints the table and how it renders (rising,
falling, small minor loops); ``--write`` puts it into ``config/driver.yaml`` ``brake_lut`` (the
one table every driver backend uses). On the real device the same procedure runs on a dynamometer:
docs/REAL_DEVICE.md, "Brake table".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from bam_experiments.commands import error


def register(subparsers: Any) -> None:
    """Add ``brake-lut`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "brake-lut",
        help="measure the driver's torque -> current brake table on the simulated brake",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--points", type=int, default=21, help="table points (default 21)")
    p.add_argument("--sweep-s", type=float, default=60.0, help="rising sweep duration (s)")
    p.add_argument("--seed", type=int, default=0, help="torque-sensor noise seed")
    p.add_argument("--sim-config", default=None, help="sim.yaml to take the brake from")
    p.add_argument(
        "--write",
        nargs="?",
        const="",
        default=None,
        metavar="DRIVER_YAML",
        help="write the table into this driver params file (default config/driver.yaml)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bam_msgs_py.config import config_file
    from bam_msgs_py.config_edit import set_values
    from bam_sim.brake_dynamometer import lut_errors, measure_lut
    from bam_sim.params import load_sim_params

    try:
        brake = load_sim_params(args.sim_config).plant.brake
        m = measure_lut(brake, points=args.points, sweep_s=args.sweep_s, seed=args.seed)
    except (ValueError, OSError) as exc:
        return error(str(exc), "bam brake-lut")
    torque = [round(t, 4) for t in m.table.torque_nm]
    current = [round(c, 4) for c in m.table.current_a]
    from bam_driver.brake_lut import BrakeLutParams

    table = BrakeLutParams(tuple(torque), tuple(current))
    checks = lut_errors(brake, table)
    out = {"torque_nm": torque, "current_a": current, "renders": checks}
    if args.write is not None:
        path = Path(args.write) if args.write else config_file("driver.yaml")
        try:
            set_values(
                path,
                {
                    "bam_driver.ros__parameters.brake_lut.torque_nm": torque,
                    "bam_driver.ros__parameters.brake_lut.current_a": current,
                },
            )
        except (ValueError, OSError) as exc:
            return error(str(exc), "bam brake-lut")
        out["written"] = str(path)
    if args.json:
        print(json.dumps(out))
        return 0
    print("torque (N·m) -> current (A):")
    for t, c in zip(torque, current, strict=True):
        print(f"  {t:8.4f}  {c:7.4f}")
    print(
        f"rendered/commanded, 10-90 % of the range: rising {checks['rising_mean']:.3f}, "
        f"falling {checks['falling_mean']:.3f}; small minor loop (10 %): "
        f"{checks['minor_loop_10pct']:.3f}"
    )
    if "written" in out:
        print(f"wrote brake_lut into {out['written']}")
    return 0
