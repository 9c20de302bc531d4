"""One source per value: Table I's F̂c and the effective mass are written only where they belong
(the device description, the paper's tables, the simulator's truth, the guard's own copy), and
the guard's copy stays independent of the device description."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
VALUES = re.compile(r"(?<![\d.])(15\.81|3\.56)(?!\d)")
ALLOWED = {
    "config/device.yaml",  # the lab's estimates of its device: the one source
    "config/sim.yaml",  # the simulated plant's truth
    "config/guard.yaml",  # the passivity guard's intended independent copy
    "src/bam_control/bam_control/paper_tables.py",  # the paper, quoted
}
TEXT_SUFFIXES = {".py", ".yaml", ".yml", ".xml", ".cfg", ".toml", ".rviz", ".md", ".txt"}


def _files() -> list[Path]:
    out = []
    for top in ("src", "config"):
        for path in sorted((ROOT / top).rglob("*")):
            rel = path.relative_to(ROOT)
            skip = {"__pycache__", "build", "install"} & set(rel.parts)
            egg = any(p.endswith(".egg-info") for p in rel.parts)
            if path.is_file() and path.suffix in TEXT_SUFFIXES and not skip and not egg:
                out.append(path)
    return out


def test_table_one_and_the_mass_are_written_only_where_they_belong() -> None:
    files = _files()
    assert any(f.name == "params.py" for f in files)  # the scan sees the sources
    found = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for path in files
        if path.relative_to(ROOT).as_posix() not in ALLOWED
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if VALUES.search(line)
    ]
    assert not found, "literal Table I F̂c / mass outside their sources:\n" + "\n".join(found)


def test_the_pattern_finds_the_values_and_only_them() -> None:
    assert VALUES.search("fc: 15.81,") and VALUES.search("mass_kg=3.56)")
    assert not VALUES.search("13.56 115.81 3.565 0.356")


_PROBE = (
    "import json\n"
    "from bam_control.params import ControllerParams\n"
    "from bam_driver.passivity_guard import GuardParams\n"
    "c, g = ControllerParams(), GuardParams()\n"
    "print(json.dumps([c.fc_hat_n, c.mass_kg, g.fc_hat_n, g.mass_kg, g.kc_max]))\n"
)


def _probe(folder: Path) -> list[float]:
    env = {**os.environ, "BAM_CONFIG_DIR": str(folder)}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text, (path, old)
    path.write_text(text.replace(old, new), encoding="utf-8")


def test_the_guard_reads_its_own_file_and_never_the_device_description(tmp_path: Path) -> None:
    """A different identification (device.yaml) moves the controller's defaults, not the
    guard's; the guard's file moves only the guard."""
    from bam_msgs_py.config import config_dir

    folder = tmp_path / "config"
    shutil.copytree(config_dir(), folder)
    _edit(folder / "device.yaml", "fc_hat_n: 15.81", "fc_hat_n: 21.5")
    _edit(folder / "device.yaml", "linear_mass_kg: 3.56", "linear_mass_kg: 4.0")
    assert _probe(folder) == [21.5, 4.0, 15.81, 3.56, 0.704]
    _edit(folder / "guard.yaml", "kc_max: 0.704", "kc_max: 0.6")
    _edit(folder / "guard.yaml", "mass_kg: 3.56", "mass_kg: 3.0")
    assert _probe(folder) == [21.5, 4.0, 15.81, 3.0, 0.6]
