"""bam_msgs_py.config_edit: values and their comments change, nothing else does."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from bam_msgs_py.config_edit import flow, set_values
from bam_msgs_py.settings import SettingsError

TEXT = """# header comment
plant:
  mass: 3.56                 # kg; paper 2.2
  brake:
    scale: [1.0, 1.0, 1.0]   # per unit
    name: "b15"              # a string
  note: {a: 1}               # flow mapping, left alone
other:
  mass: 9.0                  # same key, other section
"""


def test_values_and_comments_change_in_place(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text(TEXT)
    set_values(
        p,
        {"plant.mass": 4.25, "plant.brake.scale": (0.5, 0.5, 0.1)},
        {"plant.mass": "kg; fitted (bam calibrate)"},
    )
    lines = p.read_text().splitlines()
    assert lines[2] == "  mass: 4.25                 # kg; fitted (bam calibrate)"
    assert lines[4] == "    scale: [0.5, 0.5, 0.1]   # per unit"
    assert [
        a for a, b in zip(TEXT.splitlines(), lines, strict=True) if a != b
    ] == TEXT.splitlines()[2:5:2]
    doc = yaml.safe_load(p.read_text())
    assert doc["other"]["mass"] == 9.0 and doc["plant"]["note"] == {"a": 1}


@pytest.mark.parametrize(
    ("values", "message"),
    [({"plant.missing": 1.0}, "not found"), ({"plant.brake": 1.0}, "is a section")],
)
def test_refusals(tmp_path: Path, values: dict, message: str) -> None:
    p = tmp_path / "c.yaml"
    p.write_text(TEXT)
    with pytest.raises(SettingsError, match=message):
        set_values(p, values)
    assert p.read_text() == TEXT  # nothing written


def test_flow() -> None:
    assert flow(0.1) == "0.1" and flow(True) == "true" and flow([1, 2.5]) == "[1, 2.5]"
    assert flow("b15") == "b15"
    with pytest.raises(ValueError):
        flow(float("nan"))
