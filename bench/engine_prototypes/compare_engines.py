"""Both candidate engines against today's engine, in one process run (only ratios mean anything
on a loaded host): CPU µs per trial-period and the agreement with today's numbers.

    tools/loopback-only .venv/bin/python bench/engine_prototypes/compare_engines.py [--seconds S]

1. today's closed loop (default controller "on" and the paper's controller), µs per period;
2. the plant alone: SimulatedBAM.step replayed on the inputs recorded in 1 — today's code, then
   with (a) the numba substep kernel and its pure-Python fallback; the whole closed loop with (a)'s
   plant, every Trace array compared bit for bit;
3. the controller alone (paper's law) replayed: today's step_lists, (a) compiled;
4. (b) vectorised plant substep + paper law at N = 1, 8, 15, 120, 1000 trials, per trial-period.
"""

# ruff: noqa: E501, B023  (prototype: long table lines; lambdas called in their loop turn)

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compiled_controller
import compiled_plant
import vector_engine

from bam_control.band_modifiers import gain_table
from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_experiments import closed_loop
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
from bam_sim.backend import SimBackend


def cpu(fn: Any, repeats: int = 3) -> float:
    """Best CPU seconds of ``repeats`` calls."""
    return cpu_many({"": fn}, repeats)[""]


def cpu_many(fns: dict[str, Any], repeats: int = 3) -> dict[str, float]:
    """Best CPU seconds of each of ``fns`` over ``repeats`` rounds, the calls interleaved (a
    round calls each once), so that a change of the host's load hits all of them alike."""
    best = dict.fromkeys(fns, math.inf)
    for _ in range(repeats):
        for name, fn in fns.items():
            c0 = time.process_time()
            fn()
            best[name] = min(best[name], time.process_time() - c0)
    return {k: max(v, 1e-9) for k, v in best.items()}


class Recorder:
    """Patches closed_loop.SimBackend and InteractionController.step_lists to record inputs."""

    def __init__(self, kernel: Any = None) -> None:
        self.kernel, self.plant0, self.steps, self.ctl = kernel, None, [], []

    def __enter__(self) -> Recorder:
        rec = self

        class Backend(SimBackend):
            def __init__(self, *a: Any, **k: Any) -> None:
                super().__init__(*a, **k)
                plant = self.plant
                if rec.kernel is not None:
                    compiled_plant.install(plant, rec.kernel)
                    return
                rec.plant0 = copy.deepcopy(plant)
                step = plant.step

                def recorded(dt: float, cmd: Any, fh: Any) -> None:
                    rec.steps.append(
                        (dt, list(cmd) if type(cmd) is list else np.array(cmd).tolist(), tuple(fh))
                    )
                    step(dt, cmd, fh)

                plant.step = recorded

        self._old = closed_loop.SimBackend
        closed_loop.SimBackend = Backend
        return self

    def __exit__(self, *exc: Any) -> None:
        closed_loop.SimBackend = self._old


def trace_diff(a: Any, b: Any) -> str:
    """'identical' or the fields whose arrays differ bit for bit."""
    bad = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.shape != y.shape or not np.array_equal(x, y):
                bad.append(f"{f.name} (max |Δ| {np.max(np.abs(x - y)):.3g})")
        elif f.name in ("counters",) and x != y:
            bad.append(f.name)
    return "identical" if not bad else "differs: " + ", ".join(bad)


def plant_state(p: Any) -> list[float]:
    e = p.energy()
    return [*p._q, *p._v, p._motor_tau, *p._brakes.levels_Nm, p._noise.value,
            e.work_brakes_J, e.work_friction_J, e.work_hand_J, e.work_numerical_J]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    cfg = load_config()
    exp, axis = "viscous", "pitch"
    sim, ve = _trial_sim(cfg, exp, axis), _trial_ve(cfg, exp, axis)
    n = round(args.seconds * 1000)
    fig: dict[str, Any] = {"seconds": args.seconds, "case": f"{exp} {axis}"}

    def loop(params: ControllerParams, kernel: Any = None) -> Any:
        if kernel is None:  # today's engine, unpatched
            return closed_loop.run_closed_loop(
                sim, args.seconds, 0, ve=ve, controller=InteractionController(params)
            )
        with Recorder(kernel):
            return closed_loop.run_closed_loop(
                sim, args.seconds, 0, ve=ve, controller=InteractionController(params)
            )

    # 1. today's closed loop, and recordings
    default, paper = ControllerParams(mode="on"), ControllerParams.paper()
    loop(paper, compiled_plant.substeps)  # compile outside the timing
    tl = cpu_many(
        {
            "default": lambda: loop(default),
            "paper": lambda: loop(paper),
            "nb_paper": lambda: loop(paper, compiled_plant.substeps),
            "nb_default": lambda: loop(default, compiled_plant.substeps),
        },
        args.repeats,
    )
    t_loop, t_loop_paper = tl["default"] / n, tl["paper"] / n
    t_loop_nb, t_loop_nb_def = tl["nb_paper"] / n, tl["nb_default"] / n
    rec = Recorder()
    ctl_rec: list[Any] = []
    orig = InteractionController.step_lists

    def spy(self: Any, *a: Any) -> Any:
        out = orig(self, *a)
        ctl_rec.append((a, list(out.actuator)))
        return out

    InteractionController.step_lists = spy  # type: ignore[method-assign]
    with rec:
        ref_trace = closed_loop.run_closed_loop(
            sim, args.seconds, 0, ve=ve, controller=InteractionController(paper)
        )
    InteractionController.step_lists = orig  # type: ignore[method-assign]
    print(
        f"closed loop today, default 'on': {t_loop * 1e6:8.2f} µs/period ({1e-3 / t_loop:.1f}x rt)"
    )
    print(
        f"closed loop today, paper law    : {t_loop_paper * 1e6:8.2f} µs/period ({1e-3 / t_loop_paper:.1f}x rt)"
    )
    fig["loop_default_us"], fig["loop_paper_us"] = t_loop * 1e6, t_loop_paper * 1e6

    # 2. plant alone
    steps = rec.steps

    def replay(kernel: Any = None, keep: list[Any] | None = None) -> None:
        p = copy.deepcopy(rec.plant0)
        if kernel is not None:
            compiled_plant.install(p, kernel)
        for dt, cmd, fh in steps:
            p.step(dt, cmd, fh)
            if keep is not None:
                keep.append(plant_state(p))

    compiled_plant.substeps(
        2, 5e-4, np.zeros(23), np.ones(38), 0.0, 0.0, 0.0, 0.0, np.zeros(64), 0.5, 0.5, 0.5
    )
    tp = cpu_many({"today": replay, "nb": lambda: replay(compiled_plant.substeps)}, args.repeats)
    t_plant, t_plant_nb = tp["today"] / n, tp["nb"] / n
    t_plant_py = cpu(lambda: replay(compiled_plant.substeps_py), 1) / n
    ref_states: list[Any] = []
    nb_states: list[Any] = []
    py_states: list[Any] = []
    replay(None, ref_states)
    replay(compiled_plant.substeps, nb_states)
    replay(compiled_plant.substeps_py, py_states)
    same_nb = ref_states == nb_states
    same_py = ref_states == py_states
    print(
        f"plant.step today                : {t_plant * 1e6:8.2f} µs/period ({100 * t_plant / t_loop_paper:.0f} % of the paper loop)"
    )
    print(
        f"plant.step (a) numba substeps   : {t_plant_nb * 1e6:8.2f} µs/period, states {'identical' if same_nb else 'DIFFER'}"
    )
    print(
        f"plant.step (a) fallback (py)    : {t_plant_py * 1e6:8.2f} µs/period, states {'identical' if same_py else 'DIFFER'}"
    )
    fig.update(plant_us=t_plant * 1e6, plant_numba_us=t_plant_nb * 1e6, plant_fallback_us=t_plant_py * 1e6,
               plant_numba_identical=same_nb, plant_fallback_identical=same_py)  # fmt: skip
    tr_nb = loop(paper, compiled_plant.substeps)
    ident = trace_diff(ref_trace, tr_nb)
    print(
        f"closed loop, (a) numba plant    : {t_loop_nb * 1e6:8.2f} µs/period (paper law), trace {ident}"
    )
    print(f"closed loop, (a) numba plant    : {t_loop_nb_def * 1e6:8.2f} µs/period (default 'on')")
    fig.update(loop_numba_plant_paper_us=t_loop_nb * 1e6, loop_numba_plant_default_us=t_loop_nb_def * 1e6,
               loop_numba_plant_trace=ident)  # fmt: skip

    # 3. controller alone (paper law)
    def ctl_today() -> None:
        c = InteractionController(paper)
        for a, _ in ctl_rec:
            c.step_lists(*a)

    law_nb = compiled_controller.PaperLaw(paper)
    law_nb.step(*ctl_rec[0][0])

    def ctl_kernel(jit: bool, keep: list[Any] | None = None) -> None:
        law = compiled_controller.PaperLaw(paper, jit=jit)
        for a, _ in ctl_rec:
            out = law.step(*a)
            if keep is not None:
                keep.append(out)

    tc = cpu_many({"today": ctl_today, "nb": lambda: ctl_kernel(True)}, args.repeats)
    t_ctl, t_ctl_nb = tc["today"] / n, tc["nb"] / n
    got_nb: list[Any] = []
    got_py: list[Any] = []
    ctl_kernel(True, got_nb)
    ctl_kernel(False, got_py)
    want = [o for _, o in ctl_rec]
    c_same_nb, c_same_py = want == got_nb, want == got_py
    law_c = compiled_controller.PaperLaw(paper)
    arr = [np.array([a[i] for a, _ in ctl_rec], dtype=float) for i in range(5)]
    acts = np.zeros((n, 4))

    def ctl_compiled() -> None:
        compiled_controller.replay(
            compiled_controller.kernel(True), n, arr[0], arr[1], arr[2], arr[3], arr[4],
            law_c.gains, law_c.k, np.zeros(6), np.zeros(12), acts,
        )  # fmt: skip

    ctl_compiled()
    t_ctl_loop = cpu(ctl_compiled, args.repeats) / n
    same_ctl_loop = acts.tolist() == want
    fig.update(ctl_numba_loop_us=t_ctl_loop * 1e6, ctl_numba_loop_identical=same_ctl_loop)
    print(
        f"controller today (paper law)    : {t_ctl * 1e6:8.2f} µs/period ({100 * t_ctl / t_loop_paper:.0f} % of the paper loop)"
    )
    print(
        f"controller (a) numba            : {t_ctl_nb * 1e6:8.2f} µs/period, actuator {'identical' if c_same_nb else 'DIFFERS'}; fallback {'identical' if c_same_py else 'DIFFERS'}"
    )
    print(
        f"controller (a) numba, period loop compiled too: {t_ctl_loop * 1e6:8.3f} µs/period "
        f"(arithmetic only), actuator {'identical' if same_ctl_loop else 'DIFFERS'}"
    )
    fig.update(ctl_us=t_ctl * 1e6, ctl_numba_us=t_ctl_nb * 1e6, ctl_numba_identical=c_same_nb,
               ctl_fallback_identical=c_same_py)  # fmt: skip

    # 4. vectorised, N trials
    p0 = rec.plant0
    seq_targets: list[Any] = []
    pr = copy.deepcopy(p0)
    for dt, cmd, fh in steps:
        pr.step(dt, cmd, fh)
        seq_targets.append(list(pr._brakes.targets_Nm))
    nsub, h = pr._step_nh
    noise = copy.deepcopy(p0._noise)
    xi_seq = []
    for _ in range(n * nsub):
        if noise._idx >= len(noise._buf):
            noise._buf = noise._rng.standard_normal(4096).tolist()
            noise._idx = 0
        xi_seq.append(noise._buf[noise._idx])
        noise._idx += 1
    xi_all = np.array(xi_seq).reshape(n, nsub)
    a_n = math.exp(-2.0 * math.pi * p0._noise.cutoff_hz * h)
    b_n = p0._noise.std * math.sqrt(1.0 - a_n * a_n)
    lims = p0.params.motor.torque_limit_Nm
    gt = gain_table(paper)
    cmds = np.array([c for _, c, _ in steps])
    fhs = np.array([f for _, _, f in steps])
    tgs = np.array(seq_targets)
    taus = np.clip(cmds[:, 3], -lims, lims)

    # (a) with the period loop compiled too: the plant's arithmetic alone, no crossing per period
    st0, c0 = compiled_plant.pack(p0)
    te = p0.params.motor.electrical_time_constant_s
    c0[29] = 1.0 - math.exp(-h / te) if te > 0.0 else 1.0
    lag = p0._brakes.lag_factor(h)
    out = np.zeros((n, 23))

    def replay_compiled() -> None:
        compiled_plant.replay(
            n, nsub, h, st0.copy(), c0.copy(), fhs, taus, tgs, xi_all, a_n, b_n, lag, out
        )

    replay_compiled()
    t_rep = cpu(replay_compiled, args.repeats) / n
    cols = [*range(11), 11, 12, 16, 18]
    same_rep = bool(np.array_equal(out[:, cols], np.array(ref_states)))
    print(
        f"plant substeps, (a) numba, period loop compiled too: {t_rep * 1e6:8.3f} µs/period "
        f"(arithmetic only; today's step {t_plant * 1e6:.2f}), states {'identical' if same_rep else 'DIFFER'}"
    )
    fig.update(plant_numba_loop_us=t_rep * 1e6, plant_numba_loop_identical=same_rep)
    rows = []
    for N in (1, 8, 15, 120, 1000):
        one = np.ones(N)
        C = {k: v * one for k, v in dict(
            b0=p0._b[0], b1=p0._b[1], b2=p0._b[2], kb0=p0._kb[0], kb1=p0._kb[1], kb2=p0._kb[2],
            fc0=p0._fc[0], fc1=p0._fc[1], fc_lin=p0._fc[2], lo0=p0._lo[0], lo1=p0._lo[1], lo2=p0._lo[2],
            hi0=p0._hi[0], hi1=p0._hi[1], hi2=p0._hi[2], k0=p0._ks[0], k1=p0._ks[1], k2=p0._ks[2],
            d0=p0._ds[0], d1=p0._ds[1], d2=p0._ds[2], mg=p0._mg, gmu0=p0._gmu0, gmu1=p0._gmu1,
            kappa=p0._kappa, km=p0._km, half_alpha=p0._half_alpha, static_ratio=p0._static_ratio,
            i0=p0._inertia[0], i1=p0._inertia[1], i2=p0._inertia[2], i3=p0._inertia[3],
            drag=p0._brakes.params.residual_drag_Nm, brake_lag=p0._brakes.lag_factor(h),
            noise_a=a_n, noise_b=b_n,
            motor_alpha=1.0 - math.exp(-h / p0.params.motor.electrical_time_constant_s),
        ).items()}  # fmt: skip
        G = {"kp": [g.kp * one for g in gt], "kp_ki": [g.kp_ki * one for g in gt],
             "kis": [g.kis * one for g in gt], "eta": [g.eta * one for g in gt],
             "threshold": paper.free_threshold,
             "comp": (paper.fc_hat, paper.b_hat, paper.alpha, paper.kc, paper.mass_kg, paper.gravity_mps2),
             "delta": paper.delta * one, "km": paper.km_m * one, "kbl": paper.kb_linear_m * one,
             "mlim": paper.motor_torque_limit_nm * one, "blim": paper.brake_torque_limit_nm[2] * one,
             "kb_yaw": paper.kb_yaw * one, "kb_pitch": paper.kb_pitch * one,
             "l0": paper.brake_torque_limit_nm[0] * one, "l1": paper.brake_torque_limit_nm[1] * one}  # fmt: skip
        ctl_in = [
            (a[0], *(np.array(x, dtype=float)[:, None] * one for x in a[1:])) for a, _ in ctl_rec
        ]
        states: list[Any] = []

        def run_vec(
            keep: bool = False, N: int = N, C: Any = C, G: Any = G, ctl_in: Any = ctl_in
        ) -> None:
            one = np.ones(N)
            S = {k: v * one for k, v in zip(
                ("th", "ph", "r", "vth", "vph", "vr"), (*p0._q, *p0._v), strict=True)}  # fmt: skip
            S.update({k: 0.0 * one for k in ("motor_tau", "lv0", "lv1", "lv2", "w_brakes", "w_friction",
                      "w_motor", "w_gravity", "w_balance", "w_hand", "w_stops", "w_num")})  # fmt: skip
            S["w"] = p0._noise.value * one
            st = {"I": [0.0 * one, 0.0 * one, 0.0 * one], "S": [0.0 * one, 0.0 * one, 0.0 * one]}
            for k in range(n):
                dt, q, qd, fu, fve = ctl_in[k]
                vector_engine.paper_law(dt, q, qd, fu, fve, G, st)  # the trials' controller
                c, f, tg = cmds[k], fhs[k], tgs[k]
                u = {"fx": f[0] * one, "fy": f[1] * one, "fz": f[2] * one,
                     "tau_cmd": np.clip(c[3], -lims, lims) * one, "tg0": tg[0] * one,
                     "tg1": tg[1] * one, "tg2": tg[2] * one, "xi": xi_all[k][:, None] * one}  # fmt: skip
                vector_engine.plant_substeps(nsub, h, S, C, u)
                if keep:
                    states.append([S[x][0] for x in ("th", "ph", "r", "vth", "vph", "vr", "motor_tau",
                                   "lv0", "lv1", "lv2", "w", "w_brakes", "w_friction", "w_hand", "w_num")])  # fmt: skip

        run_vec(keep=True)
        ref = np.array(ref_states)
        got = np.array(states)
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
        rel = float(np.max(np.abs(got - ref) / scale))
        exact = bool(np.array_equal(got, ref))
        tv = cpu_many({"vec": run_vec, "today": lambda: (replay(), ctl_today())}, 2)
        t, t_today = tv["vec"] / (n * N), tv["today"] / n
        rows.append((N, t, exact, rel, t_today))
        print(f"(b) vectorised N={N:5d}          : {t * 1e6:8.2f} µs/trial-period (plant+paper law; today {1e6 * t_today:.2f}: x{t_today / t:.2f}), "
              f"trial 0 {'identical' if exact else f'max rel. error {rel:.2e}'}")  # fmt: skip
    fig["vector"] = [
        {
            "N": N,
            "us_per_trial_period": t * 1e6,
            "today_us": td * 1e6,
            "identical": e,
            "max_rel_error": r,
        }
        for N, t, e, r, td in rows
    ]
    fig["today_plant_plus_ctl_us"] = 1e6 * (t_plant + t_ctl)
    if args.json is not None:
        args.json.write_text(json.dumps(fig, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
