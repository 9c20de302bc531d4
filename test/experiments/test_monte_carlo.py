"""bam sweep --monte-carlo: the ranges follow the grid, the draws are pure and within them, and
a tiny run is deterministic under its seed and reports what it says (short trials)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_experiments.cli import main
from bam_experiments.monte_carlo import (
    deviation_ranges,
    draw_plants,
    run_monte_carlo,
    summarize,
)
from bam_experiments.sweep import GRID, Cell, apply_cell

RANGES = deviation_ranges(GRID)


def test_the_ranges_are_the_grids_cells_and_the_nominal_factor() -> None:
    by_group = {r.group: r for r in RANGES}
    assert set(by_group) == {c.group for c in GRID if c.changes}
    for r in RANGES:
        cells = [c for c in GRID if c.group == r.group]
        for j, (section, name, how, lo, hi) in enumerate(r.changes):
            values = [c.changes[j][3] for c in cells]
            assert all(c.changes[j][:3] == (section, name, how) for c in cells)
            if how == "min":
                assert lo == hi == values[0]  # the revolute cap, as the cells have it
            else:
                nominal = [1.0] if how == "×" else []
                assert (lo, hi) == (min(values + nominal), max(values + nominal))
    friction = by_group["friction"].changes
    assert [ch[2] for ch in friction] == ["×", "min", "×"]
    assert by_group["mass"].changes[0][3:] == (1.0, 1.25)  # one cell: nominal to the cell


def test_a_wider_cell_widens_its_range() -> None:
    grid = (
        Cell("calibrated", "nominal"),
        Cell("lag 15", "lag", (("brake", "time_constant_s", "=", 0.015),)),
        Cell("lag 30", "lag", (("brake", "time_constant_s", "=", 0.03),)),
        Cell("hyst ×3", "hysteresis", (("brake", "hysteresis_A", "×", 3.0),)),
    )
    lag, hyst = deviation_ranges(grid)
    assert lag.changes == (("brake", "time_constant_s", "=", 0.015, 0.03),)
    assert hyst.changes == (("brake", "hysteresis_A", "×", 1.0, 3.0),)
    with pytest.raises(ValueError, match="do not change the same fields"):
        deviation_ranges((*grid, Cell("odd", "lag", (("brake", "hysteresis_A", "×", 2.0),))))


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 6), seed=st.integers(0, 2**32))
def test_draws_are_pure_within_the_ranges_and_every_deviation_at_once(n: int, seed: int) -> None:
    plants = draw_plants(n, seed, RANGES)
    assert plants == draw_plants(n, seed, RANGES)
    assert [c.label for c, _ in plants] == [f"mc {k}" for k in range(1, n + 1)]
    ranges = [ch for r in RANGES for ch in r.changes]
    for cell, draws in plants:
        assert set(draws) == {r.group for r in RANGES}
        assert all(0.0 <= u < 1.0 for u in draws.values())
        assert len(cell.changes) == len(ranges)
        for (s, f, how, v), (s2, f2, how2, lo, hi) in zip(cell.changes, ranges, strict=True):
            assert (s, f, how) == (s2, f2, how2)
            assert v == lo if how == "min" else lo <= v <= hi
    # plant k is the same whatever the number drawn
    assert plants == draw_plants(n + 2, seed, RANGES)[:n]


def test_another_seed_draws_other_plants_and_they_apply(cfg) -> None:
    a, b = draw_plants(3, 0, RANGES), draw_plants(3, 1, RANGES)
    assert all(ca.changes != cb.changes for (ca, _), (cb, _) in zip(a, b, strict=True))
    plant = apply_cell(cfg, a[0][0]).sim.plant
    lag = next(v for s, f, _, v in a[0][0].changes if f == "time_constant_s")
    assert plant.brake.time_constant_s == lag
    assert plant.coulomb_friction[1] < 2.0  # the revolute cap holds in every plant
    with pytest.raises(ValueError):
        draw_plants(1, -1, RANGES)


def _without_wall(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in ("wall_s", "workers")}


@pytest.mark.slow
def test_a_tiny_monte_carlo_is_deterministic_and_reports_every_plant(cfg, tmp_path: Path) -> None:
    result = run_monte_carlo(cfg, 2, seed=5, duration_s=5.0, workers=2)
    argv = ["sweep", "--monte-carlo", "2", "--seed", "5", "--duration", "5", "--workers", "2"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "mc.json").read_text())
    # the same plants and numbers from the command as from the call
    from bam_experiments.jsonable import json_ready

    assert _without_wall(doc) == _without_wall(
        json.loads(json.dumps(json_ready(summarize(result))))
    )
    assert doc["plants_n"] == 2 and [p["label"] for p in doc["plants"]] == ["mc 1", "mc 2"]
    assert len(doc["criteria"]) == 10
    for crit in doc["criteria"]:
        s = doc["summary"][crit]
        col = [p["ratios"][crit] for p in doc["plants"]]
        assert s["on_better"] == sum(v < 1.0 for v in col)
        assert s["worst"][0]["ratio"] == max(col)
        devs = s["worst"][0]["deviations"]
        assert [abs(d["ln_from_nominal"]) for d in devs] == sorted(
            (abs(d["ln_from_nominal"]) for d in devs), reverse=True
        )
        assert all(r is None for r in s["correlation_ln_ratio"].values())  # 2 plants: none
    excess = [p["port_excess_J"] for p in doc["plants"]]
    assert all(math.isfinite(e) for e in excess)
    assert doc["non_passive"] == sum(e > doc["passive_tol_J"] for e in excess)
    text = (tmp_path / "mc.md").read_text()
    assert "| rms viscous pitch |" in text and "| mc 1 |" in text and "Passive at the user" in text
