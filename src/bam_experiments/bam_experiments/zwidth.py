"""Z-width of damping on the simulated BAM: the largest Cartesian damping rendered without
sustained oscillation, per radius r, with and without gain scheduling (paper Sec. 5, Fig. 6:
122 N·s/m at r = 1.25 m on the real device).

Trial (one per (r, damping, variant); deterministic under ``seed``, the same seed for every
trial so that variants see the same operator and noise):

* plant, operator and sensors of ``config/sim.yaml`` (not tuned here), the arm at (θ, φ, r) =
  (0, 0, r); the operator tracks a pitch sinusoid of Cartesian amplitude ``amplitude_m`` (so the
  grip speed is the same at every r) at ``frequency_hz``;
* VE: Cartesian viscosity along e_φ, f_ve = −b(t) (e_φ·ṗ) e_φ, with a **step in commanded
  resistance** b(t) = ``damping_pre`` before ``t_step_s`` and the tested damping b after;
* the loop is DriverCore over SimBackend (the driver's command path and sensors) with the
  velocity re-estimated from the encoder positions by the selected estimator
  (:mod:`bam_driver.velocity`; "ls" equals the driver's own), then the VE and the
  InteractionController (Table III gains; ``gain_schedule`` "none" or "inertia").

Criterion (documented; :func:`oscillation_metrics`, testable on synthetic signals). The force
error is e(t) = b(t)·(e_φ·ṗ_true) − f_u·e_φ (N): the damping force the hand should feel minus
what the F/T measures. Its part above the operator's band, e_hp = high-pass(e, ``highpass_hz``,
2nd-order Butterworth, zero phase), is cut into blocks of ``block_s`` from ``t_step_s +
late_start_s`` to the end; the **oscillation level** is the *median* block RMS (a transient at
one velocity zero crossing does not count, a limit cycle does). The trial **oscillates** when

    level > max(osc_abs_n, osc_rel · RMS(f_cmd over the same window))

with f_cmd = b·(e_φ·ṗ_true). Also reported: the decay ratio level / RMS of the first block after
the step (< 1: the step transient dies out), and the spectral peak (Hz) of e_hp.

Search: bisection on b in [damping_min, damping_max] per (r, variant) down to ``tol_ns_per_m``,
assuming the oscillation is monotone in b (the reported table lists every trial, so a
non-monotone case is visible). The z-width is the largest b found stable; "≥ damping_max" when
even that is stable, "< damping_min" when that already oscillates.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import attitude_times
from bam_control.params import ControllerParams
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.velocity import encoder_resolution, make_velocity_estimator
from bam_sim.backend import SimBackend
from bam_sim.params import SimParams, load_sim_params

__all__ = [
    "ZTrial",
    "ZWidthConfig",
    "ZWidthResult",
    "oscillation_metrics",
    "run_trial",
    "zwidth",
    "zwidth_search",
]

FloatArray = NDArray[np.float64]
SCHEDULES = ("none", "inertia")


@dataclass(frozen=True)
class ZWidthConfig:
    """Settings of the z-width sweep (module docstring); units in the names."""

    radii_m: tuple[float, ...] = (0.5, 0.75, 1.0, 1.25)
    damping_min: float = 20.0
    """Lower end of the bisection (N·s/m)."""
    damping_max: float = 600.0
    """Upper end of the bisection (N·s/m)."""
    damping_pre: float = 10.0
    """Commanded damping before the step (N·s/m)."""
    tol_ns_per_m: float = 5.0
    """Bisection stops when the bracket is narrower than this (N·s/m)."""
    t_step_s: float = 1.0
    """Time of the step in commanded resistance (s)."""
    duration_s: float = 3.5
    """Trial length (s)."""
    late_start_s: float = 1.0
    """The oscillation window starts this long after the step (s)."""
    block_s: float = 0.5
    """Block length of the median block RMS (s)."""
    highpass_hz: float = 3.0
    """High-pass corner separating oscillation from the operator's motion (Hz)."""
    osc_abs_n: float = 2.0
    """Absolute oscillation threshold (N RMS)."""
    osc_rel: float = 0.05
    """Relative oscillation threshold (fraction of the commanded force RMS)."""
    amplitude_m: float = 0.15
    """Operator target: Cartesian arc amplitude along e_φ (m); the pitch amplitude is this / r."""
    frequency_hz: float = 0.5
    """Operator target frequency (Hz)."""
    seed: int = 1

    def __post_init__(self) -> None:
        if not self.radii_m or not all(0.25 <= r <= 1.25 for r in self.radii_m):
            raise ValueError(
                f"radii_m: each r must lie in the plant's range [0.25, 1.25] m, got "
                f"{self.radii_m!r}"
            )
        if not 0.0 < self.damping_min < self.damping_max:
            raise ValueError("need 0 < damping_min < damping_max")
        if not 0.0 <= self.damping_pre < self.damping_min:
            raise ValueError("need 0 <= damping_pre < damping_min")
        if self.tol_ns_per_m <= 0.0:
            raise ValueError("tol_ns_per_m must be > 0")
        if (
            not 0.0
            < self.t_step_s
            < self.t_step_s + self.late_start_s + self.block_s
            <= self.duration_s
        ):
            raise ValueError("need t_step_s + late_start_s + block_s <= duration_s")


def oscillation_metrics(
    t: FloatArray,
    err: FloatArray,
    f_cmd: FloatArray,
    t_step: float,
    cfg: ZWidthConfig,
) -> dict[str, float | bool]:
    """The criterion of the module docstring on sampled signals (t in s, uniform; err and f_cmd
    in N). Returns level_n, threshold_n, early_n (first block after the step), decay_ratio,
    peak_hz, force_rms_n and oscillating."""
    from scipy.signal import butter, sosfiltfilt

    t = np.asarray(t, dtype=float)
    err = np.asarray(err, dtype=float)
    f_cmd = np.asarray(f_cmd, dtype=float)
    dt = float(t[1] - t[0])
    fs = 1.0 / dt
    sos = butter(2, cfg.highpass_hz, "highpass", fs=fs, output="sos")
    hp = sosfiltfilt(sos, err)
    nb = max(1, round(cfg.block_s / dt))
    i0 = int(np.searchsorted(t, t_step + cfg.late_start_s))
    blocks = [
        math.sqrt(float(np.mean(hp[i : i + nb] ** 2))) for i in range(i0, len(t) - nb + 1, nb)
    ]
    if not blocks:
        raise ValueError("the late window is shorter than one block")
    level = float(np.median(blocks))
    j0 = int(np.searchsorted(t, t_step))
    early = math.sqrt(float(np.mean(hp[j0 : j0 + nb] ** 2)))
    force_rms = math.sqrt(float(np.mean(f_cmd[i0:] ** 2)))
    threshold = max(cfg.osc_abs_n, cfg.osc_rel * force_rms)
    w = hp[j0:]
    spec = np.abs(np.fft.rfft(w * np.hanning(len(w))))
    freqs = np.fft.rfftfreq(len(w), dt)
    band = freqs > cfg.highpass_hz
    peak = float(freqs[band][np.argmax(spec[band])]) if np.any(band) else 0.0
    return {
        "level_n": level,
        "threshold_n": threshold,
        "early_n": early,
        "decay_ratio": level / early if early > 0.0 else math.inf,
        "peak_hz": peak,
        "force_rms_n": force_rms,
        "oscillating": bool(level > threshold),
    }


@dataclass
class ZTrial:
    """One trial: settings, the criterion's numbers, and (optionally) the signals."""

    r_m: float
    damping: float
    schedule: str
    estimator: str
    metrics: dict[str, float | bool]
    t: FloatArray | None = None
    err: FloatArray | None = None
    f_cmd: FloatArray | None = None
    f_meas: FloatArray | None = None

    @property
    def oscillating(self) -> bool:
        return bool(self.metrics["oscillating"])


def _sim_for(base: SimParams, r: float, cfg: ZWidthConfig) -> SimParams:
    tr = dataclasses.replace(
        base.trajectory,
        axis="pitch",
        centre=(0.0, 0.0, float(r)),
        amplitude=cfg.amplitude_m / float(r),
        frequency_hz=cfg.frequency_hz,
        sweep_to_hz=cfg.frequency_hz,
    )
    return dataclasses.replace(base, trajectory=tr)


def run_trial(
    r: float,
    damping: float,
    cfg: ZWidthConfig | None = None,
    *,
    schedule: str = "none",
    estimator: str = "ls",
    sim: SimParams | None = None,
    controller_params: ControllerParams | None = None,
    driver: DriverParams | None = None,
    keep_signals: bool = False,
) -> ZTrial:
    """Simulate one step-in-damping trial at radius ``r`` (m) with damping ``damping`` (N·s/m)
    after the step; ``schedule`` sets the controller's ``gain_schedule``, ``estimator`` the
    velocity estimator (:data:`bam_driver.velocity.ESTIMATORS`)."""
    cfg = cfg if cfg is not None else ZWidthConfig()
    if schedule not in SCHEDULES:
        raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
    base = sim if sim is not None else load_sim_params()
    simp = _sim_for(base, r, cfg)
    dp = driver if driver is not None else DriverParams()
    cp = controller_params if controller_params is not None else ControllerParams()
    cp = cp.with_changes(gain_schedule=schedule)
    backend = SimBackend(simp, cfg.seed)
    core = DriverCore(backend, dp)
    est = make_velocity_estimator(
        estimator, dp.dt_s, encoder_resolution(simp.plant), window=dp.velocity_window
    )
    ctrl = InteractionController(cp)
    plant = backend.plant
    dt = dp.dt_s
    n = round(cfg.duration_s / dt)
    dt_ns = round(dt * 1e9)
    k_step = round(cfg.t_step_s / dt)
    b_pre, b_post = float(cfg.damping_pre), float(damping)
    err = np.empty(n)
    fcmd = np.empty(n)
    fmeas = np.empty(n)
    command: Any = np.zeros(4)
    stamp = 0
    update, step, cycle = est.update, ctrl.step, core.cycle
    for k in range(n):
        now = k * dt_ns
        frame = cycle(now, command, stamp)
        stamp = now
        qm = frame.position.tolist()
        qd = update(qm).tolist()
        fu = frame.force.tolist()
        th, ph, rr = qm
        b = b_post if k + 1 >= k_step else b_pre
        a = -b * rr * qd[1]  # f_ve along e_φ (N)
        f_ve = attitude_times(th, ph, 0.0, 0.0, a)  # a · e_φ
        command = step(dt, qm, qd, fu, f_ve).actuator
        v_true = plant.qd_list()[1] * plant.q_list()[2]  # e_φ·ṗ (m/s), true state
        fcmd[k] = b * v_true
        fmeas[k] = fu[2]  # f_u·e_φ: the sensor's z axis is e_φ
        err[k] = fcmd[k] - fmeas[k]
    t = np.arange(1, n + 1, dtype=np.float64) * dt
    m = oscillation_metrics(t, err, fcmd, cfg.t_step_s, cfg)
    if keep_signals:
        return ZTrial(float(r), b_post, schedule, estimator, m, t, err, fcmd, fmeas)
    return ZTrial(float(r), b_post, schedule, estimator, m)


@dataclass
class ZWidthResult:
    """Z-width of one (r, schedule, estimator): ``zwidth`` (N·s/m, the largest stable b found),
    ``censored`` "" / "above" (damping_max was stable) / "below" (damping_min oscillated), and
    every trial of the bisection."""

    r_m: float
    schedule: str
    estimator: str
    zwidth: float
    censored: str
    trials: list[ZTrial] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "r_m": self.r_m,
            "schedule": self.schedule,
            "estimator": self.estimator,
            "zwidth_ns_per_m": self.zwidth,
            "censored": self.censored,
            "trials": [{"damping": tr.damping, **tr.metrics} for tr in self.trials],
        }


def zwidth_search(
    trial: Callable[[float], ZTrial],
    lo: float,
    hi: float,
    tol: float,
) -> tuple[float, str, list[ZTrial]]:
    """Bisection for the largest stable damping in [lo, hi] (module docstring)."""
    trials: list[ZTrial] = []
    top = trial(hi)
    trials.append(top)
    if not top.oscillating:
        return hi, "above", trials
    bottom = trial(lo)
    trials.append(bottom)
    if bottom.oscillating:
        return lo, "below", trials
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        tr = trial(mid)
        trials.append(tr)
        if tr.oscillating:
            hi = mid
        else:
            lo = mid
    return lo, "", trials


def zwidth(
    cfg: ZWidthConfig | None = None,
    schedules: Sequence[str] = SCHEDULES,
    estimators: Sequence[str] = ("ls",),
    sim: SimParams | None = None,
    controller_params: ControllerParams | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[ZWidthResult], float]:
    """The sweep: every r × schedule × estimator; returns (results, wall-clock runtime s)."""
    cfg = cfg if cfg is not None else ZWidthConfig()
    base = sim if sim is not None else load_sim_params()
    t0 = time.perf_counter()
    out: list[ZWidthResult] = []
    for est in estimators:
        for sched in schedules:
            for r in cfg.radii_m:

                def one(b: float, r: float = r, sched: str = sched, est: str = est) -> ZTrial:
                    return run_trial(
                        r,
                        b,
                        cfg,
                        schedule=sched,
                        estimator=est,
                        sim=base,
                        controller_params=controller_params,
                    )

                z, cens, trials = zwidth_search(
                    one, cfg.damping_min, cfg.damping_max, cfg.tol_ns_per_m
                )
                out.append(ZWidthResult(r, sched, est, z, cens, trials))
                if progress is not None:
                    progress(
                        f"r={r:.2f} m schedule={sched} estimator={est}: z-width {z:.0f} "
                        f"N·s/m{' (' + cens + ')' if cens else ''}, {len(trials)} trials"
                    )
    return out, time.perf_counter() - t0


def plot(
    results: Sequence[ZWidthResult], cfg: ZWidthConfig, path: Any, examples: Sequence[ZTrial] = ()
) -> None:
    """Z-width vs r per variant (left) and force-error traces of ``examples`` (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    variants = sorted({(r.schedule, r.estimator) for r in results})
    for sched, est in variants:
        rows = sorted(
            (x for x in results if (x.schedule, x.estimator) == (sched, est)), key=lambda x: x.r_m
        )
        ax.plot(
            [x.r_m for x in rows],
            [x.zwidth for x in rows],
            "o-",
            label=f"schedule={sched}, estimator={est}",
        )
    ax.plot([1.25], [122.0], "k*", ms=12, label="paper (real device): 122 N·s/m")
    ax.axhline(180.0, color="grey", ls=":", lw=1, label="goal 180 N·s/m")
    ax.set_xlabel("r (m)")
    ax.set_ylabel("largest damping without sustained oscillation (N·s/m)")
    ax.set_title("Z-width of Cartesian damping along e_φ (simulated BAM)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    for tr in examples:
        if tr.t is None or tr.err is None:
            continue
        ax.plot(
            tr.t,
            tr.err,
            lw=0.8,
            label=f"r={tr.r_m} m, b={tr.damping:.0f}, {tr.schedule}/{tr.estimator}: "
            f"level {tr.metrics['level_n']:.1f} N",
        )
    ax.axvline(cfg.t_step_s, color="k", ls="--", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force error b·v − f_u (N)")
    ax.set_title("step in commanded damping at the dashed line")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
