"""``bam identify FILE.csv``: fit the friction model (1) to a linear-axis recording (Table I)."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import unicodedata
from typing import Any

import numpy as np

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
    p.add_argument("file", help="CSV with a header and columns t (s), r (m), force (N, user force "
                                "along the linear axis)")
    p.add_argument("--mass", type=float, default=3.56, help="effective mass m (kg), default 3.56")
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
            raise InputError(f"{path}: missing column(s) {', '.join(missing)} "
                             f"(header: {', '.join(names)})")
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


def run(args: argparse.Namespace) -> int:
    """Fit and print; exit 2 with one line on stderr for a malformed file (paper eq. 1, 6)."""
    try:
        t, r, force = read_csv(args.file)
        from bam_control.identification import identify_friction  # scipy: only when needed

        fit = identify_friction(t, r, force, mass_kg=args.mass)
    except ValueError as exc:
        msg = str(exc).replace("\n", " ")
        print(f"bam identify: error: {msg}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(fit.as_dict()))
        return 0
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
    return 0
