"""Free motion: the VE that renders nothing (f_ve = 0), for transparency trials."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bam_virtual_env.base import FloatArray, VirtualEnvironment, as_vec3, check_time
from bam_virtual_env.params import FreeParams


class Free(VirtualEnvironment):
    """f_ve = 0 N everywhere (trivially dissipative)."""

    kind = "free"

    def __init__(self, params: FreeParams | None = None) -> None:
        self.params = params if params is not None else FreeParams()

    def force(self, t: float, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Zero force (N, base frame); inputs are still validated."""
        check_time(t)
        as_vec3("q", q)
        as_vec3("qd", qd)
        return np.zeros(3)
