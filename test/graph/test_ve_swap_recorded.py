"""Issue #20 in a live graph: the VE swapped by hand while the recorder records (real processes,
real time). The recorder ends complete (exit 0: the swap's gap is planned, the driver's skipped
cycles are its own), and ``bam analyze`` finds the viscous segment, then the Coulomb one."""

from __future__ import annotations

import json

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import VENV_BIN

from bam_experiments.bag_analysis import analyze_bag
from bam_msgs_py.names import Topics

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SAMPLES = 3000
"""f_ve samples each VE publishes before the swap and before the stop (counts, not time)."""


def test_a_recorded_ve_swap_is_analysed_per_ve(launch, ros_context, tmp_path):
    diag = Diagnostics(ros_context)
    bag = tmp_path / "bag"
    rec = launch([str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.5"], name="rec")
    rec.wait_for_output("recording")
    launch(["controller", *CONTROLLER_ARGS])
    viscous = launch(["viscous", *VE_ARGS])
    launch(["driver", *DRIVER_ARGS])
    diag.wait("bam_ve_viscous: state", lambda v: int(v["published"]) > SAMPLES)
    assert viscous.stop() == 0  # SIGINT, as Ctrl-C on `ros2 run bam_virtual_env viscous`
    diag.wait("bam_controller: state", lambda v: v["ve_publishers"] == "0")
    launch(["coulomb", *VE_ARGS])
    diag.wait("bam_ve_coulomb: state", lambda v: int(v["published"]) > SAMPLES)
    assert rec.stop() == 0, rec.output()[-3000:]  # complete: nothing published was lost
    summary = json.loads(
        next(ln for ln in rec.output().splitlines() if ln.startswith('{"recording"'))
    )["recording"]
    assert summary["complete"] and summary["lost"] == 0, summary
    ve = summary["streams"][Topics.VE_WRENCH]
    assert ve["planned"] > 0 and ve["writers"] == 2, ve

    result, _ = analyze_bag(bag, settle_s=1.0)
    segs = result["segments"]
    fields = [s for s in segs if s["ve"]["kind"] != "free"]
    assert [s["ve"]["kind"] for s in fields] == ["viscous", "coulomb"], [
        (s["ve"], s["starts"], s["n_samples"]) for s in segs
    ]
    assert fields[0]["ve"]["kind_source"] == "/diagnostics (bam_ve_viscous status)"
    assert fields[1]["ve"]["kind_source"] == "/diagnostics (bam_ve_coulomb status)"
    assert fields[0]["metrics"]["damping_estimate"] > 0.0
    assert result["complete"] and result["streams"][Topics.VE_WRENCH]["planned"] > 0
    print(
        json.dumps(
            {
                "segments": [
                    (s["ve"]["kind"], s["n_samples"], s["metrics"].get("damping_estimate"))
                    for s in segs
                ],
                "streams": {
                    t: {k: v for k, v in st.items() if k != "largest_gaps"}
                    for t, st in result["streams"].items()
                },
            }
        )
    )
