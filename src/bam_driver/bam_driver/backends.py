"""The driver's backends (no ROS import), like python-can's interfaces: one small interface
(:class:`Backend`, reading :class:`RawSample`), many implementations, each registered by its own
package under the entry-point group ``bam_driver.backends`` and built by name
(:func:`make_backend`):

- ``can`` (this package): :func:`bam_driver.can.backend.from_node_settings`, the real device or
  ``sim_firmware`` over python-can;
- ``sim`` (bam_sim): :func:`bam_sim.backend.from_node_settings`, the simulated BAM in process.

An entry point is a callable ``(settings, log) -> Backend`` taking the driver's node settings
(:class:`bam_driver.node_settings.DriverNodeSettings`) and a one-line logger. So the driver never
imports the simulation, and a lab's own backend is one entry point in its own package.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Protocol, runtime_checkable

__all__ = ["GROUP", "Backend", "RawSample", "available_backends", "make_backend"]


@dataclass(slots=True)
class RawSample:
    """One raw reading of the device.

    position: encoder positions (rad, rad, m), quantized to counts; force: f_u (N, sensor frame);
    torque: F/T torque (N·m); ft_saturated: any F/T channel beyond its range; currents: four A
    (brake coils yaw, pitch, linear; motor). Backends give lists of floats (DriverCore's 1 kHz
    path takes them as they are); any other sequence or array is converted and checked. Not
    frozen only because a frozen dataclass costs ~1 µs more to build at 1 kHz; treat it as
    read-only."""

    position: Sequence[float]
    force: Sequence[float]
    torque: Sequence[float]
    ft_saturated: bool
    currents: Sequence[float]


@runtime_checkable
class Backend(Protocol):
    """What DriverCore needs from a device (simulated or the CAN hardware).

    Optional attribute ``ft_tared`` (bool, default False): the backend's F/T readings carry no
    bias (the simulated sensor). Otherwise the reading counts as tared only after a tare; the
    passivity guard's static-friction assist needs a tared reading."""

    def apply(self, command: list[float]) -> None:
        """Send the actuator command, four floats (N·m; brakes ≥ 0, motor signed)."""

    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` seconds pass: the simulation integrates physics; hardware: no-op."""

    def read(self) -> RawSample:
        """The latest sensor sample."""

    def close(self) -> None:
        """Release the device (actuators off)."""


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
