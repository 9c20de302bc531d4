"""Lockstep reproducibility (separate processes) and the composed container (one process)."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, Diagnostics
from ros_helpers import VENV_BIN, wait_for
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from bam_msgs_py.convert import joint_state_from_msg, stamp_to_ns
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import RECORDER_QOS, SENSOR_QOS, STATE_QOS

pytestmark = [pytest.mark.ros, pytest.mark.long]

N_SAMPLES = 1500
"""Simulated samples (1.5 s at 1 kHz) compared between two lockstep runs."""


def _lockstep_run(launch, ros_context, seed: int) -> dict[int, tuple[float, ...]]:
    # reliable and deep (the driver's stream history repairs what a loaded machine drops), so
    # both runs are compared at (nearly) every stamp
    joints = ros_context.subscribe(JointState, Topics.JOINT_STATES, RECORDER_QOS, keep=100_000)
    ctrl = launch(["controller", *CONTROLLER_ARGS, "-p", "use_sim_time:=true"])
    ctrl.wait_for_output("ready")
    driver = launch(
        [
            "driver",
            *DRIVER_ARGS,
            "-p",
            "lockstep:=true",
            "-p",
            f"seed:={seed}",
            "-p",
            "lockstep_wait_subscribers:=2",
        ]
    )

    def far_enough() -> bool:
        m = joints.latest
        return m is not None and stamp_to_ns(m.header.stamp) > N_SAMPLES * 1_000_000

    wait_for(far_enough, 90.0, 0.1, lambda: f"{N_SAMPLES} lockstep samples; {driver.tail()}")
    out = {}
    for m in joints.messages:
        s = joint_state_from_msg(m)
        if s.stamp_ns <= N_SAMPLES * 1_000_000:
            out[s.stamp_ns] = tuple(s.position) + tuple(s.velocity)
    assert driver.stop() == 0 and ctrl.stop() == 0
    ros_context.node.destroy_subscription(joints.subscription)
    return out


def test_lockstep_runs_are_reproducible(launch, ros_context):
    first = _lockstep_run(launch, ros_context, seed=7)
    second = _lockstep_run(launch, ros_context, seed=7)
    common = sorted(set(first) & set(second))
    assert len(common) >= N_SAMPLES * 9 // 10, (len(first), len(second), len(common))
    a = np.array([first[s] for s in common])
    b = np.array([second[s] for s in common])
    assert np.array_equal(a, b)  # bitwise identical at every common stamp
    assert np.ptp(a[:, 1]) > 1e-3  # and the operator really moved the device (pitch)


def test_container_composed_lockstep(launch, ros_context):
    diag = Diagnostics(ros_context)
    clock = ros_context.subscribe(Clock, Topics.CLOCK, SENSOR_QOS)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    target = ros_context.subscribe(PointStamped, Topics.TARGET, STATE_QOS)
    markers = ros_context.subscribe(MarkerArray, Topics.MARKERS, STATE_QOS)
    proc = launch(
        [
            "container",
            "--ve",
            "viscous",
            "--lockstep",
            "--seed",
            "3",
            "--params-file",
            "config/controller.yaml",
            "--params-file",
            "config/ve.yaml",
        ]
    )
    proc.wait_for_output(r"\[bam_driver\]: ready")
    for name in ("bam_driver", "bam_controller", "bam_ve_viscous", "bam_task"):
        ros_context.wait_for_node(name)
    cmds.wait_for_count(200)
    clock.wait_for_count(200)
    target.wait_for_count(5)
    markers.wait_for_count(5)
    t = target.latest
    assert t.header.frame_id == "bam_base" and stamp_to_ns(t.header.stamp) > 0
    assert [m.ns for m in markers.latest.markers] == ["target", "grip"]
    loop = diag.wait("bam_driver: loop", lambda v: int(v["cycles"]) > 500)
    assert loop["lockstep"] == "true"
    c = diag.wait("bam_controller: state", lambda v: int(v["steps"]) > 500)
    assert c["ve_publishers"] == "1"
    # lockstep (sim time): assembly auto waits for the same-sample f_ve, so none is older
    assert c["assembly"] == "same_sample" and float(c["ve_age_max_us"]) == 0.0
    assert proc.stop() == 0


def test_container_real_time_no_ve(launch, ros_context):
    diag = Diagnostics(ros_context)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    proc = launch(["container", "--ve", "none", "--no-task"])
    cmds.wait_for_count(300)
    c = diag.wait("bam_controller: state", lambda v: int(v["steps"]) > 500)
    assert c["ve_publishers"] == "0" and c["free_yaw"] == "true"
    d = diag.wait("bam_driver: state", lambda v: v["watchdog"] == "commanding")
    assert d["lockstep"] == "false"
    assert proc.stop() == 0


@pytest.mark.parametrize("recorder_sim_time", [False, True], ids=["recorder_wall", "recorder_sim"])
def test_a_lockstep_run_waits_for_a_stalled_recorder_and_loses_no_sample(
    launch, ros_context, tmp_path, recorder_sim_time
):
    """The composed graph in lockstep, as fast as it answers, with a recorder in its own process
    that is frozen (SIGSTOP) until the driver's loop status shows it held, at most 4 s (less
    than the 5 s participant lease of config/fastdds_profile.xml: a longer freeze makes DDS drop
    the recorder as dead). Without the gate the driver runs on (measured: 8.8 s ahead after an
    8 s freeze, beyond the streams' 5 s repair history). With it the driver holds its steps at
    ``lockstep_recorder_window_s`` (0.1 s here) ahead of the recorder's /bam/recorder/progress:
    the bag is complete, and the driver's loop status counts the holds. At the stop the recorder
    lets the driver go. (A fixed 4 s freeze with a 0.2 s window, about 800 messages queued for
    the recorder, once left it receiving nothing at all afterwards, CI: the same loss of a
    stalled reader as README "Recording"'s known limit; 0.1 s queues about half of that.)

    ``recorder_sim`` runs the recorder on sim time, as ``bam demo`` and ``bam study`` do (issue
    #20's rare lockstep stall: one demo in eight stalled for 10 s). A held driver stops sim
    time; a recorder whose progress timer ran on that clock never said the progress that
    releases the driver, which then waited out ``lockstep_recorder_stall_s`` (10 s,
    ``recorder_stalls`` 1) whenever a loaded machine made the recorder lag a window behind. Its
    timers run on the steady clock now: no stall."""
    import json
    import signal
    import time

    diag = Diagnostics(ros_context)
    bag = tmp_path / "bag"
    sim = ["--ros-args", "-p", "use_sim_time:=true"] if recorder_sim_time else []
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.2", *sim],
        name="recorder",
    )
    rec.wait_for_output("ready")
    # a window of 0.1 s: the driver reaches it within the freeze even on a loaded machine (at 1 s
    # it once ran only 0.6 s of device time in the 4 s, and no hold was seen)
    window = ["--ros-args", "-p", "lockstep_recorder_window_s:=0.1"]
    graph = launch(["container", "--ve", "viscous", "--lockstep", "--seed", "2", *window])

    def recorded() -> int:
        lines = [ln for ln in rec.output().splitlines() if ln.startswith("recorded ")]
        return int(lines[-1].split()[1]) if lines else 0

    wait_for(lambda: recorded() >= 4000, 120.0, 0.1, lambda: rec.tail())
    diag.wait("bam_driver: loop", lambda v: v.get("recorder_paced") == "true")
    rec.signal(signal.SIGSTOP)
    # while frozen, the driver waits at most the window (0.1 s) ahead of what the recorder had:
    # every loop status of the freeze says so, and one of them counts the hold (each status is
    # read as it comes: one snapshot at the end was once a status from before the hold, CI)
    seen: list[dict[str, str]] = []
    holds_before = int(diag.latest("bam_driver: loop")["recorder_holds"])
    end = time.monotonic() + 4.0  # the freeze lasts until a hold is seen, at most 4 s (docstring)
    while time.monotonic() < end and not any(int(v["recorder_holds"]) > holds_before for v in seen):
        frozen = diag.latest("bam_driver: loop")
        if frozen is not None and (not seen or frozen != seen[-1]):
            seen.append(frozen)
        time.sleep(0.05)
    rec.signal(signal.SIGCONT)
    for frozen in seen:
        assert frozen["recorder_paced"] == "true" and int(frozen["recorder_stalls"]) == 0, frozen
        assert float(frozen["recorder_lag_s"]) <= 0.11, frozen
    assert any(int(v["recorder_holds"]) > holds_before for v in seen), (holds_before, seen)
    after = recorded()
    wait_for(lambda: recorded() >= after + 4000, 120.0, 0.1, lambda: rec.tail())
    rec.signal(signal.SIGINT)
    assert rec.wait(60) == 0, rec.output()[-2000:]
    summary = json.loads(
        next(ln for ln in rec.output().splitlines() if ln.startswith('{"recording"'))
    )["recording"]
    assert summary["complete"], summary
    for topic in (Topics.JOINT_STATES, Topics.WRENCH, Topics.COMMAND):
        assert summary["streams"][topic]["missing"] == 0, summary
    loop = diag.wait("bam_driver: loop", lambda v: v.get("recorder_paced") == "false")
    assert int(loop["recorder_holds"]) > 0 and int(loop["recorder_stalls"]) == 0, loop
    # the recorder is gone: the driver runs on by itself
    steps = int(loop["cycles"])
    diag.wait("bam_driver: loop", lambda v: int(v["cycles"]) > steps + 2000)
    assert graph.stop() == 0
