"""Brake-rendered wall: push in, pull away — the paper's free mode vs the filtered release rule.

Scenario (simulated BAM, ``config/sim.yaml`` plant/operator): the arm at r = 0.76 m; the operator
tracks a pitch sinusoid (amplitude 0.3 rad, 0.3 Hz) whose upper half lies beyond a plane wall at
elevation φ_w = 0.1 rad (z = r sin φ_w, normal (0, 0, −1): free space below). Each cycle the hand
pushes up into the wall (up to the operator's 60 N), then the target turns back and the hand
pulls away. The loop is :func:`bam_experiments.closed_loop.run_closed_loop` (DriverCore, the
driver's sensors); the controller's ``release_rule`` is the variable:

* ``paper``: free mode per joint when u_i·(Jᵀ A f_u)_i ≥ 0 (Sec. 3.2);
* ``filtered``: low-pass, hysteresis, dwell (bam_control.release_policy);
* ``none``: no free mode (free_threshold = 1e9) — the 'stuck' wall of Sec. 3.2, for reference.

Metrics (:func:`wall_metrics`; d and the contact from the true state, forces from the F/T):

* penetration_m: max over the trial of −d (true grip position);
* peak_force_n: max of the measured push into the wall, f_n = −(A f_u)·n;
* release_force_n / release_time_s, per contact episode (d < 0) then the mean: t_rev = the first
  time after the episode's force peak at which the operator's true hand force points out of the
  wall (f_hand·n > 0); t_out = the first time after t_rev at which the grip has moved ≥
  ``release_move_m`` out of the wall from where it was at t_rev (or d ≥ 0). release_time =
  t_out − t_rev; release_force = the measured pull (A f_u)·n at t_out (N). An episode without
  t_out counts as stuck (release time = the rest of the episode);
* switches_per_s: changes of the wall axis' free-mode flag per second of contact (chatter).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import grip_position
from bam_control.params import ControllerParams
from bam_experiments.closed_loop import Trace, run_closed_loop
from bam_sim.params import SimParams, load_sim_params
from bam_virtual_env.params import WallParams
from bam_virtual_env.wall import Wall

FloatArray = NDArray[np.float64]

__all__ = ["RULES", "WallScenario", "compare_rules", "plot_rules", "run_wall_trial", "wall_metrics"]

RULES = ("paper", "filtered", "none")


@dataclass(frozen=True)
class WallScenario:
    """The scenario of the module docstring (units in the names)."""

    r_m: float = 0.76
    wall_pitch_rad: float = 0.1
    amplitude_rad: float = 0.3
    frequency_hz: float = 0.3
    duration_s: float = 7.0
    stiffness_n_per_m: float = 2000.0
    release_move_m: float = 0.001
    seed: int = 3

    def wall_params(self) -> WallParams:
        z = self.r_m * math.sin(self.wall_pitch_rad)
        return WallParams(
            point_m=(0.0, 0.0, z), normal=(0.0, 0.0, -1.0), stiffness_n_per_m=self.stiffness_n_per_m
        )


def _sim(base: SimParams, sc: WallScenario) -> SimParams:
    tr = dataclasses.replace(
        base.trajectory,
        axis="pitch",
        centre=(0.0, 0.0, sc.r_m),
        amplitude=sc.amplitude_rad,
        frequency_hz=sc.frequency_hz,
        sweep_to_hz=sc.frequency_hz,
    )
    return dataclasses.replace(base, trajectory=tr)


def penetration(tr: Trace, wall: Wall) -> tuple[FloatArray, FloatArray]:
    """Per row of the trace: the wall's signed distance d (m, < 0 inside) at the true grip
    position, and its unit normal n back into free space (base frame)."""
    q = tr.q
    p = np.column_stack(grip_position(q[:, 0], q[:, 1], q[:, 2]))
    dn = [wall.distance_and_normal(x) for x in p]
    return np.array([x[0] for x in dn]), np.array([x[1] for x in dn])


def wall_metrics(tr: Trace, wall: Wall, sc: WallScenario, joint: int = 1) -> dict[str, Any]:
    """The metrics of the module docstring from a closed-loop trace."""
    d, n = penetration(tr, wall)
    f_push = -np.einsum("ij,ij->i", tr.f_u_base, n)  # measured push into the wall (N)
    f_hand_out = np.einsum("ij,ij->i", tr.f_hand, n)  # true hand force out of the wall (N)
    t = tr.t
    dt = float(t[1] - t[0])
    inside = d < 0.0
    free = tr.free[:, joint]
    switches = int(np.count_nonzero(free[1:] != free[:-1]))
    contact_s = float(np.count_nonzero(inside)) * dt
    # contact episodes
    edges = np.flatnonzero(np.diff(np.r_[0, inside.astype(int), 0]))
    episodes = list(zip(edges[::2], edges[1::2], strict=True))
    rel_t: list[float] = []
    rel_f: list[float] = []
    stuck = 0
    for a, b in episodes:
        if b - a < 10:
            continue
        k_pk = a + int(np.argmax(f_push[a:b]))
        out = np.flatnonzero(f_hand_out[k_pk:b] > 0.0)
        if out.size == 0:
            continue  # the trial ended (or the episode ended) before the pull
        k_rev = k_pk + int(out[0])
        moved = np.flatnonzero(d[k_rev:b] - d[k_rev] >= sc.release_move_m)
        if moved.size == 0:
            if b < len(t):
                k_out = b  # left the wall (d >= 0) without the release_move criterion
            else:
                stuck += 1
                rel_t.append(float(t[b - 1] - t[k_rev]))
                continue
        else:
            k_out = k_rev + int(moved[0])
        k_out = min(k_out, len(t) - 1)
        rel_t.append(float(t[k_out] - t[k_rev]))
        rel_f.append(float(-f_push[k_out]))
    return {
        "penetration_m": float(max(0.0, -d.min())),
        "peak_force_n": float(f_push.max()),
        "release_time_s": float(np.mean(rel_t)) if rel_t else math.nan,
        "release_force_n": float(np.mean(rel_f)) if rel_f else math.nan,
        "releases": len(rel_t),
        "stuck_episodes": stuck,
        "switches_per_s": switches / contact_s if contact_s > 0.0 else 0.0,
        "contact_s": contact_s,
    }


def run_wall_trial(
    rule: str,
    sc: WallScenario | None = None,
    sim: SimParams | None = None,
    controller_params: ControllerParams | None = None,
) -> tuple[dict[str, Any], Trace]:
    """Simulate the scenario with release rule ``rule`` (:data:`RULES`); (metrics, trace)."""
    sc = sc if sc is not None else WallScenario()
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    cp = controller_params if controller_params is not None else ControllerParams()
    if rule == "none":
        cp = cp.with_changes(release_rule="paper", free_threshold=1e9)
    else:
        cp = cp.with_changes(release_rule=rule)
    wall = Wall(sc.wall_params())
    base = sim if sim is not None else load_sim_params()
    tr = run_closed_loop(
        _sim(base, sc), sc.duration_s, sc.seed, ve=wall, controller=InteractionController(cp)
    )
    return wall_metrics(tr, wall, sc), tr


def compare_rules(
    sc: WallScenario | None = None,
    rules: tuple[str, ...] = RULES,
    sim: SimParams | None = None,
    progress: Any = None,
) -> tuple[dict[str, dict[str, Any]], dict[str, Trace]]:
    """Every release rule on the same wall and operator (same seed); (metrics, traces) by rule.
    ``progress(fraction)`` is called after each rule."""
    sc = sc if sc is not None else WallScenario()
    metrics: dict[str, dict[str, Any]] = {}
    traces: dict[str, Trace] = {}
    for i, rule in enumerate(rules):
        metrics[rule], traces[rule] = run_wall_trial(rule, sc, sim)
        if progress is not None:
            progress((i + 1) / len(rules))
    return metrics, traces


def plot_rules(traces: dict[str, Trace], sc: WallScenario, path: Any) -> None:
    """Per rule: grip height above the wall (mm), measured push into the wall (N), free mode
    of the pitch joint; one column of panels per quantity, one line per rule (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    wall = Wall(sc.wall_params())
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for rule, tr in traces.items():
        d, n = penetration(tr, wall)
        push = -np.einsum("ij,ij->i", tr.f_u_base, n)
        axes[0].plot(tr.t, -d * 1e3, label=rule, lw=1)
        axes[1].plot(tr.t, push, label=rule, lw=1)
        axes[2].step(tr.t, tr.free[:, 1].astype(float), where="post", label=rule, lw=1)
    axes[0].axhline(0.0, color="k", lw=0.6)
    axes[0].set_ylabel("penetration (mm; < 0 outside)")
    axes[1].set_ylabel("push into wall (N)")
    axes[2].set_ylabel("pitch free mode")
    axes[2].set_xlabel("t (s)")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"Brake-rendered wall at φ = {sc.wall_pitch_rad:g} rad, r = {sc.r_m:g} m: release rules"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
