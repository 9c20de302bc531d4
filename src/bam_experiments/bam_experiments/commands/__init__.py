"""Subcommands of the ``bam`` CLI: each module exposes ``register(subparsers)``, which adds one
subcommand whose handler (``set_defaults(func=...)``) returns the process exit code. A package
contributes its modules under the entry-point group ``bam.commands`` in its setup.py
(:mod:`bam_experiments.cli`).

Bad input is one line on stderr and exit code 2, never a traceback (:func:`error`, and
:class:`OneLineParser` for what argparse refuses). The options several commands share are
checked here, once, by their argparse types, before any work starts:

- :class:`Duration` (``--duration``): a finite number of seconds > 0 (or the command's
  minimum), at most what this machine's memory can hold for the run (:data:`BATCH_TRIAL`: a
  batch trial's trace; ``bam demo``: the bag's analysis), the bound stated in the message;
- :func:`workers` (``--workers``): a whole number ≥ 1;
- :func:`out_dir` (``--out DIR``): a folder that can be created and written (checked by
  making it and a file in it, and removing what was made).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from bam_driver.driver_params import DriverParams

TRACE_BYTES_PER_PERIOD = 1600.0
"""Memory a batch trial (:func:`bam_experiments.closed_loop.run_closed_loop` and its metrics)
holds per control period: the trace's columns as lists of floats while it runs, then as arrays,
and the metrics' copies. Measured: the peak RSS of ``bam experiment viscous --json`` grows by
1.58 MB per simulated second (134 MB at 10 s, 434 MB at 200 s; 1000 periods per second)."""

BAG_ANALYSIS_BYTES_PER_PERIOD = 1500.0
"""Memory the analysis of a session bag (:func:`bam_experiments.bag_analysis.analyze_bag`)
holds per driver period of recording: the decoded streams (joint states, wrenches, VE wrench,
command at 1 kHz, actuator state at 100 Hz) and the metrics' arrays. Measured: the peak RSS of
``bam analyze`` grows by 1.49 MB per second of bag (187 MB for 40 s, 366 MB for 160 s)."""


def error(msg: str, prog: str) -> int:
    """Report bad input as one line on stderr (``PROG: error: MSG``); the exit code 2."""
    print(f"{prog}: error: {' '.join(str(msg).split())}", file=sys.stderr)
    return 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (``PROG: error: MSG``, exit 2) instead of
    the usage text and the error; its subparsers are of the same class (argparse's default)."""

    def error(self, message: str) -> NoReturn:
        error(f"{message} (see {self.prog} --help)", self.prog)
        sys.exit(2)


def memory_bytes() -> int:
    """This machine's physical memory (bytes)."""
    return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))


def periods_per_s() -> float:
    """Control periods per second of device time (DriverParams ``rate_hz``, config/driver.yaml)."""
    return float(DriverParams().rate_hz)


@dataclass(frozen=True)
class Duration:
    """The argparse type of a ``--duration`` in seconds: finite, > 0 and at least
    ``minimum_s``, and at most :meth:`bound_s`, what this machine's memory can hold of a run
    that keeps ``bytes_per_period`` per control period for each of ``copies`` times the
    duration (``holds`` says what, for the message)."""

    bytes_per_period: float
    holds: str
    copies: int = 1
    minimum_s: float = 0.0
    minimum_why: str = ""

    def bytes_per_s(self) -> float:
        """Memory the run holds per second of duration (bytes)."""
        return self.bytes_per_period * periods_per_s() * self.copies

    def bound_s(self, parallel: int = 1) -> float:
        """The longest duration this machine can hold (s), ``parallel`` runs at once."""
        return memory_bytes() / (self.bytes_per_s() * max(1, parallel))

    def check(self, value: float, parallel: int = 1) -> float:
        """``value`` if it is a valid duration for ``parallel`` runs at once; else
        argparse.ArgumentTypeError with the reason (and the bound) in one line."""
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{value} is not a finite number of seconds")
        if value <= 0.0 or value < self.minimum_s:
            least = (
                f"at least {self.minimum_s:g} s ({self.minimum_why})"
                if self.minimum_s > 0.0
                else "more than 0 s"
            )
            raise argparse.ArgumentTypeError(f"{value:g} s: must be {least}")
        bound = self.bound_s(parallel)
        if value > bound:
            each = "" if parallel <= 1 else f" in each of {parallel} workers"
            raise argparse.ArgumentTypeError(
                f"{value:g} s is more than this machine can hold: at most {math.floor(bound)} s "
                f"({self.holds} holds about {self.bytes_per_s() / 1e6:.1f} MB per second{each}, "
                f"and this machine has {memory_bytes() / 2**30:.1f} GiB of memory)"
            )
        return value

    def __call__(self, raw: str) -> float:
        try:
            value = float(raw)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number of seconds, got {raw!r}") from None
        return self.check(value)


BATCH_TRIAL = Duration(TRACE_BYTES_PER_PERIOD, "a batch trial")
"""``--duration`` of the batch commands (one simulated trial at a time)."""


def whole_number(one: str, many: str) -> Callable[[str], int]:
    """An argparse type: a whole number ≥ 1 of things called ``one`` / ``many``."""

    def parse(raw: str) -> int:
        try:
            value = int(raw)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a whole number of {many}, got {raw!r}"
            ) from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{value}: at least 1 {one} is needed")
        return value

    return parse


workers = whole_number("worker process", "worker processes")
"""The argparse type of ``--workers``."""


def add_workers_argument(parser: Any) -> None:
    """``--workers``: the worker processes of a batch command (:func:`workers`; default: the
    machine's cores)."""
    parser.add_argument(
        "--workers",
        type=workers,
        default=os.cpu_count() or 1,
        help="worker processes (default: cores)",
    )


def writable_dir(path: str | os.PathLike[str]) -> Path:
    """``path`` if it is a folder, or can be made one, in which this process can write a file;
    else argparse.ArgumentTypeError naming why. Leaves nothing behind: the folders it had to
    make and its test file are removed again (the command makes them for real)."""
    p = Path(path).expanduser()
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{p} exists and is not a folder")
    made: list[Path] = []
    try:
        for folder in reversed([q for q in (p, *p.parents) if not q.exists()]):
            folder.mkdir()
            made.append(folder)
        fd, probe = tempfile.mkstemp(dir=p, prefix=".bam-write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        where = "" if exc.filename in (None, str(p)) else f"{exc.filename}: "
        raise argparse.ArgumentTypeError(
            f"cannot write to {p}: {where}{exc.strerror or exc}"
        ) from None
    finally:
        for folder in reversed(made):
            with contextlib.suppress(OSError):
                folder.rmdir()
    return p


def out_dir(raw: str) -> Path:
    """The argparse type of ``--out DIR`` (:func:`writable_dir`)."""
    return writable_dir(raw)


def checked_out_dir(path: str | os.PathLike[str], prog: str) -> Path | int:
    """:func:`writable_dir` for a folder that is not an option value (a computed default):
    the folder, or the exit code 2 after the one-line error."""
    try:
        return writable_dir(path)
    except argparse.ArgumentTypeError as exc:
        return error(f"--out: {exc}", prog)


def add_trial_options(parser: Any, duration_s: float, seed: int, outputs: str) -> None:
    """The options of a simulated-trial command: ``--duration`` (s, :data:`BATCH_TRIAL`),
    ``--seed``, ``--json`` and ``--out DIR`` (:func:`out_dir`, the folder for ``outputs``)."""
    parser.add_argument("--duration", type=BATCH_TRIAL, default=duration_s, help="trial length (s)")
    parser.add_argument("--seed", type=int, default=seed, help="simulation seed")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", type=out_dir, default=None, help=f"directory for {outputs}")


def namespace_arg(text: str) -> str:
    """argparse type of ``--namespace``: the absolute ROS namespace (``left`` → ``/left``), or
    the one-line reason ROS would refuse it."""
    from bam_msgs_py.names import ContractError, namespace_of

    try:
        return namespace_of(text)
    except ContractError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_namespace_argument(parser: argparse.ArgumentParser) -> None:
    """``--namespace``: the graph a command runs (``bam demo``, ``bam study``) under a ROS
    namespace, beside another graph in the same domain (default: the root)."""
    parser.add_argument(
        "--namespace",
        type=namespace_arg,
        default="/",
        help="run the graph under this ROS namespace (e.g. left: /left/bam/...), beside another "
        "graph in the same domain (default: the root)",
    )
