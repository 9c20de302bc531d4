"""The metrics of a recorded session's segments: VE kind and axis, §4 / §2.2 metrics, audit.

What :func:`bam_experiments.bag_analysis.analyze_session` computes per segment of a
:class:`~bam_session.session_data.SessionData`, each over the one analysed window of every tool
(:class:`~bam_experiments.analysis.AnalysisWindow`):

* the VE kind from its force when the bag does not name it (:func:`classify_ve_force`: none or
  zero → free, linear in velocity → viscous, else coulomb) and the tested axis
  (:func:`axis_of`: the axis the VE force points along; with no VE force the axis with the most
  motion);
* the field metrics (damping regression, RMS error, ITAE), the friction fit (1) or the
  free-motion residual (:func:`segment_metrics`), and the passivity audit of the segment's
  samples (:func:`segment_audit`, bound (4)-(6) from the driver's ``guard.*`` estimates:
  :func:`driver_params_in_force`);
* a study's conditions, mean ± SD over the repetitions (:func:`condition_summary`).

The fallbacks when a bag does not say: :data:`DEFAULTS` and config/ (:func:`config_defaults`).
No ROS import.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bam_control.paper_tables import LINEAR_MASS_KG
from bam_experiments.analysis import (
    AXES,
    AnalysisWindow,
    FrictionBound,
    axis_directions,
    base_velocity,
    field_metrics,
    friction_metrics,
    ft_noise_n,
    passivity_audit,
    sensor_to_base,
)
from bam_experiments.metrics import free_motion_residual
from bam_session.session_data import SessionData

if TYPE_CHECKING:
    from bam_driver.driver_params import DriverParams

__all__ = [
    "CONDITION_METRICS",
    "DEFAULTS",
    "TANK_NOTE",
    "axis_of",
    "bag_parameter",
    "classify_ve_force",
    "condition_summary",
    "config_defaults",
    "detect_axis",
    "driver_params_in_force",
    "segment_audit",
    "segment_groups",
    "segment_metrics",
    "session_ve",
]

FloatArray = NDArray[np.float64]
DEFAULTS = {
    "settle_s": 3.0,
    "mass_kg": LINEAR_MASS_KG,
    "gravity_mps2": 9.81,
    "km_m": 0.002125,
    "speed_bins": [0.05, 0.1, 0.2, 0.4, 0.8],
    "ft_noise_std_n": 0.1016,
}
"""Fallbacks when neither the bag nor config/ says otherwise (config/sim.yaml, controller.yaml;
``ft_noise_std_n``: ft_noise_n(0.1 N noise, 1/16 N resolution))."""


def config_defaults() -> tuple[dict[str, Any], list[str]]:
    """settle_s, speed_bins and the F/T reading error from config/sim.yaml, mass/g/Km from
    config/controller.yaml, each file's values else :data:`DEFAULTS`; and a note per file that
    could not be read or checked (missing, not valid YAML, a refused setting), which says that
    its values are the fallbacks (the analysis reports it among its notes)."""
    from bam_control.params import ControllerParams
    from bam_msgs_py.settings import load_yaml
    from bam_sim.params import default_sim_yaml, load_sim_params

    out = dict(DEFAULTS)
    notes: list[str] = []
    try:
        sensors = load_sim_params(default_sim_yaml()).plant.sensors
        ft_noise = ft_noise_n(sensors.ft_force_noise_std_N, sensors.ft_force_resolution_N)
        prot = load_yaml(default_sim_yaml()).get("protocol", {})
        settle = float(prot.get("settle_s", out["settle_s"]))
        bins = [float(x) for x in prot.get("friction", {}).get("speed_bins", out["speed_bins"])]
    except (OSError, ValueError, TypeError) as exc:  # SettingsError, SpecError: ValueErrors
        notes.append(
            f"config/sim.yaml unusable ({' '.join(str(exc).split())}): settle_s, speed_bins and "
            "the F/T noise are the analysis' fallbacks"
        )
    else:
        out.update(ft_noise_std_n=ft_noise, settle_s=settle, speed_bins=bins)
    try:
        cp = ControllerParams.default_file()
    except (OSError, ValueError) as exc:
        notes.append(
            f"config/controller.yaml unusable ({' '.join(str(exc).split())}): mass, g and Km "
            "are the analysis' fallbacks unless the bag has them"
        )
    else:
        out.update(mass_kg=cp.mass_kg, gravity_mps2=cp.gravity_mps2, km_m=cp.km_m)
    return out, notes


def bag_parameter(params: dict[str, Any], name: str, default: Any) -> Any:
    """A parameter from the controller's (then the driver's) stored parameters."""
    for node in ("bam_controller", "bam_driver"):
        values = params.get(node)
        if isinstance(values, dict) and name in values:
            return values[name]
    return default


def classify_ve_force(q: FloatArray, qd: FloatArray, f_ve: FloatArray | None) -> tuple[str, str]:
    """(kind, how) from the VE force alone: none or zero → free, linear in velocity (R² > 0.99)
    → viscous, else coulomb."""
    if f_ve is None or not np.any(np.abs(f_ve) > 1e-9):
        return "free", "no VE force in /bam/ve/wrench"
    pd = base_velocity(q, qd)
    x, y = pd.ravel(), f_ve.ravel()
    denom = float(np.dot(x, x))
    if denom > 0.0:
        b = -float(np.dot(x, y)) / denom
        resid = y + b * x
        r2 = 1.0 - float(np.dot(resid, resid)) / max(float(np.dot(y, y)), 1e-300)
        if b > 0.0 and r2 > 0.99:
            return "viscous", f"/bam/ve/wrench linear in velocity (R² {r2:.3f})"
    return "coulomb", "/bam/ve/wrench not linear in velocity"


def axis_of(q: FloatArray, qd: FloatArray, f_ve: FloatArray | None) -> tuple[str, str]:
    """(axis, how): along the VE force if any, else the axis with the most motion."""
    if f_ve is not None and np.any(np.abs(f_ve) > 1e-9):
        rms = {
            a: float(np.sqrt(np.mean(np.einsum("ij,ij->i", f_ve, axis_directions(q, a)) ** 2)))
            for a in AXES
        }
        return max(rms, key=rms.get), "direction of the VE force"  # type: ignore[arg-type]
    pd = base_velocity(q, qd)
    rms = {
        a: float(np.sqrt(np.mean(np.einsum("ij,ij->i", pd, axis_directions(q, a)) ** 2)))
        for a in AXES
    }
    return max(rms, key=rms.get), "axis with the most motion"  # type: ignore[arg-type]


def detect_axis(data: SessionData) -> tuple[str, str]:
    """(axis, how) of the whole session (:func:`axis_of`)."""
    return axis_of(data.q, data.qd, data.f_ve)


_GUARD_ESTIMATES = ("fc_hat_n", "b_hat_nspm", "alpha_spm", "sigma2_n2")


def driver_params_in_force(params: dict[str, Any]) -> tuple[DriverParams, str]:
    """config/driver.yaml's DriverParams with the bag's values (``bam.parameters``, node
    ``bam_driver``) of what the audit needs: ``velocity_window`` (the velocity estimate's lag)
    and the friction estimates ``guard.fc_hat_n``, ``b_hat_nspm``, ``alpha_spm``, ``sigma2_n2``
    (the audit's friction bound: the driver's, not the controller's, since the audit judges the
    controller's commands; :meth:`FrictionBound.from_guard`). Returns (params, where from)."""
    from bam_driver.driver_params import load_driver_params
    from bam_msgs_py.settings import SettingsError, merge

    dp, source = load_driver_params(), "config/driver.yaml"
    values = params.get("bam_driver")
    if not isinstance(values, dict):
        return dp, source
    changes: dict[str, Any] = {}
    if "velocity_window" in values:
        changes["velocity_window"] = values["velocity_window"]
    guard = {k: values[f"guard.{k}"] for k in _GUARD_ESTIMATES if f"guard.{k}" in values}
    if guard:
        changes["guard"] = guard
    if not changes:
        return dp, source
    try:
        return merge(dp, changes), "bag parameters (bam_driver)"
    except (SettingsError, TypeError, ValueError):
        return dp, source + " (the bag's bam_driver values were unusable)"


def segment_metrics(
    data: SessionData,
    sl: slice,
    tau: FloatArray,
    kind: str,
    axis: str,
    settle: float,
    cfg: dict[str, Any],
    mass: float,
    g: float,
) -> tuple[dict[str, Any], dict[str, Any], int]:
    """The §4 / §2.2 metrics of one segment (ValueError when it cannot be analysed), the
    arrays for figures, and how many samples were left out for want of a VE force."""
    extra: dict[str, Any] = {}
    if kind == "free" or data.f_ve is None:
        if axis == "linear":
            m, ex = friction_metrics(
                tau,
                data.q[sl, 2],
                data.f_u[sl, 0],
                data.q[sl, 1],
                settle,
                mass,
                g,
                cfg["speed_bins"],
            )
            extra["friction"] = ex
            return m, extra, 0
        w = AnalysisWindow(settle).mask(tau)
        e_dir = axis_directions(data.q[sl][w], axis)
        v = np.einsum("ij,ij->i", base_velocity(data.q[sl][w], data.qd[sl][w]), e_dir)
        f = np.einsum("ij,ij->i", sensor_to_base(data.q[sl][w], data.f_u[sl][w]), e_dir)
        res = free_motion_residual(v, f, cfg["speed_bins"])
        m = {
            "residual_edges": cfg["speed_bins"],
            "residual_pos": res.positive.tolist(),
            "residual_neg": res.negative.tolist(),
        }
        return m, extra, 0
    has = np.ones(tau.size, dtype=bool) if data.ve_held is None else data.ve_held[sl]
    m, ex = field_metrics(
        tau[has],
        data.q[sl][has],
        data.qd[sl][has],
        data.f_u[sl][has],
        data.f_ve[sl][has],
        axis,
        settle,
    )
    extra["field"] = ex
    return m, extra, int(tau.size - np.count_nonzero(has))


TANK_NOTE = (
    "driver tank: whole session only (the guard's figures are cumulative over the driver's run)"
)


def segment_audit(
    data: SessionData,
    sl: slice,
    km: float,
    mass: float,
    g: float,
    bound: FrictionBound,
    noise_n: float,
    lag: int,
) -> dict[str, Any]:
    """:func:`~bam_experiments.analysis.passivity_audit` of one segment's samples: the port and
    the motor; the tank stays whole-session (:data:`TANK_NOTE`)."""
    stamps = data.stamp_ns[sl]
    audit = passivity_audit(
        (stamps - stamps[0] + data.period_ns) * 1e-9,
        data.q[sl],
        data.qd[sl],
        data.f_u[sl],
        None if data.command is None else data.command[sl, 3],
        km,
        mass,
        g,
        bound,
        noise_n,
        None,
        velocity_lag_samples=lag,
    )
    audit["notes"] = [n for n in audit["notes"] if "driver guard status" not in n] + [TANK_NOTE]
    return audit


def session_ve(results: list[dict[str, Any]], axis: str, axis_how: str) -> dict[str, Any]:
    """The session's VE: the one kind of its VE segments, ``free`` without any, ``mixed``
    (each segment has its own) with several."""
    fields = [(i, r["ve"]) for i, r in enumerate(results) if r["ve"]["kind"] != "free"]
    kinds = list(dict.fromkeys(v["kind"] for _i, v in fields))
    if len(kinds) == 1:
        first = fields[0][1]
        sources = {v["kind_source"] for _i, v in fields}
        source = first["kind_source"] if len(sources) == 1 else "; ".join(sorted(sources))
        kind, params = kinds[0], first["parameters"]
    elif not kinds:
        kind = "free"
        source = results[0]["ve"]["kind_source"] if results else "no samples"
        params = {}
    else:
        kind, params = "mixed", {}
        source = "per segment: " + ", ".join(
            f"{k} ({', '.join(str(i) for i, v in fields if v['kind'] == k)})" for k in kinds
        )
    return {
        "kind": kind,
        "kind_source": source,
        "parameters": params,
        "axis": axis,
        "axis_source": axis_how,
    }


CONDITION_METRICS = ("damping_estimate", "damping_r2", "rms_error_joint", "itae_paper_length")
"""What :func:`condition_summary` averages over a condition's repetitions."""


def condition_summary(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A study's conditions, control on and off side by side: per condition (its name without
    the control, VE, axis) and control, the mean ± SD (sample SD, n − 1; None for one
    repetition) over the repetitions of :data:`CONDITION_METRICS`, and which segments (trials)
    they are; aborted or unanalysed trials are listed, not averaged."""
    groups: dict[tuple[str, str, str], dict[str, Any]] = {}
    for i, r in enumerate(results):
        t = r.get("trial")
        if not t:
            continue
        control = str(t.get("control"))
        parts = [p for p in str(t.get("condition")).split("/") if p != control]
        name = "/".join(parts) or str(t.get("condition"))
        key = (name, r["ve"]["kind"], r["ve"]["axis"])
        grp = groups.setdefault(
            key,
            {"condition": name, "ve_kind": key[1], "axis": key[2], "controls": {}},
        )
        slot = grp["controls"].setdefault(control, {"trials": [], "excluded": [], "conditions": []})
        if str(t.get("condition")) not in slot["conditions"]:
            slot["conditions"].append(str(t.get("condition")))
        usable = not t.get("aborted") and "skipped" not in r and r.get("metrics")
        slot["trials" if usable else "excluded"].append(i)
    out = []
    for grp in groups.values():
        for slot in grp["controls"].values():
            for name in CONDITION_METRICS:
                xs = [
                    float(results[i]["metrics"][name])
                    for i in slot["trials"]
                    if isinstance(results[i]["metrics"].get(name), int | float)
                    and math.isfinite(float(results[i]["metrics"][name]))
                ]
                slot[name] = {
                    "n": len(xs),
                    "mean": float(np.mean(xs)) if xs else None,
                    "sd": float(np.std(xs, ddof=1)) if len(xs) > 1 else None,
                }
        grp.update({c: grp["controls"][c] for c in ("off", "on") if c in grp["controls"]})
        out.append(grp)
    return out


def segment_groups(result: dict[str, Any]) -> list[tuple[str, str, list[int]]]:
    """The segments by (VE kind, axis), in order of first appearance: (kind, axis, indices)."""
    out: dict[tuple[str, str], list[int]] = {}
    for i, s in enumerate(result["segments"]):
        ve = s.get("ve") or result["ve"]
        out.setdefault((ve["kind"], ve["axis"]), []).append(i)
    return [(k, a, idx) for (k, a), idx in out.items()]
