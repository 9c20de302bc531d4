"""bam_msgs_py.health: the execution-time statistic every status reports."""

from __future__ import annotations

import pytest

from bam_msgs_py.health import ExecStats

MS = 1_000_000


def test_exec_stats_percentiles_in_microseconds():
    s = ExecStats(window=4)
    assert s.snapshot("x") == {"x_p50_us": 0.0, "x_p99_us": 0.0, "x_max_us": 0.0, "x_mean_us": 0.0}
    for ns in (1000, 2000, 3000, 4000, 100_000):  # the ring keeps the last 4
        s.record(ns)
    snap = s.snapshot()
    assert snap["exec_max_us"] == 100.0 and snap["exec_mean_us"] == pytest.approx(27.25)
