"""Bags of batch-simulated trials, shared by the analysis tests (module-scoped: simulated once)."""

from __future__ import annotations

import pytest

from bam_control.interaction_controller import InteractionController
from bam_experiments.closed_loop import run_closed_loop
from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
from bam_experiments.sim_bag import write_trace_bag

SEED = 7
SETTLE = 1.0
AXIS = "pitch"
VE_PARAMS = {"bam_ve_viscous": {"damping_ns_per_m": [0.0, 44.0, 0.0], "frame": "joint"}}


@pytest.fixture(scope="session")
def cfg():
    return load_config()


@pytest.fixture(scope="session")
def viscous_traces(cfg):
    """(off, on) traces of the viscous pitch trial, 4 s each, same seed."""
    sim = _trial_sim(cfg, "viscous", AXIS)
    ve = _trial_ve(cfg, "viscous", AXIS)
    out = {}
    for mode in ("off", "on"):
        ctl = InteractionController(cfg.controller.with_changes(mode=mode))
        out[mode] = run_closed_loop(sim, 4.0, SEED, ve=ve, controller=ctl)
    return out


@pytest.fixture(scope="session")
def viscous_bag(viscous_traces, tmp_path_factory):
    """One bag: the off trial, then the on trial (controller state in /diagnostics)."""
    path = tmp_path_factory.mktemp("bags") / "viscous"
    summary = write_trace_bag(
        [(viscous_traces["off"], "off"), (viscous_traces["on"], "on")], path, parameters=VE_PARAMS
    )
    assert summary.complete
    return path


@pytest.fixture(scope="session")
def friction_trace(cfg):
    """The Table I trial (actuators off, no VE), 12 s."""
    return run_closed_loop(_trial_sim(cfg, "friction", "linear"), 12.0, SEED)


@pytest.fixture(scope="session")
def friction_bag(friction_trace, tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "friction"
    write_trace_bag(
        friction_trace,
        path,
        mode=None,
        parameters={"bam_controller": {"mass_kg": 3.56, "gravity_mps2": 9.81}},
    )
    return path
