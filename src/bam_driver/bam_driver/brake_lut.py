"""The driver's brake look-up table: commanded shaft torque (N·m) → coil current (A).

The paper renders open loop "using a look up table to drive the MR brakes" (section 4.1): the
controllers command brake *torques* on ``/bam/command`` (the contract), the brakes take *currents*.
This table is the driver's knowledge of the B15 brakes, measured once on the bench (a slowly rising
current sweep, torque logged at constant slip: docs/REAL_DEVICE.md; on the simulated brake
:func:`bam_sim.brake_dynamometer.measure_lut`), so it is right on average but not for the brake's
hysteresis, its unit-to-unit spread or its drift. Every backend turns torques into currents through
it the same way: the sim backend before the simulated brake (whose current → torque truth lives in
``config/sim.yaml``), the CAN backend into the brake board's ``brake_cmd`` setpoints.

It lives in ``config/driver.yaml`` (``brake_lut``, :class:`BrakeLutParams`, a node setting every
backend receives) rather than in the CAN map: it describes the brakes, not the frames, and the
sim backend, which never reads the CAN map, needs it as much as the CAN backend. One table serves
the three brakes (one B15 model).

Interpolation is piecewise linear in torque, clamped at both ends: a torque below the first
entry (the brake's drag at 0 A) gets the first current, one above the last the last current.
"""

from __future__ import annotations

import itertools
from bisect import bisect_right
from dataclasses import dataclass
from typing import Any

from bam_control.kernel import law
from bam_msgs_py.param_spec import check_fields, spec

__all__ = ["BrakeLut", "BrakeLutParams", "lut_current"]


@law
def lut_current(torques_nm: Any, currents_a: Any, slopes: Any, torque_nm: float) -> float:
    """Coil current (A) for a brake shaft torque (N·m) of the table (``torques_nm`` ascending,
    ``currents_a``, ``slopes`` A per N·m of each segment), clamped to it; NaN gets the first
    current (the drag needs none). A binary search as :func:`bisect.bisect_right`'s."""
    if not torque_nm > torques_nm[0]:
        return currents_a[0]
    lo, hi = 0, len(torques_nm)
    while lo < hi:
        mid = (lo + hi) // 2
        if torque_nm < torques_nm[mid]:
            hi = mid
        else:
            lo = mid + 1
    k = lo - 1
    if k >= len(torques_nm) - 1:
        return currents_a[len(currents_a) - 1]
    return currents_a[k] + (torque_nm - torques_nm[k]) * slopes[k]


@dataclass(frozen=True)
class BrakeLutParams:
    """The brake table (``config/driver.yaml`` ``brake_lut``): (torque, current), ascending."""

    torque_nm: tuple[float, ...] = spec(
        # measured on the simulated B15 by `bam brake-lut` (= config/driver.yaml)
        (
            0.0143,
            0.0255,
            0.1044,
            0.2228,
            0.3452,
            0.4659,
            0.5839,
            0.6982,
            0.8088,
            0.9147,
            1.0157,
            1.1115,
            1.202,
            1.2872,
            1.3667,
            1.4408,
            1.5098,
            1.5734,
            1.6323,
            1.6862,
            1.7334,
        ),
        "brake shaft torques of the table, strictly ascending (first: the torque at 0 A)",
        unit="N·m",
        range=(0.0, 100.0),
        read_only=True,
        constraints="same length as current_a, >= 2, strictly ascending",
    )
    current_a: tuple[float, ...] = spec(
        tuple(round(k * 0.025, 4) for k in range(21)),
        "coil currents of the table, ascending",
        unit="A",
        range=(0.0, 100.0),
        read_only=True,
        constraints="ascending",
    )

    def __post_init__(self) -> None:
        check_fields(self)
        t, c = self.torque_nm, self.current_a
        if len(t) != len(c) or len(t) < 2:
            raise ValueError(
                f"brake_lut: torque_nm and current_a need the same length >= 2, "
                f"got {len(t)} and {len(c)}"
            )
        if any(b <= a for a, b in itertools.pairwise(t)):
            raise ValueError("brake_lut: torque_nm must be strictly ascending")
        if any(b < a for a, b in itertools.pairwise(c)):
            raise ValueError("brake_lut: current_a must be ascending")


class BrakeLut:
    """Torque (N·m, brake shaft) → coil current (A) through :class:`BrakeLutParams`."""

    def __init__(self, params: BrakeLutParams | None = None) -> None:
        self.params = p = params if params is not None else BrakeLutParams()
        self._t = list(p.torque_nm)
        self._c = list(p.current_a)
        # slope of each segment (A per N·m), for one multiply per lookup
        self._slope = [
            (c1 - c0) / (t1 - t0)
            for t0, t1, c0, c1 in zip(self._t, self._t[1:], self._c, self._c[1:], strict=False)
        ]

    @property
    def max_current_a(self) -> float:
        """The table's largest current (A)."""
        return self._c[-1]

    @property
    def max_torque_nm(self) -> float:
        """The table's largest torque (N·m)."""
        return self._t[-1]

    def current(self, torque_nm: float) -> float:
        """Coil current (A) for a brake shaft torque (N·m), clamped to the table
        (:func:`lut_current`)."""
        return lut_current(self._t, self._c, self._slope, torque_nm)

    def torque(self, current_a: float) -> float:
        """Inverse (N·m for A; the first torque of a flat stretch), for reporting."""
        c = self._c
        if not current_a > c[0]:
            return self._t[0]
        if current_a >= c[-1]:
            return self._t[-1]
        k = bisect_right(c, current_a) - 1
        return self._t[k] + (current_a - c[k]) / self._slope[k]
