"""bam_sim.plant_kernel: a compiled loop of ``sim_period`` gives, bit for bit, what
``SimBackend.apply/advance/read`` give over the same commands (every reading, the true state, the
hand force and the energy ledger), interpreted too (``BAM_ENGINE=python``), and the objects after
``sim_load_kernel_state`` go on exactly as those of the Python run (random streams included).

The commands (3000 periods) drive the brakes on and off with hysteresis reversals, the motor past
its limit both ways into the linear end stops, the linear axis through Coulomb stick and slip
against a half-held brake, and the pitch axis on its balancer; the scenario's checks assert that
it does reach those regimes."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import plant_kernel_loop
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control import kernel
from bam_experiments.sweep import GRID, apply_cell
from bam_sim.backend import SimBackend
from bam_sim.operator import TargetTrajectory
from bam_sim.plant_kernel import (
    SimKernelUnsupportedError,
    sim_kernel_params,
    sim_kernel_state,
    sim_load_kernel_state,
)

DT = 0.001
N = 3000


def _sim(label: str) -> Any:
    """config/sim.yaml with the sweep cell ``label`` applied, or a variant of it."""
    from bam_experiments.protocols import load_config

    cfg = load_config()
    cells = {c.label: c for c in GRID}
    if label in cells:
        return apply_cell(cfg, cells[label]).sim
    sim = cfg.sim
    if label == "linear chirp, 5 plays, 4 substeps":
        plant = sim.plant
        brake = dataclasses.replace(plant.brake, hysteresis_plays=5)
        plant = dataclasses.replace(plant, brake=brake, max_substep_s=0.00025)
        traj = dataclasses.replace(
            sim.trajectory, axis="linear", amplitude=0.2, frequency_hz=0.5, sweep_to_hz=1.5
        )
        return dataclasses.replace(sim, plant=plant, trajectory=traj)
    raise KeyError(label)


VARIANTS = (
    "calibrated",
    "brake lag 30 ms",
    "hysteresis ×3.0",
    "friction ×1.3",
    "mass +25 %",
    "linear chirp, 5 plays, 4 substeps",
)


def _commands(n: int, seed: int) -> np.ndarray:
    """(n, 4): brake shaft torques (N·m) and motor torque (N·m) in segments of 300 periods."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    seg = (k // 300) % 10
    tri = 1.9 * (1.0 - np.abs((k % 300) / 150.0 - 1.0)) + 0.15 * np.sin(2 * np.pi * k / 37.0)
    fast = 1.9 * (1.0 - np.abs((k % 60) / 30.0 - 1.0))
    cmd = np.zeros((n, 4))
    for j in range(3):
        cmd[:, j] = np.select(
            [seg == 1, seg == 4, seg == 5, seg == 6, seg == 8],
            [
                tri,
                (0.0, 0.0, 0.45)[j],
                np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-0.2, 2.0, n)),
                1.8,
                fast,
            ],
            0.0,
        )
    cmd[:, 3] = np.select(
        [seg == 2, seg == 3, seg == 4, seg == 5, seg == 7],
        [
            0.2,
            -0.2,
            0.06 * np.sin(2 * np.pi * k / 250.0),
            rng.uniform(-0.2, 0.2, n),
            0.02,
        ],
        0.0,
    )
    nan_rows = (seg == 7) & (k % 7 == 0)
    cmd[nan_rows, 1] = np.nan  # the table gives the drag's current for NaN
    return cmd


def _python(backend: SimBackend, cmds: np.ndarray) -> tuple[np.ndarray, ...]:
    """The classes over ``cmds``: (out, rec, en) as plant_kernel_loop.replay records them."""
    n = len(cmds)
    out, rec, en = np.zeros((n, 14)), np.zeros((n, 9)), np.zeros((n, 10))
    plant = backend.plant
    for k in range(n):
        backend.apply(cmds[k].tolist())
        backend.advance(DT)
        raw = backend.read()
        out[k] = [*raw.position, *raw.force, *raw.torque, float(raw.ft_saturated), *raw.currents]
        rec[k] = [*plant.q_list(), *plant.qd_list(), *backend.last_hand_list()]
        e = plant.energy()
        en[k] = (
            e.kinetic_J,
            e.work_motor_J,
            e.work_brakes_J,
            e.work_friction_J,
            e.work_gravity_J,
            e.work_hand_J,
            e.work_end_stops_J,
            e.work_numerical_J,
            e.work_balance_J,
            e.balance_potential_J + e.stop_potential_J,
        )
    return out, rec, en


def _kernel(backend: SimBackend, cmds: np.ndarray) -> tuple[np.ndarray, ...]:
    """The compiled (or, under BAM_ENGINE=python, interpreted) replay over ``cmds``; the final
    state loaded back into ``backend``."""
    n = len(cmds)
    out, rec, en = np.zeros((n, 14)), np.zeros((n, 9)), np.zeros((n, 10))
    P = sim_kernel_params(backend)
    S = sim_kernel_state(backend, n, DT)
    S = kernel.compiled(plant_kernel_loop.replay)(P, S, cmds, DT, out, rec, en)
    sim_load_kernel_state(backend, S)
    return out, rec, en


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _assert_identical(got: tuple[np.ndarray, ...], want: tuple[np.ndarray, ...]) -> None:
    for name, g, w in zip(("readings", "records", "energy"), got, want, strict=True):
        bad = np.argwhere(_bits(g) != _bits(w))
        first = tuple(bad[0]) if len(bad) else ()
        assert len(bad) == 0, f"{name}: {len(bad)} differ, first {first}: {g[first]} != {w[first]}"


def _objects(b: SimBackend) -> dict[str, Any]:
    """Everything of ``b`` a later period reads (the objects' state, caches and streams)."""
    p, br, nz, ft, op = b.plant, b.plant._brakes, b.plant._noise, b.plant._ft, b.operator
    return {
        "substep_state": p.substep_state(),
        "t": p._t,
        "fh": p._fh,
        "step_cache": (p._step_dt, p._step_nh, p._motor_h, p._motor_alpha),
        "brakes": (br.currents_A, br.targets_nm, br.levels_nm, br._plays, br._alpha_h, br._alpha),
        "noise": (nz.value, nz._buf, nz._idx, nz._dt, nz._a, nz._b, nz._rng.bit_generator.state),
        "ft": (ft._noise, ft._i, ft._rng.bit_generator.state),
        "tremor": (op._tremor, op._rng.bit_generator.state),
        "backend": (b._cmd, b.last_hand_list()),
    }


def _assert_same_objects(a: SimBackend, b: SimBackend) -> None:
    oa, ob = _objects(a), _objects(b)
    for key in oa:
        assert oa[key] == ob[key], key


def _scenario_checks(
    cmds: np.ndarray, ref: tuple[np.ndarray, ...], sim: Any, operator_enabled: bool
) -> None:
    """The commands reach the regimes the module docstring names (the operator moves the pitch
    axis on its balancer, or r; without the operator the motor drives r into its stops)."""
    out, rec, en = ref
    if operator_enabled:
        if sim.trajectory.axis == "pitch":
            assert np.any(rec[:, 4] != 0.0) and np.any(en[:, 8] != 0.0), "pitch balancer idle"
        else:
            assert np.any(rec[:, 5] != 0.0), "the operator never moved r"
        assert np.any(rec[:, 6:] != 0.0), "no hand force"
        return
    r, vr = rec[:, 2], rec[:, 5]
    assert np.any(en[:, 6] != 0.0), "no end-stop work"
    assert r.max() > sim.plant.q_max[2] or r.min() < sim.plant.q_min[2], "no end stop reached"
    held = (cmds[:, 2] > 0.4) & (np.abs(cmds[:, 3]) > 0.0)
    assert np.any(held & (vr == 0.0)) and np.any(held & (vr != 0.0)), "no stick and slip"
    assert np.any(out[:, 12] > 0.3) and np.any(np.diff(out[:, 12]) < 0.0), "no brake reversal"
    assert np.any(np.abs(cmds[:, 3]) > sim.plant.motor.torque_limit_nm), "motor not saturated"


@pytest.mark.slow
@pytest.mark.parametrize("label", VARIANTS)
@pytest.mark.parametrize("operator_enabled", [True, False])
def test_compiled_sim_period_equals_the_backend(label: str, operator_enabled: bool) -> None:
    if kernel.engine() != "numba":
        pytest.skip("numba is not importable")
    sim = _sim(label)
    cmds = _commands(N, seed=7)
    a = SimBackend(sim, 11, operator_enabled=operator_enabled)
    b = SimBackend(sim, 11, operator_enabled=operator_enabled)
    ref = _python(a, cmds)
    _scenario_checks(cmds, ref, sim, operator_enabled)
    _assert_identical(_kernel(b, cmds), ref)
    _assert_same_objects(a, b)
    more = _commands(700, seed=8)  # both go on through the classes: the streams continue alike
    _assert_identical(_python(b, more), _python(a, more))
    _assert_same_objects(a, b)


@pytest.mark.slow
def test_interpreted_engine_gives_the_same_numbers(monkeypatch) -> None:
    monkeypatch.setenv(kernel.ENGINE_ENV, "python")
    assert kernel.compiled(plant_kernel_loop.replay) is plant_kernel_loop.replay
    sim = _sim("linear chirp, 5 plays, 4 substeps")
    cmds = _commands(N, seed=3)
    for enabled in (True, False):
        a = SimBackend(sim, 5, operator_enabled=enabled)
        b = SimBackend(sim, 5, operator_enabled=enabled)
        ref = _python(a, cmds)
        _assert_identical(_kernel(b, cmds), ref)
        _assert_same_objects(a, b)


@pytest.mark.slow
def test_runs_split_across_kernel_calls_and_python_periods_agree() -> None:
    """Kernel, Python, kernel again on one backend = the Python run of the whole command list."""
    sim = _sim("hysteresis ×2.0")
    cmds = _commands(N, seed=21)
    a, b = SimBackend(sim, 2), SimBackend(sim, 2)
    ref = _python(a, cmds)
    parts = (
        _kernel(b, cmds[:1000]),
        _python(b, cmds[1000:1500]),
        _kernel(b, cmds[1500:1501]),
        _kernel(b, cmds[1501:]),
    )
    got = tuple(np.concatenate([p[i] for p in parts]) for i in range(3))
    _assert_identical(got, ref)
    _assert_same_objects(a, b)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    cmd_seed=st.integers(0, 1000),
    plays=st.integers(1, 6),
    hysteresis_a=st.floats(0.0, 0.1),
    lag_s=st.floats(0.015, 0.03),
    substep_s=st.sampled_from([0.001, 0.0005, 0.0003]),
    enabled=st.booleans(),
)
def test_kernel_equals_backend_for_any_seed_and_brake(
    seed: int,
    cmd_seed: int,
    plays: int,
    hysteresis_a: float,
    lag_s: float,
    substep_s: float,
    enabled: bool,
) -> None:
    """The differential invariant over seeds, commands and brake/integration parameters."""
    sim = _sim("calibrated")
    brake = dataclasses.replace(
        sim.plant.brake, hysteresis_plays=plays, hysteresis_A=hysteresis_a, time_constant_s=lag_s
    )
    plant = dataclasses.replace(sim.plant, brake=brake, max_substep_s=substep_s)
    sim = dataclasses.replace(sim, plant=plant)
    cmds = _commands(600, seed=cmd_seed)
    a = SimBackend(sim, seed, operator_enabled=enabled)
    b = SimBackend(sim, seed, operator_enabled=enabled)
    ref = _python(a, cmds)
    _assert_identical(_kernel(b, cmds), ref)
    _assert_same_objects(a, b)


def test_a_period_beyond_the_predrawn_numbers_or_refused_returns_nan(monkeypatch) -> None:
    """No numbers pre-drawn for it, a non-finite motor command or dt: NaN encoders, the state
    returned as it was; a valid period of the same state reads finite."""
    monkeypatch.setenv(kernel.ENGINE_ENV, "python")
    from bam_sim.plant_kernel import sim_period

    b = SimBackend(_sim("calibrated"), 4)
    P = sim_kernel_params(b)
    S = sim_kernel_state(b, 0, DT)  # the F/T noise's first block is not drawn
    out = sim_period(P, S, 0.5, 0.0, 0.2, 0.01, DT)
    assert all(math.isnan(x) for x in out[1:4]) and out[0] is S
    S = sim_kernel_state(b, 1, DT)
    for args in ((0.0, 0.0, 0.0, math.nan, DT), (0.0, 0.0, 0.0, math.inf, DT), (0.0,) * 5):
        out = sim_period(P, S, *args)
        assert all(math.isnan(x) for x in out[1:4]) and out[0] is S, args
    out = sim_period(P, S, 0.5, 0.0, 0.2, 0.01, DT)
    assert all(math.isfinite(x) for x in out[1:4])
    assert all(math.isnan(x) for x in sim_period(P, out[0], 0.5, 0.0, 0.2, 0.01, math.inf)[1:4])


@pytest.mark.slow
def test_a_pending_predraw_is_undone_by_loading_or_by_the_next_state(monkeypatch) -> None:
    """Loading the state sim_kernel_state returned, or asking for a state again, leaves the
    objects as a backend that never pre-drew: the periods then run alike."""
    monkeypatch.setenv(kernel.ENGINE_ENV, "python")
    sim = _sim("calibrated")
    cmds = _commands(400, seed=5)
    a, b, c = SimBackend(sim, 9), SimBackend(sim, 9), SimBackend(sim, 9)
    sim_load_kernel_state(b, sim_kernel_state(b, 5000, DT))
    _assert_same_objects(a, b)
    sim_kernel_state(c, 5000, DT)
    sim_kernel_state(c, 7000, DT)  # undoes the first pre-draw, then draws again
    ref = _python(a, cmds)
    _assert_identical(_python(b, cmds), ref)
    _assert_identical(_kernel(c, cmds), ref)
    _assert_same_objects(a, c)


def test_outside_the_batch_conditions_the_kernel_refuses() -> None:
    b = SimBackend(_sim("calibrated"), 1)
    b.hand_force_override = np.zeros(3)
    with pytest.raises(SimKernelUnsupportedError, match="override"):
        sim_kernel_params(b)
    b.hand_force_override = None
    b.trajectory.switch(TargetTrajectory(b.params.trajectory), 2.0)
    with pytest.raises(SimKernelUnsupportedError, match="switches"):
        sim_kernel_state(b, 10, DT)
    c = SimBackend(_sim("calibrated"), 1)
    c.follow_target({"axis": "linear"}, 0, 0)
    with pytest.raises(SimKernelUnsupportedError, match="pending"):
        sim_kernel_params(c)
    assert isinstance(SimKernelUnsupportedError("x"), ValueError)
