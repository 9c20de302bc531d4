"""One virtual environment rendered on the joint-state stream: the VE node's body (no ROS import).

:class:`VeRenderer` gets every joint-state sample (stamp, q, q̇) with the node clock's now and
returns f_ve (N, ``bam_base``) for it, or None:

- a sample stamped more than :data:`~bam_msgs_py.names.FUTURE_STAMP_TOLERANCE_NS` after now
  (from the future: it would also set a wrong VE time origin) or older than the newest sample
  (replayed, reordered) gets no f_ve (``rejected_stamp``, also ``rejected``);
- the VE time is the sample stamp minus the time origin (s): the first accepted sample's stamp,
  or the device time :meth:`VeRenderer.set_time_origin` gave (a study's trial start);
  deterministic under sim time;
- a VE error (``ValueError``) is ``rejected``, no f_ve.

:meth:`VeRenderer.health` is the node's ``state`` status (WARN once any sample was rejected).
"""

from __future__ import annotations

import time
from typing import Any

from bam_msgs_py.health import OK, WARN, ExecStats, Health, Log
from bam_msgs_py.names import FUTURE_STAMP_TOLERANCE_NS
from bam_virtual_env.base import VirtualEnvironment

__all__ = ["VeRenderer"]


class VeRenderer:
    """Renders the VE ``kind`` (``ve``, swapped by :meth:`set_ve`) sample by sample."""

    def __init__(self, kind: str, ve: VirtualEnvironment, log: Log) -> None:
        self.kind = kind
        self.ve = ve
        self.counts = dict.fromkeys(
            ("samples", "published", "rejected", "rejected_stamp", "param_changes"), 0
        )
        self.last_error = ""
        self.exec = ExecStats()
        self._log = log
        self._t0_ns: int | None = None
        self._origin_ns: int | None = None
        self._newest_ns = -1

    def set_time_origin(self, origin_ns: int | None) -> None:
        """VE time runs from ``origin_ns`` (device time, ns) on; None: from the first sample
        rendered (the default)."""
        self._origin_ns = origin_ns

    def set_ve(self, ve: VirtualEnvironment) -> None:
        """A VE rebuilt from changed (validated) parameters, used from the next sample on."""
        self.ve = ve
        self.counts["param_changes"] += 1

    def malformed(self, why: str) -> None:
        """A sample the node could not parse (names, lengths, non-finite): counted, no f_ve."""
        self.counts["samples"] += 1
        self.reject(why)

    def reject(self, why: str) -> None:
        """Count and log a sample without f_ve."""
        self.counts["rejected"] += 1
        self.last_error = why
        self._log.warning(f"rejected input: {why}", throttle_duration_sec=1.0)

    def render(self, stamp_ns: int, position: Any, velocity: Any, now_ns: int) -> Any:
        """f_ve for the sample stamped ``stamp_ns`` (node time ``now_ns``), or None (rejected)."""
        self.counts["samples"] += 1
        if stamp_ns > now_ns + FUTURE_STAMP_TOLERANCE_NS or stamp_ns < self._newest_ns:
            self.counts["rejected_stamp"] += 1
            self.reject(
                f"joint state stamp {stamp_ns} ns: "
                + ("in the future" if stamp_ns > now_ns else "older than the newest")
            )
            return None
        self._newest_ns = stamp_ns
        if self._t0_ns is None:
            self._t0_ns = stamp_ns
        origin = self._t0_ns if self._origin_ns is None else self._origin_ns
        try:
            return self.ve.force((stamp_ns - origin) * 1e-9, position, velocity)
        except ValueError as exc:
            self.reject(f"VE {self.kind}: {exc}")
            return None

    def published(self, t_start_ns: int) -> None:
        """The node published the f_ve of a sample whose handling began at ``t_start_ns``
        (``time.perf_counter_ns``)."""
        self.counts["published"] += 1
        self.exec.record(time.perf_counter_ns() - t_start_ns)

    def health(self) -> Health:
        """Kind, counts, last error and execution times; WARN once a sample was rejected."""
        values: dict[str, Any] = {"kind": self.kind, **self.counts, "last_error": self.last_error}
        values.update(self.exec.snapshot())
        rejected = self.counts["rejected"]
        if rejected:
            return Health(values, WARN, f"{rejected} rejected samples")
        return Health(values, OK)
