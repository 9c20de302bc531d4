"""Record a live graph session with ``bam record`` (its own process) and analyse the bag."""

from __future__ import annotations

import json
import time

import pytest
from ros_helpers import VENV_BIN, wait_for

from bam_experiments.cli import main
from bam_msgs_py.names import Topics, resolve


@pytest.mark.ros
def test_record_then_analyze(launch, tmp_path, capsys):
    bag = tmp_path / "session"
    rec = launch([str(VENV_BIN / "bam"), "record", "--out", str(bag)], name="bam-record")
    rec.wait_for_output("recording")
    talker = launch.talker("session", "--rate", "200", name="talker")
    talker.wait_for_output("READY")
    wait_for(lambda: (bag / "session.mcap").exists(), what="the bag file")
    talker.wait_for_output("PUBLISHED 600")  # 3 s of stamps; counts, not wall-clock time
    time.sleep(0.2)
    talker.stop()
    rec.stop()
    out = rec.output()
    summary = json.loads(next(ln for ln in out.splitlines() if ln.startswith('{"recording"')))
    counts = summary["recording"]["counts"]
    assert counts[Topics.JOINT_STATES] >= 200

    assert (
        main(["analyze", str(bag), "--out", str(tmp_path / "report"), "--json", "--settle", "0.5"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["ve"]["kind"] == "viscous" and doc["ve"]["axis"] == "pitch"
    assert doc["counts"][resolve(Topics.JOINT_STATES)] == counts[Topics.JOINT_STATES]
    segs = doc["segments"]
    assert [s["mode"] for s in segs] == ["on"]
    # every joint state whose F/T sample was also received is analysed
    assert segs[0]["n_samples"] <= counts[Topics.JOINT_STATES]
    assert segs[0]["n_samples"] >= min(counts[Topics.JOINT_STATES], counts[Topics.WRENCH]) - 5
    assert "metrics" in segs[0], (segs, counts)
    m = segs[0]["metrics"]
    assert m["damping_estimate"] == pytest.approx(40.0, rel=1e-6)
    assert m["damping_r2"] == pytest.approx(1.0, abs=1e-9)
    assert doc["loop_timing"]["bam_driver: loop"]["last"]["period_p50_us"] == 5000.0
