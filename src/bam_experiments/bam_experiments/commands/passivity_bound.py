"""``bam passivity-bound``: the bound (6) on Kc and the cancelled friction proportion (Sec. 2.3)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from bam_control.paper_tables import TABLE1
from bam_control.passivity import cancelled_ratio, kc_bound
from bam_experiments.commands import error


def register(subparsers: Any) -> None:
    """Add ``passivity-bound`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "passivity-bound",
        help="Kc bound (6) and cancelled friction proportion from F̂c and σ²",
        description="Eq. (6): Kc <= 1 - 2σ/F̂c, and the proportion (F̂c - 2σ)/(F̂c + 2σ) of "
        f"friction cancelled (paper Sec. 2.3). Table I: --fc {TABLE1['fc']:g} "
        f"--sigma2 {TABLE1['sigma2']:g}.",
    )
    p.add_argument("--fc", type=float, required=True, help="Coulomb friction estimate F̂c (N)")
    p.add_argument("--sigma2", type=float, required=True, help="residual variance σ² (N²)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the bound and the proportion; exit 2 on invalid input (paper eq. 6)."""
    try:
        bound = kc_bound(args.fc, args.sigma2)
        ratio = cancelled_ratio(args.fc, args.sigma2)
    except ValueError as exc:
        return error(str(exc), "bam passivity-bound")
    if args.json:
        print(
            json.dumps(
                {"fc": args.fc, "sigma2": args.sigma2, "kc_bound": bound, "cancelled_ratio": ratio}
            )
        )
    else:
        print(f"F̂c = {args.fc} N, σ² = {args.sigma2} N²")
        print(f"Kc bound (6), 1 - 2σ/F̂c:                 {bound:.4f}")
        print(f"cancelled proportion, (F̂c - 2σ)/(F̂c + 2σ): {ratio:.4f}")
    return 0
