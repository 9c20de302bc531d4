"""Issue #20 in a live graph with the recorder (real processes, real time): the VE swapped by hand,
and a second publisher on /bam/command. The recorder ends complete (exit 0: the swap's gap is
planned, the driver's skipped cycles are its own, a second publisher is no loss), and ``bam
analyze`` finds the viscous segment, then the Coulomb one, and keeps the controller's commands."""

from __future__ import annotations

import json
import time

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import VENV_BIN, wait_for

from bam_experiments.bag_analysis import analyze_bag
from bam_msgs_py.names import Topics

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.long]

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
        (s["ve"]["kind"], s["control"], s["starts"], s["n_samples"]) for s in segs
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


def test_a_second_commander_is_left_out_not_the_stream(launch, ros_context, tmp_path):
    """``ros2 topic pub /bam/command sensor_msgs/msg/JointState`` beside the controller, as in
    the issue: the driver refuses every command while it lasts (its one-commander rule); the
    recorder counts the foreign messages apart and the bag stays complete; the analysis keeps
    the controller's commands (the motor audit runs) and says what it left out."""
    from sensor_msgs.msg import JointState

    from bam_msgs_py.qos import STATE_QOS

    diag = Diagnostics(ros_context)
    bag = tmp_path / "bag"
    rec = launch([str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.5"], name="rec")
    rec.wait_for_output("recording")
    launch(["controller", *CONTROLLER_ARGS])
    launch(["viscous", *VE_ARGS])
    launch(["driver", *DRIVER_ARGS])
    diag.wait("bam_driver: state", lambda v: v["watchdog"] == "commanding")
    pub = ros_context.node.create_publisher(JointState, Topics.COMMAND, STATE_QOS)
    wait_for(lambda: pub.get_subscription_count() >= 2, what="the driver and the recorder")
    for _ in range(30):  # 3 s at 10 Hz, as ros2 topic pub
        pub.publish(JointState())
        time.sleep(0.1)  # pacing: 10 Hz
    diag.wait("bam_driver: commander", lambda v: int(v.get("commander_faults", "0")) >= 1)
    ros_context.node.destroy_publisher(pub)
    diag.wait("bam_driver: commander", lambda v: int(v.get("commander_recoveries", "0")) >= 1)
    assert rec.stop() == 0, rec.output()[-3000:]
    summary = json.loads(
        next(ln for ln in rec.output().splitlines() if ln.startswith('{"recording"'))
    )["recording"]
    cmd = summary["streams"][Topics.COMMAND]
    assert summary["complete"] and cmd["writers"] == 2 and cmd["others"] >= 1, cmd

    result, _ = analyze_bag(bag, settle_s=1.0)
    assert not any("no /bam/command" in n for n in result["notes"]), result["notes"]
    assert result["passivity"]["motor"] is not None
    (note,) = [n for n in result["notes"] if n.startswith("left out") and Topics.COMMAND in n]
    assert "of another shape" in note, note
    assert result["streams"][Topics.COMMAND]["received"] > 1000
    print(json.dumps({"recorder": {k: cmd[k] for k in ("received", "others", "writers")}}), note)
