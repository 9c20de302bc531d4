"""Friction identification (1) from a recorded session (Sec. 2.2, Table I), and whether it is one.

:func:`friction_trial_check` says whether a session is a friction trial (actuators commanded off,
no VE force, the controller never in mode on, a range of speeds); :func:`identify_bag` fits the
friction model (1) to a bag's linear axis (``bam identify``). No ROS import.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bam_experiments.analysis import AnalysisWindow, friction_metrics
from bam_experiments.jsonable import json_ready
from bam_experiments.session_metrics import bag_parameter, config_defaults
from bam_msgs_py.names import Topics
from bam_session.node_statuses import controller_states
from bam_session.session_data import SessionData, load_session_data

__all__ = ["FRICTION_TRIAL_LIMITS", "FrictionTrialCheck", "friction_trial_check", "identify_bag"]


@dataclass(frozen=True)
class FrictionTrialCheck:
    """Whether a session is a friction trial of Sec. 2.2 / Table I (:func:`friction_trial_check`):
    ``problems`` say why not (each one sentence), ``unverified`` what the bag cannot show."""

    problems: tuple[str, ...]
    unverified: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems


FRICTION_TRIAL_LIMITS = {
    "ve_max_n": 0.01,
    "brake_max_nm": 1e-3,
    "motor_max_nm": 1e-4,
    "min_bins": 3,
    "min_bin_samples": 200,
}
"""What :func:`friction_trial_check` allows: |f_ve| ≤ 0.01 N (no VE), brake shaft torques ≤ 1 mN·m
and motor ≤ 0.1 mN·m commanded (off), and speeds in at least 3 of the speed bins
(``protocol.friction.speed_bins``) with ≥ 200 samples each (a range of speeds for (1))."""


def friction_trial_check(
    data: SessionData, settle_s: float, speed_bins: list[float]
) -> FrictionTrialCheck:
    """Is the session (after ``settle_s``) a friction trial: brakes and motor commanded off, no VE
    force, the controller never in mode on (enabled), and the carriage moved at a range of
    speeds (|ṙ| over ``speed_bins``, m/s)? The limits: :data:`FRICTION_TRIAL_LIMITS`."""
    lim = FRICTION_TRIAL_LIMITS
    t = (data.stamp_ns - data.stamp_ns[0]) * 1e-9  # as identify_bag's fit
    kept = AnalysisWindow(settle_s).mask(t)
    problems: list[str] = []
    unverified: list[str] = []
    if data.f_ve is not None and np.any(kept):
        peak = float(np.max(np.abs(data.f_ve[kept])))
        if peak > lim["ve_max_n"]:
            problems.append(f"a VE force on {data.topic(Topics.VE_WRENCH)} (up to {peak:.3g} N)")
    states = controller_states(data.diagnostics)
    on = sum(1 for st in states if st.mode == "on" and st.enabled)
    if on:
        problems.append(f"the controller in mode on ({on} of {len(states)} statuses)")
    if data.command is None:
        unverified.append(f"no {data.topic(Topics.COMMAND)}: brakes and motor not seen")
        if not states:
            unverified.append("no controller state in /diagnostics: its mode not seen")
    elif np.any(kept):
        brakes = float(np.max(np.abs(data.command[kept, :3])))
        motor = float(np.max(np.abs(data.command[kept, 3])))
        if brakes > lim["brake_max_nm"]:
            problems.append(f"brakes commanded (up to {brakes:.3g} N·m)")
        if motor > lim["motor_max_nm"]:
            problems.append(f"the motor commanded (up to {motor:.3g} N·m)")
    speed = np.abs(data.qd[kept, 2])
    edges = [float(x) for x in speed_bins]
    counts = np.histogram(speed, bins=edges)[0] if speed.size else np.zeros(len(edges) - 1)
    filled = int(np.count_nonzero(counts >= lim["min_bin_samples"]))
    if filled < lim["min_bins"]:
        problems.append(
            f"too narrow a range of speeds: {filled} of the speed bins {edges} m/s hold "
            f"{lim['min_bin_samples']} samples or more (at least {lim['min_bins']} needed)"
        )
    return FrictionTrialCheck(tuple(problems), tuple(unverified))


def identify_bag(
    path: str | Path,
    mass_kg: float | None = None,
    settle_s: float = 0.0,
    progress: Callable[[float], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Friction identification (1) from the linear axis of a bag (Sec. 2.2, Table I).

    t from the joint-state header stamps, r the encoder position, force the tared F/T x (the
    user's force along +e_r), φ the mean pitch; the mass is ``mass_kg`` or the bag's controller
    parameter (else config). Samples before ``settle_s`` are dropped. Returns (metrics: the
    FrictionFit fields, residuals, φ, mass, and ``friction_trial``: :func:`friction_trial_check`'s
    problems and what it could not verify; arrays for Fig. 2). The caller decides what a session
    that is not a friction trial means (``bam identify`` refuses it)."""
    data = load_session_data(path, progress=progress)
    cfg, config_notes = config_defaults()
    check = friction_trial_check(data, settle_s, cfg["speed_bins"])
    mass = float(
        mass_kg
        if mass_kg is not None
        else bag_parameter(data.parameters, "mass_kg", cfg["mass_kg"])
    )
    g = float(bag_parameter(data.parameters, "gravity_mps2", cfg["gravity_mps2"]))
    t = (data.stamp_ns - data.stamp_ns[0]) * 1e-9
    metrics, extra = friction_metrics(
        t, data.q[:, 2], data.f_u[:, 0], data.q[:, 1], settle_s, mass, g, cfg["speed_bins"]
    )
    metrics.update(
        mass_kg=mass,
        gravity_mps2=g,
        bag=str(path),
        kc_in_force=bag_parameter(data.parameters, "kc", None),
        friction_trial={"problems": list(check.problems), "unverified": list(check.unverified)},
    )
    if config_notes:
        metrics["notes"] = config_notes
    return json_ready(metrics), extra
