"""bam sweep: the deviations it applies, passivity from the ledger, determinism whatever the
number of workers, the outputs and the command line (short trials)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bam_experiments.cli import main
from bam_experiments.closed_loop import Trace
from bam_experiments.sweep import (
    GRID,
    QUICK_GRID,
    Cell,
    apply_cell,
    port_excess_J,
    run_sweep,
    write_outputs,
)

pytestmark = pytest.mark.long  # make test starts this module first (test/conftest.py)


def _cell(label: str) -> Cell:
    return next(c for c in GRID if c.label == label)


def test_cells_deviate_from_the_calibrated_plant(cfg) -> None:
    p = cfg.sim.plant
    up = apply_cell(cfg, _cell("friction ×1.3")).sim.plant
    assert up.coulomb_friction[2] == pytest.approx(1.3 * p.coulomb_friction[2])
    assert up.coulomb_friction[1] == min(1.99, 1.3 * p.coulomb_friction[1])  # the paper's < 2 N·m
    assert up.viscous_friction == pytest.approx(tuple(1.3 * v for v in p.viscous_friction))
    drift = apply_cell(cfg, _cell("LUT drift -15 %")).sim.plant.brake
    assert drift.torque_scale == pytest.approx(tuple(0.85 * s for s in p.brake.torque_scale))
    assert apply_cell(cfg, _cell("brake lag 25 ms")).sim.plant.brake.time_constant_s == 0.025
    assert apply_cell(cfg, _cell("reaction delay 200 ms")).sim.operator.reaction_delay_s == 0.2
    heavy = apply_cell(cfg, _cell("mass +25 %")).sim.plant
    assert heavy.linear_mass_kg == pytest.approx(1.25 * p.linear_mass_kg)
    assert apply_cell(cfg, GRID[0]) == cfg  # the nominal cell is the calibrated plant
    assert {c.group for c in GRID} >= {
        "friction",
        "lag",
        "hysteresis",
        "lut",
        "mass",
        "ft_noise",
        "operator",
        "delay",
    }


def test_port_excess_is_the_motor_work_beyond_dissipation() -> None:
    col = {n: i for i, n in enumerate(Trace.ENERGY_COLUMNS)}
    rows = np.zeros((3, len(col)))
    rows[:, col["friction"]] = [0.0, -1.0, -2.0]
    rows[:, col["motor"]] = [0.0, 0.5, 1.5]
    assert port_excess_J(rows) == pytest.approx(0.0)  # never more than dissipated
    rows[2, col["motor"]] = 2.5
    assert port_excess_J(rows) == pytest.approx(0.5)
    rows[:, col["hand"]] = 100.0  # the user's work and gravity's are not the device's
    rows[:, col["gravity"]] = 100.0
    assert port_excess_J(rows) == pytest.approx(0.5)


@pytest.mark.slow
def test_same_tables_with_one_or_two_workers(cfg, tmp_path: Path) -> None:
    cells = [GRID[0], _cell("LUT drift -15 %")]
    a = run_sweep(cfg, cells, seed=2, duration_s=5.0, workers=1)
    b = run_sweep(cfg, cells, seed=2, duration_s=5.0, workers=2)
    assert a.metrics == b.metrics
    assert all(a.passive(i) for i in range(len(cells)))
    paths = write_outputs(b, tmp_path)
    doc = json.loads(paths["json"].read_text())
    assert [c["label"] for c in doc["cells"]] == [c.label for c in cells]
    assert len(doc["criteria"]) == 10  # RMS and ITAE on 4 trials, damping error on 2
    assert paths["png"].stat().st_size > 1000
    text = paths["md"].read_text()
    assert "| calibrated |" in text and "Cells where control on is not better than off" in text


@pytest.mark.slow
def test_cli_quick(tmp_path: Path, capsys) -> None:
    assert (
        main(["sweep", "--quick", "--duration", "5", "--workers", "2", "--out", str(tmp_path)]) == 0
    )
    out = capsys.readouterr().out
    assert f"{len(QUICK_GRID)} cells × 8 trials" in out
    assert (tmp_path / "sweep.png").exists() and (tmp_path / "sweep.json").exists()


@pytest.mark.slow
def test_the_default_controller_beats_the_open_loop_in_every_cell(cfg) -> None:
    """Issue #23's bar, on the README's seed: in every cell of the grid (the widened brake cells
    included) control on beats control off on every criterion, and every trial is passive at
    the user's port (the open-loop fallback's job in the hysteresis ×3 cell)."""
    result = run_sweep(cfg, GRID, seed=0, workers=2)
    assert result.failures() == []
    h3 = next(i for i, c in enumerate(result.cells) if c.label == "hysteresis ×3.0")
    assert max(result.comparisons(h3).values()) < 1.0
