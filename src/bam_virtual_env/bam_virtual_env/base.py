"""The virtual-environment (VE) interface shared by every renderer (no ROS import).

A VE maps the device state to f_ve: the force (N, ``bam_base`` frame) the device should apply on
the user's hand (ARCHITECTURE.md, "Force sign conventions"). Every VE here is dissipative,
f_ve · ṗ ≤ 0 with ṗ = J(q) q̇, because the BAM's brakes can only resist motion. VEs are
deterministic functions of (t, q, q̇) and their own state; they never read a wall clock.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def as_vec3(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a finite float (3,) array, or a :class:`ValueError` naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr!r}")
    return arr


def check_time(t: float) -> float:
    """``t`` (s) as a finite float."""
    tf = float(t)
    if not np.isfinite(tf):
        raise ValueError(f"t: must be finite, got {t!r}")
    return tf


class VirtualEnvironment(abc.ABC):
    """A dissipative virtual environment: f_ve (N, base frame) from (t, q, q̇).

    ``t`` is the time in s since the trial (or node) start, ``q`` = (θ rad, φ rad, r m) and
    ``qd`` = (θ̇ rad/s, φ̇ rad/s, ṙ m/s). A subclass writes its law once, in :meth:`force_xyz`
    on plain floats (what the VE node and the batch simulation call every millisecond);
    :meth:`force` is the checked array form of the same law. Subclasses set ``kind`` to their
    registry name.
    """

    kind: ClassVar[str] = ""

    @abc.abstractmethod
    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """f_ve (N, ``bam_base``) as three floats, for finite float inputs (not checked)."""

    def force(self, t: float, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """f_ve (N, ``bam_base``) the device should apply on the hand; f_ve · J(q) q̇ ≤ 0.
        Raises ValueError on a non-finite t or a q / qd that is not 3 finite numbers."""
        tf = check_time(t)
        qv = as_vec3("q", q).tolist()
        qdv = as_vec3("qd", qd).tolist()
        return np.array(self.force_xyz(tf, qv, qdv), dtype=float)

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless VEs need nothing
        """Forget any internal state (the built-in VEs are stateless; this is a no-op)."""
