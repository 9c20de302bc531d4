"""Driver → controller → driver with a VE, in separate processes; controller parameters."""

from __future__ import annotations

import re
import time

import pytest
from geometry_msgs.msg import WrenchStamped
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import VENV_BIN, wait_for
from sensor_msgs.msg import JointState

from bam_control.params import ControllerParams
from bam_msgs_py.convert import command_from_msg, stamp_to_ns, wrench_from_msg
from bam_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, Topics
from bam_msgs_py.qos import RECORDER_QOS, SENSOR_QOS

pytestmark = pytest.mark.ros


def test_flow_commands_answer_samples(launch, ros_context):
    diag = Diagnostics(ros_context)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    # the test's own joint states reliable and deep (a recorder's QoS): it sees every sample,
    # however loaded the machine, so every command's stamp must be one of them
    joints = ros_context.subscribe(JointState, Topics.JOINT_STATES, RECORDER_QOS, keep=100_000)
    ves = ros_context.subscribe(WrenchStamped, Topics.VE_WRENCH, SENSOR_QOS)
    launch(["controller", *CONTROLLER_ARGS])
    launch(["viscous", *VE_ARGS])
    launch(["driver", *DRIVER_ARGS])
    joints.wait_for_count(200)
    n_cmds = len(cmds.wait_for_count(200))
    ves.wait_for_count(50)
    cmds.wait_for_count(n_cmds + 100)  # commands that answer samples this test surely saw
    got = cmds.messages
    for m in got[-100:]:
        _stamp, effort = command_from_msg(m)  # validates names, lengths, brake signs
        assert tuple(m.name) == ACTUATOR_NAMES and effort.shape == (4,)
    # every command is stamped with a driver sample's stamp
    stamps = [stamp_to_ns(m.header.stamp) for m in got[-100:]]
    wait_for(lambda: stamp_to_ns(joints.latest.header.stamp) >= max(stamps), what="the samples")
    joint_stamps = {stamp_to_ns(m.header.stamp) for m in joints.messages}
    assert set(stamps) <= joint_stamps, sorted(set(stamps) - joint_stamps)[:5]
    assert stamps == sorted(stamps)
    # the VE's force is stamped with a driver sample's stamp (the sample it answers)
    v = wrench_from_msg(ves.latest, BASE_FRAME)
    wait_for(lambda: stamp_to_ns(joints.latest.header.stamp) >= v.stamp_ns, what="its sample")
    assert v.stamp_ns in {stamp_to_ns(m.header.stamp) for m in joints.messages}, v.stamp_ns
    # the driver sees the commands arrive, fresh, and measures their latency
    d = diag.wait(
        "bam_driver: state", lambda v: int(v["commands"]) > 500 and v["watchdog"] == "commanding"
    )
    assert float(d["latency_p50_us"]) > 0.0
    c = diag.wait("bam_controller: state", lambda v: int(v["steps"]) > 500)
    assert c["mode"] == "on" and c["enabled"] == "true" and c["ve_publishers"] == "1"
    assert int(c["steps_complete"]) > int(c["steps_partial"])
    # real time: assembly auto steps with the newest f_ve, never older than ve_timeout_s (50 ms)
    assert c["assembly"] == "newest_ve"
    assert 0.0 <= float(c["ve_age_p50_us"]) <= float(c["ve_age_max_us"]) <= 50_000.0
    loop = diag.wait("bam_driver: loop", lambda v: int(v["cycles"]) > 1000)
    assert loop["running"] == "true"


def test_controller_parameters_validated(launch, ros_context):
    proc = launch(["controller", *CONTROLLER_ARGS])
    proc.wait_for_output("ready")
    ros_context.wait_for_node("bam_controller")
    node = "bam_controller"
    assert ros_context.get_parameters(node, ["kc"])["kc"] == pytest.approx(0.704)

    [bad] = ros_context.set_parameters(node, {"kc": 1.5})
    assert not bad.successful and "kc" in bad.reason
    [above] = ros_context.set_parameters(node, {"kc": 0.9})  # above the passivity bound (6)
    assert not above.successful and "passivity" in above.reason
    [neg] = ros_context.set_parameters(node, {"kp": [-1.0, 1.0, 1.0]})
    assert not neg.successful and "kp" in neg.reason
    values = ros_context.get_parameters(node, ["kc", "kp"])
    # the refused sets left the file's values (config/controller.yaml = ControllerParams())
    assert values["kc"] == pytest.approx(0.704)
    assert list(values["kp"]) == list(ControllerParams().kp)

    [ok] = ros_context.set_parameters(node, {"kc": 0.6})
    assert ok.successful, ok.reason
    [ok2] = ros_context.set_parameters(node, {"ki": [4.0, 5.0, 10.0]})
    assert ok2.successful, ok2.reason
    values = ros_context.get_parameters(node, ["kc", "ki"])
    assert values["kc"] == pytest.approx(0.6) and list(values["ki"]) == [4.0, 5.0, 10.0]
    proc.wait_for_output(re.escape("controller parameters changed: kc 0.704 -> 0.6"))
    # lifting the bound (6) is a design decision of the session, not a runtime switch
    [lift] = ros_context.set_parameters(node, {"allow_kc_above_bound": True})
    assert not lift.successful and "read-only" in lift.reason.lower()
    assert (
        ros_context.get_parameters(node, ["allow_kc_above_bound"])["allow_kc_above_bound"] is False
    )
    assert proc.stop() == 0


def test_weakened_protections_are_loud_and_on_diagnostics(launch, ros_context, tmp_path):
    """Issue #19: a protection switched off or a bound lifted at start-up is an ERROR / WARN
    line naming it and its consequence, a ``<node>: protections`` status for as long as it
    lasts, and so in the session's bag, whose passivity audit reports it."""
    diag = Diagnostics(ros_context)
    bag = tmp_path / "weakened_bag"
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.5"], name="recorder"
    )
    rec.wait_for_output("recording")
    ctl = launch(
        [
            "controller",
            *CONTROLLER_ARGS,
            "-p",
            "allow_kc_above_bound:=true",
            "-p",
            "kc:=0.95",
        ]
    )
    drv = launch(["driver", *DRIVER_ARGS, "-p", "guard.enabled:=false"])
    ctl.wait_for_output(
        re.escape("passivity bound (6) on kc weakened (allow_kc_above_bound, kc = 0.95")
    )
    drv.wait_for_output(
        re.escape("passivity guard weakened (guard.enabled = false): motor commands")
    )
    assert "[ERROR]" in next(
        ln for ln in drv.output().splitlines() if "passivity guard weakened" in ln
    )
    assert "[WARN]" in next(
        ln for ln in ctl.output().splitlines() if "passivity bound (6) on kc weakened" in ln
    )
    c = diag.wait("bam_controller: protections", lambda v: v["weakened"] == "1")
    assert c["_level"] == 1 and "kc = 0.95" in c["weakened_0"]
    d = diag.wait("bam_driver: protections", lambda v: v["weakened"] == "1")
    assert d["_level"] == 2 and "guard.enabled = false" in d["weakened_0"]
    g = diag.wait("bam_driver: guard", lambda v: v["enabled"] == "false")
    assert g["_level"] == 1  # WARN: passivity guard disabled
    # back within the bound at runtime: said in the log, and the status clears
    [ok] = ros_context.set_parameters("bam_controller", {"kc": 0.7})
    assert ok.successful, ok.reason
    c = diag.wait("bam_controller: protections", lambda v: "within it for now" in v["weakened_0"])
    assert c["_level"] == 1  # allow_kc_above_bound itself stays a lifted check
    ctl.wait_for_output(re.escape("controller parameters changed: kc 0.95 -> 0.7"))
    diag.wait("bam_driver: state", lambda v: int(v["cycles"]) > 2000)
    assert rec.stop() in (0, 1)
    from bam_experiments.bag_analysis import analyze_bag
    from bam_experiments.session_report import passivity_lines

    result, _ = analyze_bag(bag, settle_s=0.5)
    found = {(w["node"], w["text"].split(" weakened ")[0]) for w in result["protections"]}
    assert {
        ("bam_driver", "passivity guard"),
        ("bam_controller", "passivity bound (6) on kc"),
    } <= found, result["protections"]
    assert result["passivity"]["tank"]["enabled"] is False
    text = "\n".join(passivity_lines(result))
    assert "Protections WEAKENED during the session" in text
    assert "the passivity guard was DISABLED" in text


def test_enable_disable_gives_zero_commands(launch, ros_context):
    from std_srvs.srv import SetBool

    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    launch(["controller", *CONTROLLER_ARGS])
    launch(["driver", *DRIVER_ARGS])
    cmds.wait_for_count(100)
    resp = ros_context.call(SetBool, "/bam_controller/enable", SetBool.Request(data=False))
    assert resp.success
    cmds.clear()
    msgs = cmds.wait_for_count(50)
    assert all(list(m.effort) == [0.0, 0.0, 0.0, 0.0] for m in msgs[-20:])
    resp = ros_context.call(SetBool, "/bam_controller/enable", SetBool.Request(data=True))
    assert resp.success
    cmds.clear()
    cmds.wait_for_count(300)
    wait_for(
        lambda: any(any(e != 0.0 for e in m.effort) for m in cmds.messages),
        what="non-zero commands after re-enable",
    )


def test_controller_rejects_bad_inputs(launch, ros_context):
    from bam_msgs_py.convert import fill_joint_state, fill_wrench
    from bam_msgs_py.names import FT_FRAME

    diag = Diagnostics(ros_context)
    cmds = ros_context.subscribe(JointState, Topics.COMMAND, SENSOR_QOS)
    proc = launch(["controller", *CONTROLLER_ARGS])
    proc.wait_for_output("ready")
    js_pub = ros_context.node.create_publisher(JointState, Topics.JOINT_STATES, SENSOR_QOS)
    wr_pub = ros_context.node.create_publisher(WrenchStamped, Topics.WRENCH, SENSOR_QOS)
    wait_for(
        lambda: js_pub.get_subscription_count() >= 1 and wr_pub.get_subscription_count() >= 1,
        what="controller subscriptions matched",
    )
    js, wr = JointState(), WrenchStamped()
    for i in range(1, 100):
        stamp = i * 1_000_000
        fill_wrench(wr, stamp, BASE_FRAME, (1.0, 0.0, 0.0))  # wrong frame for f_u
        wr_pub.publish(wr)
        fill_joint_state(js, stamp, (0.0, 0.0, 0.76), (0.0, 0.0, 0.0))
        js.velocity = [float("nan"), 0.0, 0.0] if i % 2 else js.velocity  # non-finite half
        js_pub.publish(js)
        time.sleep(0.004)  # pacing: about 250 samples/s, as a driver would
    # best effort, depth 1: some samples are dropped on the way; enough of both kinds arrive
    c = diag.wait(
        "bam_controller: state",
        lambda v: int(v["rejected_wrench"]) >= 3 and int(v["rejected_joint_state"]) >= 3,
    )
    assert c["_level"] >= 1 and int(c["steps"]) == 0
    assert len(cmds) == 0  # nothing commanded from rejected inputs
    for i in range(100, 160):  # valid inputs: commands again
        stamp = i * 1_000_000
        fill_wrench(wr, stamp, FT_FRAME, (1.0, 0.0, 0.0))
        wr_pub.publish(wr)
        fill_joint_state(js, stamp, (0.0, 0.0, 0.76), (0.0, 0.0, 0.0))
        js_pub.publish(js)
        time.sleep(0.004)  # pacing, as above
    cmds.wait_for_count(5)
