"""Free motion: the VE that renders nothing (f_ve = 0), for transparency trials."""

from __future__ import annotations

from collections.abc import Sequence

from bam_virtual_env.base import VirtualEnvironment
from bam_virtual_env.params import FreeParams


class Free(VirtualEnvironment):
    """f_ve = 0 N everywhere (trivially dissipative)."""

    kind = "free"

    def __init__(self, params: FreeParams | None = None) -> None:
        self.params = params if params is not None else FreeParams()

    def force_xyz(
        self, t: float, q: Sequence[float], qd: Sequence[float]
    ) -> tuple[float, float, float]:
        """Zero force (N, base frame)."""
        return 0.0, 0.0, 0.0
