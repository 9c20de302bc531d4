"""bam_control.controller_kernel: controller_period, compiled or interpreted, is
InteractionController.step_lists bit for bit (every output and the state after it), for mode
"off", the paper's law, the default stages and each optional stage, on synthesized inputs with
free motion, VE on/off, reversals, motor/brake switches and irregular dt."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bam_control import kernel
from bam_control.controller_kernel import (
    KernelUnsupported,
    controller_kernel_params,
    controller_kernel_state,
    controller_load_kernel_state,
    controller_period,
)
from bam_control.interaction_controller import InteractionController
from bam_control.kinematics import jacobian_times
from bam_control.params import ControllerParams
from bam_control.sample_assembler import DT_MAX_S, SampleAssembler, step_dt

N = 3000


def dts(stamps: Any, first_dt_s: float, out: Any) -> None:
    """The assembler's lockstep dt of each stamp (ns) in a compiled loop."""
    for k in range(stamps.shape[0]):
        out[k] = step_dt(stamps[k], stamps[k - 1] if k else 0, k > 0, first_dt_s)


def replay(
    P: Any,
    S: Any,
    dt: Any,
    q: Any,
    qd: Any,
    fu: Any,
    fve: Any,
    has_ve: Any,
    act: Any,
    u: Any,
    free: Any,
    mm: Any,
) -> Any:
    """The kernel under test: controller_period over the recorded inputs, outputs into arrays."""
    for k in range(dt.shape[0]):
        S, a0, a1, a2, a3, u0, u1, u2, f0, f1, f2, m = controller_period(
            P, S, dt[k],
            q[k, 0], q[k, 1], q[k, 2], qd[k, 0], qd[k, 1], qd[k, 2],
            fu[k, 0], fu[k, 1], fu[k, 2], fve[k, 0], fve[k, 1], fve[k, 2],
            has_ve[k],
        )  # fmt: skip
        act[k, 0], act[k, 1], act[k, 2], act[k, 3] = a0, a1, a2, a3
        u[k, 0], u[k, 1], u[k, 2] = u0, u1, u2
        free[k, 0], free[k, 1], free[k, 2] = f0, f1, f2
        mm[k] = m
    return S


def inputs(seed: int, n: int = N) -> dict[str, np.ndarray]:
    """A recording the controller could see: the arm swinging with reversals on all joints, a
    user force that pushes with and against the motion (motor and brake mode on the linear
    axis), a viscous VE against the motion with noise, free-motion spans (no VE), irregular dt
    (a dropped sample, a stall up to the assembler's 50 ms)."""
    rng = np.random.default_rng(seed)
    dt = np.full(n, 0.001)
    dt[rng.integers(0, n, 20)] = 0.002
    dt[rng.integers(0, n, 3)] = 0.05
    t = np.cumsum(dt)
    w = rng.uniform(0.5, 3.0, 3)
    ph0 = rng.uniform(0.0, 2.0 * math.pi, 3)
    amp = np.array([0.4, 0.25, 0.08])
    centre = np.array([0.0, 0.1, 0.55])
    q = centre + amp * np.sin(np.outer(t, w) + ph0)
    qd = amp * w * np.cos(np.outer(t, w) + ph0) + rng.normal(0.0, 0.01, (n, 3))
    qd[rng.integers(0, n, 50)] = 0.0  # at rest now and then
    fu = 6.0 * np.sin(np.outer(t, rng.uniform(0.3, 4.0, 3)) + rng.uniform(0, 6, 3))
    fu += rng.normal(0.0, 0.5, (n, 3))
    pd = np.column_stack(jacobian_times(q[:, 0], q[:, 1], q[:, 2], qd[:, 0], qd[:, 1], qd[:, 2]))
    fve = -rng.uniform(20.0, 60.0) * pd + rng.normal(0.0, 0.3, (n, 3))
    fve[rng.integers(0, n, 30)] = 0.0  # τ_ve = 0 exactly: the band {0}
    has_ve = np.ones(n, dtype=bool)
    span = max(2, n // 15)
    for start in rng.integers(0, n - span, 4):
        has_ve[start : start + rng.integers(1, span)] = False
    return {"dt": dt, "q": q, "qd": qd, "fu": fu, "fve": fve, "has_ve": has_ve}


def run_class(ctl: InteractionController, rec: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The reference: step_lists over the recording."""
    n = rec["dt"].shape[0]
    act, u = np.zeros((n, 4)), np.zeros((n, 3))
    free, mm = np.zeros((n, 3), dtype=bool), np.zeros(n, dtype=bool)
    q, qd, fu, fve = (rec[k].tolist() for k in ("q", "qd", "fu", "fve"))
    for k in range(n):
        out = ctl.step_lists(
            float(rec["dt"][k]), q[k], qd[k], fu[k], fve[k] if rec["has_ve"][k] else None
        )
        act[k], u[k], free[k], mm[k] = out.actuator, out.u, out.free, out.motor_mode
    return {"act": act, "u": u, "free": free, "mm": mm}


def run_kernel(ctl: InteractionController, rec: dict[str, np.ndarray]) -> tuple[Any, dict]:
    """controller_period over the recording through kernel.compiled (numba or the loop)."""
    n = rec["dt"].shape[0]
    out = {
        "act": np.zeros((n, 4)),
        "u": np.zeros((n, 3)),
        "free": np.zeros((n, 3), dtype=bool),
        "mm": np.zeros(n, dtype=bool),
    }
    loop = kernel.compiled(replay)
    S = loop(
        controller_kernel_params(ctl),
        controller_kernel_state(ctl),
        rec["dt"], rec["q"], rec["qd"], rec["fu"], rec["fve"], rec["has_ve"],
        out["act"], out["u"], out["free"], out["mm"],
    )  # fmt: skip
    return S, out


def assert_bit_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for key in a:
        x, y = a[key], b[key]
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), (
            key,
            np.argwhere(x != y)[:5].tolist(),
        )


def bits(state: Any) -> Any:
    """A state tuple with every float as its bit pattern (0.0 ≠ −0.0, NaN = NaN)."""
    if isinstance(state, tuple):
        return tuple(bits(x) for x in state)
    if isinstance(state, float | np.floating):
        return np.float64(state).tobytes()
    return bool(state)


CONFIGS: dict[str, ControllerParams] = {
    "off": ControllerParams(mode="off"),
    "paper": ControllerParams.paper(),
    "default": ControllerParams(),
    "fallback": ControllerParams(fallback_tau_s=(0.2, 0.2, 0.2)),
    "fallback, CONTROLLER.md's closest": ControllerParams(
        fallback_tau_s=(9.06, 9.06, 0.0), fallback_onset=0.426, fallback_full=0.536
    ),
    "gain schedule": ControllerParams(gain_schedule="inertia"),
    "filtered release": ControllerParams(release_rule="filtered"),
    "every stage": ControllerParams(
        gain_schedule="inertia",
        release_rule="filtered",
        inertia_ff_gain=0.5,
        brake_gain_tau_s=(0.3, 0.3, 0.25),
        brake_hysteresis_nm=(0.025, 0.025, 0.01),
        fallback_tau_s=(0.2, 0.0, 0.2),
        fallback_entry_s=0.02,
        fallback_entry_after_s=0.0015,
    ),
}


def check(params: ControllerParams, seed: int, ramp: bool, n: int = N, rec: Any = None) -> None:
    """Kernel and class over one recording (``rec``, else synthesized from ``seed``): outputs,
    state, the state written back, and 50 more steps of each from there."""
    rec = inputs(seed, n) if rec is None else rec
    reference, under_test = InteractionController(params), InteractionController(params)
    if ramp:
        reference.start_ramp()
        under_test.start_ramp()
    S0 = controller_kernel_state(under_test)
    S, out = run_kernel(under_test, rec)
    assert bits(controller_kernel_state(under_test)) == bits(S0)  # the kernel left it alone
    assert_bit_identical(run_class(reference, rec), out)
    assert bits(S) == bits(controller_kernel_state(reference))
    controller_load_kernel_state(under_test, S)
    assert bits(controller_kernel_state(under_test)) == bits(S)
    after = inputs(seed + 1, 50)
    assert_bit_identical(run_class(reference, after), run_class(under_test, after))
    assert reference.brake_gains == under_test.brake_gains
    assert reference.fallback_weights == under_test.fallback_weights
    assert reference.release_state == under_test.release_state


@pytest.mark.parametrize("engine", ["numba", "python"])
@pytest.mark.parametrize("name", list(CONFIGS))
def test_controller_period_is_step_lists(name: str, engine: str, monkeypatch) -> None:
    if engine == "numba":
        pytest.importorskip("numba")
    monkeypatch.setenv(kernel.ENGINE_ENV, engine)
    assert kernel.engine() == engine
    for seed, ramp in ((0, False), (7, True)):
        check(CONFIGS[name], seed, ramp)


@pytest.fixture(scope="module")
def closed_loop_recording() -> dict[str, np.ndarray]:
    """The controller's inputs in 3 s of the viscous pitch trial (bam reproduce's), off the
    Trace of run_closed_loop with the default controller."""
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve, load_config

    cfg = load_config()
    sim, ve = _trial_sim(cfg, "viscous", "pitch"), _trial_ve(cfg, "viscous", "pitch")
    tr = run_closed_loop(sim, 3.0, 3, ve=ve, controller=InteractionController(cfg.controller))
    n = tr.t.shape[0]
    return {
        "dt": np.full(n, 0.001),  # the lockstep dt of every step
        "q": tr.q_meas,
        "qd": tr.qd_meas,
        "fu": tr.f_u,
        "fve": tr.f_ve,
        "has_ve": np.ones(n, dtype=bool),
    }


@pytest.mark.slow  # the recording: a 3 s closed-loop run
@pytest.mark.parametrize(
    "name", ["default", "fallback", "fallback, CONTROLLER.md's closest", "every stage"]
)
def test_controller_period_on_a_closed_loop_recording(name: str, closed_loop_recording) -> None:
    check(CONFIGS[name], 0, True, rec=closed_loop_recording)


def test_every_stage_runs_in_the_recordings() -> None:
    """The recordings reach what the stages react to: free and engaged joints, motor and brake
    mode, fallback weights and brake gains that move, a ramp under way."""
    rec = inputs(0)
    ctl = InteractionController(CONFIGS["every stage"])
    ctl.start_ramp()
    assert "enable ramp" in ctl.stages
    weights, gains, free, motor_mode = [], [], [], []
    q, qd, fu, fve = (rec[k].tolist() for k in ("q", "qd", "fu", "fve"))
    for k in range(N):
        ve = fve[k] if rec["has_ve"][k] else None
        out = ctl.step_lists(float(rec["dt"][k]), q[k], qd[k], fu[k], ve)
        weights.append(ctl.fallback_weights)
        gains.append(ctl.brake_gains)
        free.append(out.free)
        motor_mode.append(out.motor_mode)
    assert np.any(free) and not np.all(free)
    assert any(motor_mode) and not all(motor_mode)
    w, g = np.array(weights), np.array(gains)
    assert ((w > 0.0) & (w < 1.0)).any(axis=0).tolist() == [True, False, True]  # T_f 0 on pitch
    assert (g != 1.0).any(axis=0).all()
    assert set(ctl.stages) >= {"gain schedule", "filtered release", "open-loop fallback"}


def test_other_controller_types_are_reported() -> None:
    class Custom(InteractionController):
        pass

    with pytest.raises(KernelUnsupported, match="InteractionController only"):
        controller_kernel_params(Custom())
    assert issubclass(KernelUnsupported, ValueError)


vec = st.tuples(*[st.floats(0.0, 1.0)] * 3)


@st.composite
def params_variants(draw: Any) -> ControllerParams:
    kp = draw(st.tuples(*[st.floats(0.2, 6.0)] * 3))
    ki = draw(st.tuples(*[st.floats(0.0, 15.0)] * 3))
    kis = tuple(kp[j] * ki[j] + draw(st.floats(0.0, 40.0)) for j in range(3))
    return ControllerParams(
        mode=draw(st.sampled_from(["on", "on", "off"])),
        kp=kp,
        ki=ki,
        kis=kis,
        eta=draw(vec),
        release_rule=draw(st.sampled_from(["paper", "filtered"])),
        gain_schedule=draw(st.sampled_from(["none", "inertia"])),
        free_speed_mps=draw(st.sampled_from([0.02, 0.05, 100.0])),
        inertia_ff_gain=draw(st.sampled_from([0.0, 0.7])),
        inertia_band_gain=draw(st.sampled_from([(0.0, 0.0, 0.0), (1.0, 0.5, 1.0)])),
        brake_gain_tau_s=draw(st.sampled_from([(0.0, 0.0, 0.0), (0.0, 0.0, 0.25), (0.3,) * 3])),
        brake_hysteresis_nm=draw(st.sampled_from([(0.0, 0.0, 0.0), (0.025, 0.0, 0.02)])),
        fallback_tau_s=draw(st.sampled_from([(0.0, 0.0, 0.0), (0.0, 0.2, 0.2), (0.2,) * 3])),
        fallback_start=draw(st.sampled_from([0.0, 0.7, 1.0])),
        fallback_entry_s=draw(st.sampled_from([0.0, 0.0035, 0.05])),
        fallback_entry_after_s=draw(st.sampled_from([0.0, 0.0015, 0.05])),
        fs_hat_n=draw(st.sampled_from([0.0, 12.25])),
        enable_ramp_s=draw(st.sampled_from([0.0, 0.5])),
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(params=params_variants(), seed=st.integers(0, 1000), ramp=st.booleans())
def test_controller_period_over_parameter_variants(params, seed, ramp) -> None:
    check(params, seed, ramp, n=400)


@pytest.mark.parametrize("engine", ["numba", "python"])
def test_step_dt_is_the_assemblers_dt(engine: str, monkeypatch) -> None:
    if engine == "numba":
        pytest.importorskip("numba")
    monkeypatch.setenv(kernel.ENGINE_ENV, engine)
    gaps = np.array([1_000_000, 1_000_001, 2_000_000, 999_999, 70_000_000, 3, 1_000_000])
    stamps = np.cumsum(gaps).astype(np.int64) + 5_000_000_000
    asm = SampleAssembler(0.02, 0.05, first_dt_s=0.001)
    expected = []
    for s in stamps.tolist():
        asm.wrench(s, (1.0, 2.0, 3.0), s)
        (step,) = asm.joint_state(s, (0.0, 0.1, 0.5), (0.0, 0.0, 0.0), s).steps
        expected.append(step.dt_s)
    out = np.zeros(len(stamps))
    kernel.compiled(dts)(stamps, 0.001, out)
    assert out.tobytes() == np.array(expected).tobytes()
    assert out[0] == 0.001 and out[4] == DT_MAX_S
