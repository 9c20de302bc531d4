"""``bam wall``: the release rules side by side on the same wall, files and table."""

from __future__ import annotations

import json

import pytest

from bam_experiments.cli import main

pytestmark = pytest.mark.slow


def test_wall_command_compares_rules_and_writes_files(tmp_path, capsys) -> None:
    out = tmp_path / "wall"
    assert (
        main(["wall", "--rules", "paper", "none", "--duration", "2.5", "--out", str(out), "--json"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["metrics"]) == {"paper", "none"}
    paper, none = doc["metrics"]["paper"], doc["metrics"]["none"]
    assert paper["peak_force_n"] > 30.0 and paper["penetration_m"] > 0.0
    # without free mode the user must overpower the brake to leave: a larger pull, later
    assert none["release_force_n"] > paper["release_force_n"]
    assert none["switches_per_s"] == 0.0
    for name in ("wall.json", "wall.md", "wall.png"):
        assert (out / name).stat().st_size > 0
    assert "| paper |" in (out / "wall.md").read_text()


def test_wall_command_refuses_bad_arguments(capsys) -> None:
    assert main(["wall", "--r", "3.0"]) == 2
    assert "--r" in capsys.readouterr().err
