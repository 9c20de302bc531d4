"""The batch commands' executors (bam_experiments.executors): the --executor values, the error
without Dask, and Dask distributed on loopback giving exactly the local processes' numbers."""

from __future__ import annotations

import argparse
import sys

import pytest

from bam_experiments import calibration as cal
from bam_experiments.cli import main
from bam_experiments.executors import DASK_PACKAGE, executor_spec, open_executor
from bam_experiments.sweep import QUICK_GRID, run_sweep


@pytest.mark.parametrize(
    "spec",
    ["processes", "dask-local", "dask://scheduler:8786", "dask://10.0.0.2:1", "dask://[::1]:8786"],
)
def test_executor_specs_accepted(spec: str) -> None:
    assert executor_spec(spec) == spec


@pytest.mark.parametrize(
    "spec", ["dask", "dask://scheduler", "dask://scheduler:0", "dask://host:70000", "tcp://h:1", ""]
)
def test_executor_specs_refused_with_the_forms(spec: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="dask://HOST:PORT"):
        executor_spec(spec)


def test_without_dask_the_error_names_the_pip_package(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    with (
        pytest.raises(ValueError, match=r"pip install 'dask\[distributed\]'"),
        open_executor("dask-local", 1),
    ):
        pass
    assert DASK_PACKAGE == "dask[distributed]"
    with open_executor("processes", 1) as pool:  # the default needs no Dask
        assert pool.submit(abs, -3).result() == 3


@pytest.mark.slow
def test_dask_local_gives_the_quick_sweep_tables_of_local_processes(cfg) -> None:
    """Two of the quick grid's cells (8 trials each, spread over the two workers either way):
    where a trial runs changes no number."""
    cells = QUICK_GRID[:2]
    local = run_sweep(cfg, cells, seed=1, duration_s=5.0, workers=2)
    done: list[float] = []
    dask = run_sweep(
        cfg,
        cells,
        seed=1,
        duration_s=5.0,
        workers=2,
        executor="dask-local",
        progress=done.append,
    )
    assert dask.metrics == local.metrics  # every float, exactly
    assert dask.executor == "dask-local" and done[-1] == 1.0
    assert [dask.comparisons(i) for i in range(2)] == [local.comparisons(i) for i in range(2)]


@pytest.mark.slow
def test_a_running_scheduler_gives_the_calibration_evaluations_of_local_processes(cfg) -> None:
    """dask://HOST:PORT: a scheduler and its workers started apart from the run (here a
    LocalCluster on 127.0.0.1), the calibration's evaluations (pool.map) on it."""
    distributed = pytest.importorskip("distributed")
    values = cal.current_values(cfg.sim.plant)
    sets = [values, {**values, "torque_scale_linear": 0.2}]
    trials = [("viscous", "pitch"), ("coulomb", "linear")]
    with open_executor("processes", 2) as pool:
        local = cal.evaluate(sets, trials, 3, 5.0, pool, cfg)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address.removeprefix("tcp://")
        with open_executor(f"dask://{address}") as pool:
            remote = cal.evaluate(sets, trials, 3, 5.0, pool, cfg)
    assert remote == local
    assert local[0][("coulomb", "linear")] != local[1][("coulomb", "linear")]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", "--executor", "dask"], "argument --executor: 'dask': expected processes"),
        (["calibrate", "--executor", "tcp://h:1"], "dask://HOST:PORT"),
        (["sweep", "--monte-carlo", "0"], "argument --monte-carlo: 0: at least 1 plant"),
        (["sweep", "--monte-carlo", "many"], "expected a whole number of plants"),
    ],
)
def test_bad_executor_or_plant_count_is_one_line_and_exit_2(argv, needle, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", "--quick", "--executor", "dask-local"], "pip install 'dask[distributed]'"),
        (["sweep", "--monte-carlo", "2", "--seed", "-1"], "needs a seed ≥ 0 (got -1)"),
    ],
)
def test_missing_dask_or_a_negative_seed_is_refused_before_any_trial(
    argv, needle, monkeypatch, capsys
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("bam sweep: error: ") and needle in err, err
