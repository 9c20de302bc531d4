"""``bam identify FILE.csv|BAG``: fit the friction model (1) to a linear-axis recording (Table I).

A CSV file (columns t, r, force) or a session bag (folder, .mcap or .db3: t from the joint-state
stamps, encoder r, tared F/T x); with ``--out DIR`` a Fig. 2-style plot is written for a bag.

A bag must hold a friction trial (Sec. 2.2: brakes and motor commanded off, no VE force, the
controller never in mode on, a range of speeds:
:func:`bam_experiments.friction_trial.friction_trial_check`); anything else is refused with the
reasons (exit 2), or fitted anyway with ``--force`` under a warning that names them. What the bag
cannot show (no ``/bam/command``, no controller state) is said as a warning. A CSV is the
user's word that it is one.

``--write [PATH]`` puts the estimates (F̂c, B̂, α, σ², to 4 significant digits like Table I) into
the device description (default ``config/device.yaml`` of the config folder,
:mod:`bam_msgs_py.device`), changing those four values and nothing else of the file (its
comments and layout stay: :func:`bam_msgs_py.config_edit.set_values`); the controller's defaults
read them from there. The driver's passivity guard keeps its own copy (``config/guard.yaml``),
which is never written here."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import unicodedata
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.commands import error, out_dir

REQUIRED_COLUMNS = ("t", "r", "force")


class InputError(ValueError):
    """A malformed input file; the message is one line."""


def register(subparsers: Any) -> None:
    """Add ``identify`` to the ``bam`` subparsers."""
    p = subparsers.add_parser(
        "identify",
        help="fit the friction model (1) to a CSV of t (s), r (m), force (N)",
        description="Non-linear least squares fit of (1) to linear-axis samples after subtracting "
        "m·r̈ (paper Sec. 2.2); prints a Table I-style table with the Kc bound (6).",
    )
    p.add_argument(
        "file",
        help="CSV with a header and columns t (s), r (m), force (N, user force "
        "along the linear axis), or a session bag (folder/.mcap/.db3)",
    )
    p.add_argument(
        "--mass",
        type=float,
        default=None,
        help="effective mass m (kg); default the device description's linear_mass_kg "
        "(config/device.yaml; a bag: its controller mass_kg)",
    )
    p.add_argument(
        "--write",
        nargs="?",
        const="",
        default=None,
        metavar="PATH",
        help="write the identified F̂c, B̂, α, σ² into the device description PATH (default: "
        "config/device.yaml of the config folder), keeping its comments",
    )
    p.add_argument(
        "--out", type=out_dir, default=None, help="bag only: folder for fig2_friction.png"
    )
    p.add_argument(
        "--settle",
        type=float,
        default=0.0,
        help="bag only: seconds dropped at the start (default 0)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="bag only: fit a bag that is not a friction trial anyway (warned, with the reasons)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def read_csv(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns t, r, force of ``path`` as float arrays; InputError with a one-line reason."""
    try:
        fh = open(path, encoding="utf-8", newline="")  # noqa: SIM115 - closed by `with fh` below
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise InputError(f"{path}: empty file") from None
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not a CSV file ({exc})") from None
        names = [h.strip() for h in header]
        missing = [c for c in REQUIRED_COLUMNS if c not in names]
        if missing:
            raise InputError(
                f"{path}: missing column(s) {', '.join(missing)} (header: {', '.join(names)})"
            )
        idx = [names.index(c) for c in REQUIRED_COLUMNS]
        rows: list[tuple[float, float, float]] = []
        try:
            for line_no, row in enumerate(reader, start=2):
                if not row or all(not cell.strip() for cell in row):
                    continue
                try:
                    vals = tuple(float(row[i]) for i in idx)
                except (ValueError, IndexError):
                    raise InputError(f"{path}:{line_no}: non-numeric or missing value") from None
                if not all(math.isfinite(v) for v in vals):
                    raise InputError(f"{path}:{line_no}: non-finite value")
                rows.append(vals)  # type: ignore[arg-type]
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not a CSV file ({exc})") from None
    if not rows:
        raise InputError(f"{path}: no data rows")
    data = np.asarray(rows, dtype=float)
    return data[:, 0], data[:, 1], data[:, 2]


def is_bag(path: str) -> bool:
    """A bag folder or a bag's storage file (a missing path unless it ends in .csv); anything
    else is read as CSV."""
    p = Path(path)
    return p.is_dir() or p.suffix in (".mcap", ".db3") or (not p.exists() and p.suffix != ".csv")


def run(args: argparse.Namespace) -> int:
    """Fit and print; exit 2 with one line on stderr for a malformed file (paper eq. 1, 6)."""
    if is_bag(args.file):
        return run_bag(args)
    try:
        t, r, force = read_csv(args.file)
        from bam_control.identification import identify_friction  # scipy: only when needed

        fit = identify_friction(t, r, force, mass_kg=args.mass)
    except ValueError as exc:
        return error(str(exc), "bam identify")
    if args.json:
        print(json.dumps(fit.as_dict()))
    else:
        print_table(fit)
    return write_if_asked(args, fit)


def run_bag(args: argparse.Namespace) -> int:
    """Identification from the linear axis of a session bag."""
    from bam_experiments.commands.progress import Progress
    from bam_experiments.friction_trial import identify_bag
    from bam_experiments.session_figures import friction_figure
    from bam_session.session_bag import BagError

    bar = Progress(f"reading {Path(args.file).name}")
    try:
        metrics, extra = identify_bag(args.file, args.mass, args.settle, progress=bar)
    except (BagError, ValueError, OSError) as exc:
        bar.done()
        return error(str(exc), "bam identify")
    bar.done()
    trial = metrics["friction_trial"]
    if trial["problems"]:
        why = "; ".join(trial["problems"])
        if not args.force:
            return error(
                f"{args.file} is not a friction trial (Sec. 2.2: brakes and control off, no "
                f"VE, a range of speeds): {why}; --force fits it anyway",
                "bam identify",
            )
        print(
            f"bam identify: WARNING: not a friction trial, fitted anyway (--force): {why}. "
            "The estimates are not Table I's.",
            file=sys.stderr,
        )
    for note in trial["unverified"]:
        print(f"bam identify: warning: {note}", file=sys.stderr)
    if args.out:
        try:
            metrics["figure"] = str(friction_figure(metrics, extra, Path(args.out)))
        except OSError as exc:
            return error(str(exc), "bam identify")
    if args.json:
        print(json.dumps(metrics))
        return write_if_asked(args, extra["fit"])
    print(
        f"bag {args.file}: linear axis, {metrics['n_samples']} samples, m = "
        f"{metrics['mass_kg']} kg, φ = {math.degrees(metrics['phi_rad']):.1f}°"
    )
    print_table(extra["fit"])
    if args.out:
        print(f"wrote {metrics['figure']}")
    return write_if_asked(args, extra["fit"])


def table1_values(fit: Any) -> dict[str, float]:
    """The device description's Table I keys for a FrictionFit, to 4 significant digits (the
    paper's precision, Table I)."""
    return {
        key: float(f"{value:.4g}")
        for key, value in (
            ("fc_hat_n", fit.fc),
            ("b_hat_nspm", fit.b),
            ("alpha_spm", fit.alpha),
            ("sigma2_n2", fit.sigma2),
        )
    }


def write_device(path: str | Path, fit: Any) -> dict[str, float]:
    """Write ``fit``'s Table I estimates into the device description ``path`` in place (its
    comments and layout kept) and check that the file still loads; the values written. Raises
    SettingsError (a ValueError) when the file lacks a key or the values are refused (the file
    is then left as it was)."""
    from bam_msgs_py.config_edit import set_values
    from bam_msgs_py.device import load_device

    values = table1_values(fit)
    before = Path(path).read_text(encoding="utf-8")
    set_values(path, values)
    try:
        load_device(path)
    except ValueError:
        Path(path).write_text(before, encoding="utf-8")
        raise
    return values


def write_if_asked(args: argparse.Namespace, fit: Any) -> int:
    """``--write [PATH]``: the estimates into the device description (module docstring)."""
    if args.write is None:
        return 0
    from bam_control.passivity import kc_bound
    from bam_msgs_py.config import config_file
    from bam_msgs_py.device import DEVICE_FILE

    try:
        path = Path(args.write) if args.write else config_file(DEVICE_FILE)
        values = write_device(path, fit)
    except (OSError, ValueError) as exc:
        return error(f"cannot write the device description: {exc}", "bam identify")
    bound = kc_bound(values["fc_hat_n"], values["sigma2_n2"])
    print(
        f"wrote {', '.join(f'{k} = {v:g}' for k, v in values.items())} to {path}; their "
        f"passivity bound (6) is Kc <= {bound:.3f} (the controller's kc must not exceed it); "
        "config/guard.yaml, the passivity guard's own copy, is unchanged",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0


def print_table(fit: Any) -> None:
    """Table I-style output of a FrictionFit."""
    rows = [
        ("F̂c", f"{fit.fc:.2f} N", f"{fit.fc_sd:.2f} N"),
        ("B̂", f"{fit.b:.2f} Ns/m", f"{fit.b_sd:.2f} Ns/m"),
        ("α", f"{fit.alpha:.2f} s/m", f"{fit.alpha_sd:.2f} s/m"),
    ]
    print("MODEL PARAMETER ESTIMATES (eq. 1)")
    print(f"{'Parameter':<10}{'Magnitude':>16}{'Std. deviation':>18}")
    for name, mag, sd in rows:
        pad = 10 + sum(1 for ch in name if unicodedata.combining(ch))  # F̂: 2 code points, 1 column
        print(f"{name:<{pad}}{mag:>16}{sd:>18}")
    print(f"Variance of the residuals σ² = {fit.sigma2:.2f} N²   ({fit.n_samples} samples)")
    print(f"Kc bound (6) 1 - 2σ/F̂c      = {fit.kc_bound:.3f}")
    print(f"cancelled proportion        = {fit.cancelled_ratio:.2f}")
