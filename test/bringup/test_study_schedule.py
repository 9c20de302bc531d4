"""The study runner's scheduling of a trial at a device-time instant (no graph: an operator that
records the parameter requests and whose device time moves on with each one)."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest

from bam_bringup.study_runner import LEAD_S, SCHEDULE_ATTEMPTS, StudyOptions, _Runner
from bam_experiments.study import Progress, load_study, plan
from bam_msgs_py.names import NodeNames

REPO = Path(__file__).resolve().parents[2]


class SlowGraph:
    """Device time advances ``per_request_s`` per parameter request (a loaded machine)."""

    def __init__(self, per_request_s: list[float]) -> None:
        self.stamp_ns: int | None = 10**12
        self.per_request_s = per_request_s
        self.requests: list[tuple[str, dict[str, Any]]] = []

    def wait_for(self, predicate, what: str, timeout_s: float, stop) -> None:
        assert predicate(), what

    def set_parameters(self, node: str, values: dict[str, Any]) -> None:
        self.requests.append((node, dict(values)))
        delay = self.per_request_s.pop(0) if self.per_request_s else 0.0
        assert self.stamp_ns is not None
        self.stamp_ns += round(delay * 1e9)


def _runner(graph: SlowGraph, tmp_path: Path) -> tuple[_Runner, Any]:
    study = load_study(REPO / "config/studies/paper.yaml")
    trials = plan(study)
    runner = _Runner(
        study,
        StudyOptions(out=tmp_path),
        graph,  # type: ignore[arg-type]
        None,  # type: ignore[arg-type]
        [],
        threading.Event(),
        Progress.start(study, trials),
    )
    return runner, trials[2]  # viscous pitch off: a VE, the task and the controller


def test_a_trial_is_scheduled_ahead_once_on_a_quick_graph(tmp_path: Path) -> None:
    graph = SlowGraph([])
    runner, trial = _runner(graph, tmp_path)
    start = runner._schedule(trial)
    assert start == 10**12 + round(LEAD_S * 1e9)
    assert [n for n, _ in graph.requests] == [
        NodeNames.virtual_env("viscous"),
        NodeNames.TASK,
        NodeNames.CONTROLLER,
    ]
    ctrl = graph.requests[-1][1]
    assert ctrl["mode_switch_after_s"] == ctrl["restart_after_s"] == start * 1e-9


def test_an_instant_passed_before_the_nodes_had_it_is_scheduled_again_further_ahead(
    tmp_path: Path,
) -> None:
    """Real time on a loaded machine: the three requests took 0.6 s of device time, more than the
    0.5 s lead; the second attempt, 1 s ahead, is in time, and every node has its instant."""
    graph = SlowGraph([0.2, 0.2, 0.2])
    runner, trial = _runner(graph, tmp_path)
    start = runner._schedule(trial)
    assert len(graph.requests) == 6
    assert start == 10**12 + round(0.6e9) + round(2 * LEAD_S * 1e9)
    ve, task, ctrl = (v for _, v in graph.requests[3:])
    assert ve["time_origin_s"] == task["switch_after_s"] == ctrl["restart_after_s"] == start * 1e-9


def test_a_graph_too_slow_for_every_attempt_ends_the_run_with_the_reason(tmp_path: Path) -> None:
    graph = SlowGraph([100.0] * 3 * SCHEDULE_ATTEMPTS)
    runner, trial = _runner(graph, tmp_path)
    with pytest.raises(RuntimeError, match="each instant had passed"):
        runner._schedule(trial)
    assert len(graph.requests) == 3 * SCHEDULE_ATTEMPTS
