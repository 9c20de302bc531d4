"""Where the batch commands' trials run (``bam sweep``, ``bam calibrate``: ``--executor``).

An executor spec names a :class:`concurrent.futures.Executor` and :func:`open_executor` opens it
for one run and closes whatever it started:

- ``processes`` (the default): worker processes on this machine
  (:class:`~concurrent.futures.ProcessPoolExecutor` of ``--workers`` processes);
- ``dask-local``: a Dask distributed ``LocalCluster`` of ``--workers`` single-threaded worker
  processes for this run only, scheduler and workers bound to 127.0.0.1 (tcp, no dashboard);
- ``dask://HOST:PORT``: the workers of a running Dask scheduler (``dask scheduler`` and its
  ``dask worker`` processes, on a cluster); ``--workers`` is the cluster's, not this option's.

Every trial is a pure function of what it is sent (the loaded config, the trial, the seed), and
the commands keep results by index, so an executor changes where the trials run and how long
they take, never a number. Dask is optional (the lab PC needs it only to use a cluster): it is
imported here only when a Dask executor is asked for, and a missing one is a
:class:`ValueError` naming the pip package.
"""

from __future__ import annotations

import argparse
import contextlib
import re
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

__all__ = ["DASK_PACKAGE", "PROCESSES", "add_executor_argument", "executor_spec", "open_executor"]

PROCESSES = "processes"
DASK_LOCAL = "dask-local"
DASK_PACKAGE = "dask[distributed]"
"""The pip requirement a Dask executor needs (requirements.txt pins its version)."""

_DASK_ADDRESS = re.compile(r"^dask://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>\d+)$")


def executor_spec(raw: str) -> str:
    """The argparse type of ``--executor``: ``processes``, ``dask-local`` or
    ``dask://HOST:PORT`` (port 1-65535); else argparse.ArgumentTypeError saying which."""
    if raw in (PROCESSES, DASK_LOCAL):
        return raw
    m = _DASK_ADDRESS.match(raw)
    if m is not None and 0 < int(m["port"]) < 65536:
        return raw
    raise argparse.ArgumentTypeError(
        f"{raw!r}: expected {PROCESSES}, {DASK_LOCAL} or dask://HOST:PORT (a running Dask "
        "scheduler's address, e.g. dask://scheduler:8786)"
    )


def add_executor_argument(parser: Any) -> None:
    """``--executor`` (:func:`executor_spec`) on a batch command's parser."""
    parser.add_argument(
        "--executor",
        type=executor_spec,
        default=PROCESSES,
        help=f"where the trials run: {PROCESSES} (default: --workers local processes), "
        f"{DASK_LOCAL} (a Dask cluster of --workers processes on 127.0.0.1 for this run) or "
        "dask://HOST:PORT (a running Dask scheduler; needs pip install 'dask[distributed]')",
    )


def _distributed() -> Any:
    """The ``distributed`` module, or ValueError naming the package to install."""
    try:
        import distributed
    except ImportError as exc:
        raise ValueError(
            f"a Dask executor needs Dask distributed, which is not installed ({exc}); "
            f"pip install '{DASK_PACKAGE}' (the version requirements.txt pins)"
        ) from None
    return distributed


@contextlib.contextmanager
def open_executor(spec: str = PROCESSES, workers: int = 2) -> Iterator[Executor]:
    """The executor ``spec`` names (module docstring), closed on exit with what it started
    (the client, and for ``dask-local`` its cluster). ``workers``: processes of
    ``processes`` and ``dask-local``; unused for ``dask://`` (the cluster has its own)."""
    spec = executor_spec(spec)
    if spec == PROCESSES:
        with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
            yield pool
        return
    distributed = _distributed()
    with contextlib.ExitStack() as stack:
        if spec == DASK_LOCAL:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=max(1, workers),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    protocol="tcp",
                    dashboard_address=None,
                    worker_dashboard_address=None,
                )
            )
            client = stack.enter_context(distributed.Client(cluster))
        else:
            try:
                client = stack.enter_context(distributed.Client("tcp://" + spec[len("dask://") :]))
            except OSError as exc:
                raise ValueError(f"cannot reach the Dask scheduler at {spec}: {exc}") from None
        pool = client.get_executor(pure=False)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True)
