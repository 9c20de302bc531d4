"""Release policies: when a joint's brake lets go (free mode, Sec. 3.2) — no ROS import.

* ``"paper"``: the paper's test u_i·τ_u,i ≥ threshold (:func:`bam_control.force_tracking.step`);
* ``"filtered"`` (beyond the paper): :class:`FilteredRelease`, a per-joint state machine on the
  low-pass filtered user force against the VE, with engage/release hysteresis and a dwell;
* the free-mode gate (beyond the paper, ``free_speed_mps``): either rule may free a joint only
  while its Cartesian speed is at most ``free_speed_mps`` or it is not decelerating (the signed
  effort of :func:`bam_control.feed_forward.inertia_efforts` ≤ 0); one comparison per joint,
  written in the controller's release decision.

docs/CONTROLLER.md, "Filtered release" and "Free-mode gate".
"""

from __future__ import annotations

from bam_control.kernel import law
from bam_control.params import ControllerParams

__all__ = ["FilteredRelease", "filtered_release_joint"]

Vec3 = tuple[float, float, float]


class FilteredRelease:
    """The "filtered" rule's state per joint: g_i = −sign(τ_ve,i)·τ_u,i / s_i (N along the joint
    direction, > 0 while the user pushes into the VE; s the lever arms; the last non-zero sign of
    τ_ve is kept, 0 before any) through a first-order low-pass of ``release_tau_s``; an engaged
    joint releases once the filtered g has stayed ≤ ``release_release_n`` for
    ``release_dwell_s``, a free joint re-engages when it rises to ``release_engage_n``."""

    __slots__ = ("_direction", "_dwell_s", "_params", "dwell", "engaged", "filtered")

    def __init__(self, params: ControllerParams) -> None:
        self.configure(params)
        self.reset()

    def configure(self, params: ControllerParams) -> None:
        """Take ``params``' filter, thresholds and dwell; the state stays."""
        self._params = (params.release_tau_s, params.release_release_n, params.release_engage_n)
        self._dwell_s = params.release_dwell_s

    def reset(self) -> None:
        """Filter at 0, no direction yet, every joint engaged."""
        self.filtered = [0.0, 0.0, 0.0]
        """The low-passed user force against the VE per joint (N)."""
        self._direction = [0.0, 0.0, 0.0]
        self.dwell = [0.0, 0.0, 0.0]
        """Time spent at or below the release force (s)."""
        self.engaged = [True, True, True]
        """Control on per joint (False = free)."""

    def step(self, dt: float, feed_forward: Vec3, user: Vec3, lever: Vec3) -> None:
        """One period ``dt`` (s) with τ_ve, τ_u (N·m, N·m, N) and the lever arms (m, m, 1)."""
        tau, lo, hi = self._params
        dwell = self._dwell_s
        a = dt / (tau + dt)
        direction, lp, dwelt, engaged = self._direction, self.filtered, self.dwell, self.engaged
        for j in range(3):
            direction[j], lp[j], dwelt[j], engaged[j] = filtered_release_joint(
                a, lo, hi, dwell, dt, feed_forward[j], user[j], lever[j],
                direction[j], lp[j], dwelt[j], engaged[j],
            )  # fmt: skip


@law
def filtered_release_joint(
    a: float,
    release_n: float,
    engage_n: float,
    dwell_s: float,
    dt: float,
    feed_forward: float,
    user: float,
    lever: float,
    direction: float,
    filtered: float,
    dwelt_s: float,
    engaged: bool,
) -> tuple[float, float, float, bool]:
    """One joint's period of :class:`FilteredRelease`: the low-pass gain ``a`` = Δt/(τ + Δt),
    the release and engage forces (N), the dwell (s), ``dt`` (s), τ_ve, τ_u (N·m or N), the
    lever arm (m or 1) and the state (direction, filtered force N, time dwelt s, engaged);
    returns the new state."""
    f = feed_forward
    if f != 0.0:
        direction = 1.0 if f > 0.0 else -1.0
    s = abs(lever)
    g = -direction * user / s if s > 1e-9 else 0.0
    y = filtered + a * (g - filtered)
    if engaged:
        if y <= release_n:
            dwelt_s += dt
            if dwelt_s >= dwell_s - 1e-12:
                engaged = False
                dwelt_s = 0.0
        else:
            dwelt_s = 0.0
    elif y >= engage_n:
        engaged = True
        dwelt_s = 0.0
    return direction, y, dwelt_s, engaged
