"""``bam wall``: a brake-rendered wall pushed into and pulled away from, with the paper's free
mode, the filtered release rule and no release, on the same operator and seed (see
:mod:`bam_experiments.wall_release`)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from bam_experiments.commands import add_trial_options, error
from bam_experiments.jsonable import json_ready

COLUMNS = (
    ("penetration_m", "penetration (mm)", 1e3, "{:.1f}"),
    ("peak_force_n", "peak push (N)", 1.0, "{:.1f}"),
    ("release_force_n", "release force (N)", 1.0, "{:.1f}"),
    ("release_time_s", "release time (ms)", 1e3, "{:.0f}"),
    ("releases", "releases", 1.0, "{:.0f}"),
    ("stuck_episodes", "stuck", 1.0, "{:.0f}"),
    ("switches_per_s", "switches/s", 1.0, "{:.1f}"),
)


def register(subparsers: Any) -> None:
    """Add ``wall`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "wall",
        help="wall release: paper free mode vs filtered rule vs none (simulated BAM)",
        description="The operator pushes the grip up into a plane wall rendered by the brakes "
        "and pulls away, cycle after cycle. Each release rule runs on the same "
        "operator and seed; the table gives penetration, peak push, release force "
        "and time (from the hand's force reversal until the grip has moved out), "
        "stuck episodes and free-mode switches per second of contact (chatter).",
    )
    p.add_argument(
        "--rules",
        nargs="+",
        choices=("paper", "filtered", "none"),
        default=["paper", "filtered", "none"],
        help="release rules to compare",
    )
    p.add_argument("--r", type=float, default=0.76, help="radius of the arm (m)")
    p.add_argument(
        "--wall-pitch", type=float, default=0.1, help="elevation of the wall plane (rad)"
    )
    p.add_argument(
        "--amplitude",
        type=float,
        default=0.3,
        help="pitch amplitude of the operator's target (rad); 0.115 = light contact",
    )
    p.add_argument("--frequency", type=float, default=0.3, help="target frequency (Hz)")
    p.add_argument("--stiffness", type=float, default=2000.0, help="wall stiffness (N/m)")
    add_trial_options(p, 7.0, 3, "wall.json, wall.md and wall.png")
    p.set_defaults(func=run)


def _cell(value: float, scale: float, fmt: str) -> str:
    return "—" if isinstance(value, float) and math.isnan(value) else fmt.format(value * scale)


def table(metrics: dict[str, dict[str, Any]]) -> str:
    """The comparison as a Markdown table, one row per rule."""
    head = "| rule | " + " | ".join(c[1] for c in COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 1)]
    for rule, m in metrics.items():
        lines.append(
            f"| {rule} | " + " | ".join(_cell(m[k], s, f) for k, _, s, f in COLUMNS) + " |"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from bam_experiments.commands.progress import Progress
    from bam_experiments.wall_release import WallScenario, compare_rules, plot_rules

    try:
        sc = WallScenario(
            r_m=args.r,
            wall_pitch_rad=args.wall_pitch,
            amplitude_rad=args.amplitude,
            frequency_hz=args.frequency,
            duration_s=args.duration,
            stiffness_n_per_m=args.stiffness,
            seed=args.seed,
        )
        if not (
            0.2 <= sc.r_m <= 1.25
            and sc.duration_s >= 1.0
            and sc.stiffness_n_per_m > 0
            and 0.0 < sc.amplitude_rad < 1.0
            and sc.frequency_hz > 0.0
        ):
            raise ValueError(
                "need 0.2 <= --r <= 1.25 m, --duration >= 1 s, --stiffness > 0, "
                "0 < --amplitude < 1 rad, --frequency > 0"
            )
    except ValueError as exc:
        return error(str(exc), "bam wall")
    bar = None if args.json else Progress(f"{len(args.rules)} rules")
    metrics, traces = compare_rules(sc, tuple(args.rules), progress=bar)
    if bar is not None:
        bar.done()
    doc = {"scenario": sc.__dict__, "metrics": metrics}
    text = table(metrics)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "wall.json").write_text(json.dumps(json_ready(doc), indent=1))
        (args.out / "wall.md").write_text(
            f"# Wall release, r = {sc.r_m:g} m, wall at φ = {sc.wall_pitch_rad:g} rad, "
            f"{sc.stiffness_n_per_m:g} N/m, seed {sc.seed}\n\n{text}\n\n![wall](wall.png)\n"
        )
        plot_rules(traces, sc, args.out / "wall.png")
    if args.json:
        print(json.dumps(json_ready(doc)))
        return 0
    print(text)
    print(
        "paper (Sec. 3.2): free mode per joint when u·(Jᵀ A f_u) >= 0; 'none' is the stuck "
        "wall it replaces"
    )
    if args.out is not None:
        print(f"wrote {args.out / 'wall.json'}, {args.out / 'wall.md'} and {args.out / 'wall.png'}")
    return 0
