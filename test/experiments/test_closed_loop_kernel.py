"""The batch engine's whole-run kernel against the Python loop: the same Trace, bit for bit.

Over a matrix of controllers (none, mode off, the paper's law, the default stages, the open-loop
fallback on) × VEs (viscous, coulomb, wall, none) × seeds × sweep cells, the compiled kernel and
the kernel interpreted (``BAM_ENGINE=python``) give every array, counter and guard field of the
Python loop's Trace, and leave the controller as the Python loop leaves it. run_closed_loop
dispatches to the kernel, and falls back to the Python loop for what the kernel does not express;
a second process finds the compiled kernel in numba's cache.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from bam_control.controller_kernel import controller_kernel_state
from bam_control.interaction_controller import InteractionController
from bam_control.kernel import ENGINE_ENV, engine
from bam_control.params import ControllerParams
from bam_experiments import closed_loop_kernel
from bam_experiments.closed_loop import Trace, _run_python_loop, run_closed_loop
from bam_experiments.closed_loop_kernel import energy_rows, run_closed_loop_kernel
from bam_experiments.protocols import _trial_sim, load_config
from bam_experiments.sweep import GRID, apply_cell
from bam_virtual_env.base import VirtualEnvironment
from bam_virtual_env.registry import make_ve

DURATION_S = 1.0

CONTROLLERS: dict[str, ControllerParams | None] = {
    "none": None,
    "off": ControllerParams(mode="off"),
    "paper": ControllerParams.paper(),
    "default": ControllerParams(),
    "fallback": ControllerParams(fallback_tau_s=(0.2, 0.2, 0.2)),
}
VES: dict[str, tuple[str, dict[str, Any]] | None] = {
    "viscous": ("viscous", {}),
    "coulomb": ("coulomb", {}),
    "wall": (
        "wall",
        {"shape": "box", "box_min_m": [-0.3, -0.4, -0.2], "box_max_m": [0.66, 0.4, 0.3]},
    ),
    "none": None,
}
CELLS = [
    c
    for c in GRID
    if c.label
    in ("calibrated", "brake lag 25 ms", "friction ×1.3", "F/T noise ×2", "hysteresis ×3.0")
]
CASES = [
    (ctl, ve, seed, CELLS[i % len(CELLS)].label)
    for i, (ctl, ve, seed) in enumerate((c, v, s) for c in CONTROLLERS for v in VES for s in (0, 3))
]


def _setup(ctl: str, ve: str, cell_label: str) -> tuple[Any, Any, Any]:
    cfg = apply_cell(load_config(), next(c for c in GRID if c.label == cell_label))
    sim = _trial_sim(cfg, "coulomb" if ve == "coulomb" else "viscous", "pitch")
    spec = VES[ve]
    v = make_ve(*spec) if spec is not None else None
    params = CONTROLLERS[ctl]
    c = InteractionController(params) if params is not None else None
    return sim, v, c


def _bits(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, tuple | list):
        return tuple(_bits(y) for y in x)
    if isinstance(x, float):
        return np.float64(x).tobytes()
    return x


def assert_same_trace(a: Trace, b: Trace) -> None:
    """Every array of the two traces bit for bit (dtype and shape too), counters, guard."""
    for f in dataclasses.fields(Trace):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            assert x.tobytes() == y.tobytes(), f"{f.name} differs"
        elif dataclasses.is_dataclass(x):
            assert _bits(dataclasses.astuple(x)) == _bits(dataclasses.astuple(y)), f.name  # type: ignore[arg-type]
        else:
            assert x == y, f.name


def _python(sim: Any, seed: int, ve: Any, c: Any) -> Trace:
    return _run_python_loop(sim, DURATION_S, seed, ve, c, None, 10, True, None)


@pytest.mark.skipif(engine() != "numba", reason="numba is not installed")
@pytest.mark.parametrize(("ctl", "ve", "seed", "cell"), CASES)
def test_compiled_kernel_gives_the_python_loops_trace(
    ctl: str, ve: str, seed: int, cell: str
) -> None:
    sim, v, c_ref = _setup(ctl, ve, cell)
    _, _, c_k = _setup(ctl, ve, cell)
    want = _python(sim, seed, v, c_ref)
    got = run_closed_loop_kernel(sim, DURATION_S, seed, v, c_k)
    assert got is not None
    assert_same_trace(want, got)
    if c_ref is not None:  # the controller left as the Python loop leaves it
        assert _bits(controller_kernel_state(c_k)) == _bits(controller_kernel_state(c_ref))
    assert want.counters["cycles"] == round(DURATION_S * 1000)
    assert want.guard is not None and want.guard.cycles == round(DURATION_S * 1000)


@pytest.mark.parametrize(
    ("ctl", "ve", "seed", "cell"),
    [
        ("none", "none", 1, "calibrated"),
        ("default", "viscous", 2, "brake lag 25 ms"),
        ("fallback", "coulomb", 0, "friction ×1.3"),
        ("paper", "wall", 5, "calibrated"),
    ],
)
def test_interpreted_kernel_gives_the_python_loops_trace(
    ctl: str, ve: str, seed: int, cell: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """BAM_ENGINE=python: the kernel's loop runs interpreted, on the same laws."""
    monkeypatch.setenv(ENGINE_ENV, "python")
    sim, v, c_ref = _setup(ctl, ve, cell)
    _, _, c_k = _setup(ctl, ve, cell)
    want = _run_python_loop(sim, 0.3, seed, v, c_ref, None, 7, True, None)
    got = run_closed_loop_kernel(sim, 0.3, seed, v, c_k, energy_every=7)
    assert got is not None
    assert_same_trace(want, got)


@pytest.mark.skipif(engine() != "numba", reason="numba is not installed")
def test_run_closed_loop_dispatches_and_reports_progress(monkeypatch: pytest.MonkeyPatch) -> None:
    """With numba, run_closed_loop is the kernel (called in chunks, progress between them);
    BAM_ENGINE=python is the Python loop; both the same Trace."""
    sim, v, c = _setup("default", "viscous", "calibrated")
    calls: list[Any] = []
    real = closed_loop_kernel.run_closed_loop_kernel

    def spy(*args: Any, **kwargs: Any) -> Trace | None:
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(closed_loop_kernel, "run_closed_loop_kernel", spy)
    seen: list[float] = []
    fast = run_closed_loop(sim, DURATION_S, 4, v, c, progress=seen.append)
    assert len(calls) == 1
    assert seen[-1] == 1.0 and len(seen) >= 10 and seen == sorted(seen)
    monkeypatch.setenv(ENGINE_ENV, "python")
    _, _, c2 = _setup("default", "viscous", "calibrated")
    slow = run_closed_loop(sim, DURATION_S, 4, v, c2)
    assert len(calls) == 1  # the Python loop, not the kernel
    assert_same_trace(slow, fast)


def test_a_custom_ve_runs_the_python_loop() -> None:
    """A VE the kernel does not render: run_closed_loop_kernel declines, run_closed_loop runs
    the Python loop (the same numbers as ever)."""

    class Spring(VirtualEnvironment):
        kind = "spring"

        def force_xyz(self, t: float, q: Any, qd: Any) -> tuple[float, float, float]:
            return -10.0 * qd[0], 0.0, 0.0

    sim, _, c = _setup("default", "none", "calibrated")
    assert run_closed_loop_kernel(sim, 0.2, 0, Spring(), c) is None
    _, _, c1 = _setup("default", "none", "calibrated")
    _, _, c2 = _setup("default", "none", "calibrated")
    assert_same_trace(
        run_closed_loop(sim, 0.2, 0, Spring(), c1),
        _run_python_loop(sim, 0.2, 0, Spring(), c2, None, 10, True, None),
    )


@pytest.mark.parametrize(
    ("n", "every"), [(2, 10), (10, 10), (11, 10), (1000, 10), (1001, 7), (5, 1)]
)
def test_energy_rows_count_what_the_loop_records(n: int, every: int) -> None:
    assert energy_rows(n, every) == sum(1 for k in range(n) if k % every == 0 or k == n - 1)


_SECOND = """
import json, sys
from bam_control import kernel
from bam_experiments.closed_loop_kernel import run_closed_loop_kernel
from bam_experiments.protocols import _trial_sim, load_config
from bam_control.interaction_controller import InteractionController
from bam_control.params import ControllerParams
from bam_virtual_env.registry import make_ve
sim = _trial_sim(load_config(), "viscous", "pitch")
trace = run_closed_loop_kernel(sim, 0.05, 0, make_ve("viscous", {}),
                               InteractionController(ControllerParams()))
k = kernel._kernels["bam_experiments.closed_loop_kernel.closed_loop_periods"]
print(json.dumps({"ran": trace is not None, "hits": sum(k.stats.cache_hits.values()),
                  "misses": sum(k.stats.cache_misses.values())}))
"""


@pytest.mark.skipif(engine() != "numba", reason="numba is not installed")
def test_a_second_process_loads_the_compiled_kernel_from_the_cache() -> None:
    """kernel.compiled's cache, keyed by the laws' sources: compiled once (here or earlier), the
    kernel is loaded, not compiled, by the next process."""
    sim, v, c = _setup("default", "viscous", "calibrated")
    assert run_closed_loop_kernel(sim, 0.05, 0, v, c) is not None  # compiled (or loaded) here
    env = {k: x for k, x in os.environ.items() if k != ENGINE_ENV}
    out = subprocess.run(
        [sys.executable, "-c", _SECOND], capture_output=True, text=True, env=env, check=True
    )
    import json

    stats = json.loads(out.stdout.strip().splitlines()[-1])
    assert stats == {"ran": True, "hits": 1, "misses": 0}


def test_the_kernel_stops_where_the_plant_refuses_a_period() -> None:
    """A period the plant kernel refuses (here: its pre-drawn noise runs out) gives NaN
    encoders; the kernel stops there and says so (None), for the caller to run the Python loop."""
    from bam_driver.driver_core import DriverCore
    from bam_driver.driver_params import DriverParams
    from bam_experiments.closed_loop_kernel import kernel_plan, run_kernel_plan
    from bam_sim.backend import SimBackend
    from bam_sim.plant_kernel import sim_kernel_state

    sim, v, c = _setup("default", "viscous", "calibrated")
    backend = SimBackend(sim, 0)
    core = DriverCore(backend, DriverParams())
    plan = kernel_plan(backend, core, v, c, 6000, 10)
    assert plan is not None
    assert run_kernel_plan(dataclasses.replace(plan)) is not None
    backend = SimBackend(sim, 0)
    core = DriverCore(backend, DriverParams())
    short = kernel_plan(backend, core, v, InteractionController(ControllerParams()), 6000, 10)
    assert short is not None
    short.ss = sim_kernel_state(backend, 40, core.params.dt_s)  # noise for 40 periods (a block)
    assert run_kernel_plan(short) is None
