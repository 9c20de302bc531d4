"""docs/REAL_DEVICE.md's "Rehearsal without hardware", run as written (issue #19): its lines are
typed into the one ``tools/loopback-only bash`` they start with, in a namespace of that call's
own (as a user's call makes it: ``BAM_IN_NETNS`` dropped), from a folder holding the
repository's ``.venv`` and ``config`` (the lines' relative paths) so that their ``out/`` is the
test's. One line of the test's own runs in that shell before the driver is stopped:
``rehearsal_probe.py``, which waits until the driver commands the device over CAN without a
fault. Before, the rehearsal was two calls (firmware, driver), two namespaces: "Connection
refused"."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from ros_helpers import DEFAULT_TIMEOUT, SUPPORT, VENV_BIN

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "REAL_DEVICE.md"
PROBE = SUPPORT / "rehearsal_probe.py"


def rehearsal_lines() -> tuple[list[str], list[str]]:
    """(the wrapper call, the lines typed into its shell) of the section's first bash block."""
    section = DOC.read_text(encoding="utf-8").split("## Rehearsal without hardware", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "no bash block in the rehearsal section"
    lines = block.group(1).splitlines()
    call = lines[0].split("#", 1)[0].split()
    assert call == ["tools/loopback-only", "bash"], lines[0]
    return call, lines[1:]


def test_the_rehearsal_runs_as_written(tmp_path):
    call, lines = rehearsal_lines()
    stop = next(i for i, ln in enumerate(lines) if ln.startswith("kill -INT $driver"))
    probe = f"{sys.executable} {PROBE} || echo 'rehearsal probe failed'"
    script = "\n".join([*lines[:stop], probe, *lines[stop:]]) + "\n"
    (tmp_path / ".venv").symlink_to(VENV_BIN.parent)
    (tmp_path / "config").symlink_to(REPO / "config")
    env = {k: v for k, v in os.environ.items() if k != "BAM_IN_NETNS"}
    proc = subprocess.run(
        [str(REPO / call[0]), *call[1:]],
        input=script,
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=8 * DEFAULT_TIMEOUT,
    )
    out = proc.stdout + proc.stderr
    (tmp_path / "rehearsal.log").write_text(out)
    assert proc.returncode == 0, out[-6000:]
    assert "Connection refused" not in out and "Traceback" not in out, out[-6000:]
    assert "[bam_driver]: device start-up done" in out, out[-6000:]
    # ros2 topic echo --once: one joint state of the device, over CAN
    assert re.search(r"name:\n- yaw\n- pitch\n- linear", out), out[-6000:]
    assert "rehearsal probe: OK" in out, out[-6000:]
    assert "safe command applied (motor 0)" in out, out[-6000:]
    firmware = (tmp_path / "out" / "sim_firmware.log").read_text()
    assert '"event": "ready"' in firmware and '"index": "0x6060"' in firmware, firmware[-2000:]
    print(re.search(r"rehearsal probe: OK.*", out).group(0))
