"""JSON-ready values for ``--json`` output and metrics.json (no ROS import)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def json_ready(x: Any) -> Any:
    """``x`` with numpy scalars made plain, non-finite floats made None (JSON has no NaN), tuples
    made lists and dict keys made strings, recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.floating | np.integer):
        return json_ready(x.item())
    if isinstance(x, dict):
        return {str(k): json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_ready(v) for v in x]
    return x
