"""The interaction controller's per-period laws that are no stage's own — no ROS import.

:func:`track_joint` is one joint of (10)/(11) with the stages that act on it (the free-mode gate,
the release rule, the band (11.a) or the inertia band); :func:`controller_inputs_ok` is the input
test of a period. :class:`~bam_control.interaction_controller.InteractionController` calls them
per period, and so does the batch engine's :func:`~bam_control.controller_kernel.
controller_period`.
"""

from __future__ import annotations

from bam_control.band_modifiers import inertia_band
from bam_control.force_tracking import paper_band, track
from bam_control.kernel import law

__all__ = ["controller_inputs_ok", "track_joint"]


@law
def track_joint(
    dt: float,
    kp: float,
    kp_ki: float,
    kis: float,
    eta: float,
    feed_forward: float,
    error: float,
    user: float,
    speed_mps: float,
    inertia_effort: float,
    free_speed_mps: float,
    free_threshold: float,
    filtered: bool,
    engaged: bool,
    band_on: bool,
    band_gain: float,
    integral: float,
    saturation: float,
) -> tuple[float, float, bool, float, float]:
    """One joint of (10)/(11) with the stages that act on it, over ``dt`` (s): gains (Kp, Kp·Ki,
    Kis, η), the feed-forward τ_ff, the error e and τ_u (N·m or N), the Cartesian speed (m/s) and
    the signed inertia effort for the free-mode gate (``free_speed_mps``), the release rule (the
    paper's u·τ_u ≥ ``free_threshold``, or ``filtered``: not ``engaged``), the band (11.a) or the
    inertia band (``band_on``, ``band_gain``), and (I, S).

    Returns (u applied, u raw, free, I, S)."""
    f, e = feed_forward, error
    u = f + kp * e + integral + saturation  # (11.b)
    # the free-mode gate (slow, or not decelerating) and the release rule
    if (speed_mps <= free_speed_mps or inertia_effort <= 0.0) and (
        (not engaged) if filtered else (u * user >= free_threshold)
    ):  # free mode (Sec. 3.2): control off on this joint, integrals reset
        return 0.0, u, True, 0.0, 0.0
    lower, upper = (  # (11.a), or widened by the arm's inertia
        inertia_band(abs(f), eta, band_gain * inertia_effort)
        if band_on
        else paper_band(abs(f), eta)
    )
    u_app, integral, saturation = track(u, f, e, integral, saturation, kp_ki, kis, lower, upper, dt)
    return u_app, u, False, integral, saturation


@law
def controller_inputs_ok(
    dt: float,
    q0: float,
    q1: float,
    q2: float,
    qd0: float,
    qd1: float,
    qd2: float,
    fu0: float,
    fu1: float,
    fu2: float,
    fve0: float,
    fve1: float,
    fve2: float,
) -> bool:
    """step_lists' input test: every input finite (their sum is) and dt > 0 (s); the f_ve of
    free motion is passed as zeros."""
    total = dt + q0 + q1 + q2 + qd0 + qd1 + qd2 + fu0 + fu1 + fu2 + fve0 + fve1 + fve2
    return not (total - total != 0.0 or not dt > 0.0)
