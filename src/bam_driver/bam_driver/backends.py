"""The driver's backends by name (no ROS import), like python-can's interfaces: one small
interface (:class:`bam_driver.driver_core.Backend`), many implementations, each registered by its
own package under the entry-point group ``bam_driver.backends``:

- ``can`` (this package): :func:`bam_driver.can.backend.from_node_settings`, the real device or
  ``sim_firmware`` over python-can;
- ``sim`` (bam_sim): :func:`bam_sim.backend.from_node_settings`, the simulated BAM in process.

An entry point is a callable ``(settings, log) -> Backend`` taking the driver's node settings
(:class:`bam_driver.node_settings.DriverNodeSettings`) and a one-line logger. So the driver never
imports the simulation, and a lab's own backend is one entry point in its own package.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from bam_driver.driver_core import Backend

__all__ = ["GROUP", "available_backends", "make_backend"]

GROUP = "bam_driver.backends"
"""The entry-point group backends register under."""


def available_backends() -> dict[str, EntryPoint]:
    """The installed backends by name."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def make_backend(settings: Any, log: Callable[[str], None] | None = None) -> Backend:
    """The backend ``settings.backend`` names, built from the node settings. Raises ValueError
    for a name no installed package registers (naming the installed ones)."""
    backends = available_backends()
    ep = backends.get(settings.backend)
    if ep is None:
        known = ", ".join(sorted(backends)) or "none"
        raise ValueError(
            f"backend {settings.backend!r} is not installed (installed: {known}; "
            f"a package registers one under the entry-point group {GROUP})"
        )
    return ep.load()(settings, log)
