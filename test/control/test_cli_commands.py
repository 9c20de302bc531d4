"""``bam passivity-bound`` and ``bam identify`` through the installed entry point (subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

BAM = Path(sys.executable).parent / "bam"
KEYS = {"fc", "fc_sd", "b", "b_sd", "alpha", "alpha_sd", "sigma2", "kc_bound", "cancelled_ratio"}


def bam(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BAM), *args], capture_output=True, text=True, timeout=60)


def test_passivity_bound_table_one() -> None:
    out = bam("passivity-bound", "--fc", "15.81", "--sigma2", "5.47")
    assert out.returncode == 0, out.stderr
    assert "0.7041" in out.stdout and "0.5434" in out.stdout
    out = bam("passivity-bound", "--fc", "15.81", "--sigma2", "5.47", "--json")
    data = json.loads(out.stdout)
    assert round(data["kc_bound"], 3) == 0.704 and round(data["cancelled_ratio"], 2) == 0.54


def test_passivity_bound_bad_input() -> None:
    out = bam("passivity-bound", "--fc", "0", "--sigma2", "5.47")
    assert out.returncode == 2
    assert (
        out.stderr.count("\n") == 1 and "fc_hat_n" in out.stderr and "Traceback" not in out.stderr
    )


@pytest.fixture
def good_csv(tmp_path: Path, synthetic_recording: Callable) -> Path:
    t, r, force = synthetic_recording(7, duration_s=10.0)
    path = tmp_path / "rec.csv"
    np.savetxt(
        path,
        np.column_stack([t, r, force]),
        delimiter=",",
        header="t,r,force",
        comments="",
        fmt="%.9g",
    )
    return path


def test_identify_json_and_table(good_csv: Path) -> None:
    out = bam("identify", str(good_csv), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= KEYS
    assert abs(data["fc"] - 15.81) < 0.3 and abs(data["b"] - 7.59) < 0.3
    out = bam("identify", str(good_csv), "--mass", "3.56")
    assert out.returncode == 0, out.stderr
    for word in ("F̂c", "B̂", "α", "σ²", "Kc bound", "proportion"):
        assert word in out.stdout


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (None, "cannot read"),
        ("t,r\n0,0\n", "missing column"),
        ("t,r,force\n0,0,1\n0.001,abc,2\n", ":3: non-numeric"),
        (
            "t,r,force\n" + "".join(f"{0.001 * (i % 50)},{i},{i}\n" for i in range(200)),
            "strictly increasing",
        ),
        (
            "t,r,force\n" + "".join(f"{0.001 * i},{0.01 * i},1\n" for i in range(30)),
            "too few samples",
        ),
        ("", "empty file"),
    ],
)
def test_identify_malformed_file(tmp_path: Path, content: str | None, needle: str) -> None:
    path = tmp_path / "missing.csv" if content is None else _write(tmp_path, content)
    out = bam("identify", str(path))
    assert out.returncode == 2
    assert out.stdout == ""
    assert out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith("bam identify: error:") and needle in out.stderr
    assert "Traceback" not in out.stderr
