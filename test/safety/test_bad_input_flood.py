"""Bad input on every subscribed topic while the graph runs (hypothesis-generated messages).

Graph: the container (driver + controller + viscous VE + task, real time) in its own process;
this test process floods /bam/joint_states, /bam/wrench, /bam/ve/wrench and /bam/target with
NaN/Inf/huge values, wrong/missing names, wrong frame ids, stamps from the past and the future,
in bursts. Then the driver alone gets a hostile "bam_controller" (the expected commander) that
floods /bam/command. Checked: every process stays up, every rejection shows in a counter, and
the motor current on /bam/actuator_state stays inside the passivity guard's envelope."""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import PointStamped, WrenchStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from node_helpers import DRIVER_ARGS, Diagnostics
from ros_helpers import RosTestContext, wait_for
from sensor_msgs.msg import JointState

from bam_driver.passivity_guard import GuardParams
from bam_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, FT_FRAME, JOINT_NAMES, Topics
from bam_msgs_py.qos import SENSOR_QOS, STATE_QOS, STREAM_PUB_QOS
from bam_sim import load_sim_params

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.long]
HYP = settings(
    max_examples=250,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)

BAD_FLOATS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e9]),
    st.floats(allow_nan=True, allow_infinity=True),
)
ANY_FLOATS = st.one_of(BAD_FLOATS, st.floats(-2.0, 2.0))
# stamp offsets from now (s): None = zero stamp; far past, near past, now, near/far future
OFFSETS = st.sampled_from([None, -1e5, -5.0, -0.5, 0.0, 0.5, 30.0, 1e6])
NAMES = st.one_of(
    st.sampled_from(
        [list(JOINT_NAMES), [], ["yaw", "pitch"], ["linear", "pitch", "yaw"], list(ACTUATOR_NAMES)]
    ),
    st.lists(st.text(max_size=8), max_size=4),
)
FRAMES = st.sampled_from([FT_FRAME, BASE_FRAME, "", "world", "bam_ft_sensor "])
BURST = st.integers(1, 8)
# lists that are mostly well-formed, so the stamp and frame checks behind the contract are hit
JOINT_VALUES = st.one_of(
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), st.lists(ANY_FLOATS, max_size=4)
)
WRENCH_VALUES = st.one_of(
    st.lists(st.floats(-50.0, 50.0), min_size=6, max_size=6),
    st.lists(ANY_FLOATS, min_size=6, max_size=6),
)


def _stamp(msg, node, offset):
    if offset is None:
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 0
        return
    ns = node.get_clock().now().nanoseconds + int(offset * 1e9)
    ns = max(0, min(ns, (2**31 - 1) * 10**9))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)


def _wrench(frame, offset, values, node):
    m = WrenchStamped()
    m.header.frame_id = frame
    _stamp(m, node, offset)
    f, t = m.wrench.force, m.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = values
    return m


def _bad_joint_state(names, pos, vel, offset, node):
    m = JointState()
    m.name = names
    m.position, m.velocity = pos, vel
    _stamp(m, node, offset)
    return m


class Sent:
    def __init__(self):
        self.n: dict[str, int] = {}

    def add(self, key, k=1):
        self.n[key] = self.n.get(key, 0) + k


def _envelope_ok(acts, joints, kt, g: GuardParams, km):
    """Each actuator sample's motor torque is within the guard envelope at its joint state
    (|rdot| + 0.1 m/s margin for the velocity the guard saw one cycle earlier; the static assist
    counted whatever the speed, since the push it follows is not on these topics)."""
    js = {
        (m.header.stamp.sec, m.header.stamp.nanosec): m
        for m in joints
        if list(m.name) == list(JOINT_NAMES) and len(m.velocity) == 3
    }
    checked = 0
    for a in acts:
        j = js.get((a.header.stamp.sec, a.header.stamp.nanosec))
        if j is None or not all(math.isfinite(v) for v in (*j.position, *j.velocity)):
            continue
        tau = abs(a.effort[3]) * kt
        fmax = (
            g.mass_kg * g.gravity_mps2 * abs(math.sin(j.position[1]))
            + g.kc_max * g.fc_hat_n
            + g.static_gain_max * g.fs_hat_n  # the static assist, near rest (a bound here)
            + g.b_hat_nspm * (abs(j.velocity[2]) + 0.1)
        )
        assert tau <= km * fmax + 1e-6, (tau, km * fmax, list(j.position), list(j.velocity))
        checked += 1
    return checked


def test_flood_every_topic_graph_survives_and_counts(launch, ros_context):
    node = ros_context.node
    diag = Diagnostics(ros_context)
    acts = ros_context.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
    joints = ros_context.subscribe(JointState, Topics.JOINT_STATES, SENSOR_QOS, keep=60_000)
    graph = launch(["container", "--ve", "viscous"])
    diag.wait("bam_driver: state", lambda v: v["watchdog"] == "commanding")
    pubs = {
        t: node.create_publisher(ty, t, STREAM_PUB_QOS)
        for t, ty in (
            (Topics.JOINT_STATES, JointState),
            (Topics.WRENCH, WrenchStamped),
            (Topics.VE_WRENCH, WrenchStamped),
            (Topics.TARGET, PointStamped),
        )
    }
    ros_context.wait_for_publishers(Topics.WRENCH, 2)
    ros_context.wait_for_publishers(Topics.JOINT_STATES, 2)
    # the container's subscriptions match the flood publishers (/bam/joint_states: the test
    # node's own subscription besides; /bam/target has none: the task node publishes it)
    least = {Topics.JOINT_STATES: 2, Topics.WRENCH: 1, Topics.VE_WRENCH: 1}
    wait_for(
        lambda: all(pubs[t].get_subscription_count() >= n for t, n in least.items()),
        what=lambda: f"subscriptions {[(t, pubs[t].get_subscription_count()) for t in least]}",
    )
    sent = Sent()

    @HYP
    @given(
        names=st.one_of(st.just(list(JOINT_NAMES)), NAMES),
        pos=JOINT_VALUES,
        vel=JOINT_VALUES,
        offset=OFFSETS,
        burst=BURST,
    )
    def flood_joint_states(names, pos, vel, offset, burst):
        m = _bad_joint_state(names, pos, vel, offset, node)
        contract_ok = (
            names == list(JOINT_NAMES)
            and len(pos) == 3
            and len(vel) == 3
            and all(math.isfinite(v) for v in (*pos, *vel))
        )
        sent.add("js_contract_ok" if contract_ok else "js_contract_bad", burst)
        for _ in range(burst):
            pubs[Topics.JOINT_STATES].publish(m)
        time.sleep(0.001)  # pacing: the container keeps up with the flood

    @HYP
    @given(
        topic=st.sampled_from([Topics.WRENCH, Topics.VE_WRENCH]),
        frame=FRAMES,
        values=WRENCH_VALUES,
        offset=OFFSETS,
        burst=BURST,
    )
    def flood_wrenches(topic, frame, values, offset, burst):
        m = _wrench(frame, offset, values, node)
        want = FT_FRAME if topic == Topics.WRENCH else BASE_FRAME
        bad = frame != want or not all(math.isfinite(v) for v in values)
        sent.add(f"{topic}_{'bad' if bad else 'ok'}", burst)
        for _ in range(burst):
            pubs[topic].publish(m)
        time.sleep(0.001)  # pacing, as above

    @HYP
    @given(frame=FRAMES, xyz=st.lists(ANY_FLOATS, min_size=3, max_size=3), offset=OFFSETS)
    def flood_targets(frame, xyz, offset):
        m = PointStamped()
        m.header.frame_id = frame
        _stamp(m, node, offset)
        m.point.x, m.point.y, m.point.z = xyz
        pubs[Topics.TARGET].publish(m)
        sent.add("target")

    flood_joint_states()
    flood_wrenches()
    flood_targets()
    # the next 1 Hz diagnostics carry the counts
    counted = ("rejected_joint_state", "rejected_wrench", "rejected_ve")
    stamps = ("rejected_stamp_future", "rejected_stamp_past")
    c = diag.wait("bam_controller: state", lambda v: all(int(v[k]) > 0 for k in counted + stamps))
    diag.wait(
        "bam_ve_viscous: state", lambda v: int(v["rejected"]) > 0 and int(v["rejected_stamp"]) > 0
    )
    task = diag.wait("bam_task: state", lambda v: int(v["rejected"]) > 0)
    assert graph.alive, graph.describe()
    # every kind of bad input was seen and counted, and never more than was sent
    assert 0 < int(c["rejected_joint_state"]) <= sent.n["js_contract_bad"]
    assert 0 < int(c["rejected_wrench"]) <= sent.n[f"{Topics.WRENCH}_bad"]
    assert 0 < int(c["rejected_ve"]) <= sent.n[f"{Topics.VE_WRENCH}_bad"]
    assert 0 < int(task["rejected"]) <= sent.n["js_contract_bad"]
    # the driver kept running, and the graph still controls once the flood is over
    diag.wait("bam_driver: state", lambda v: v["watchdog"] == "commanding")
    d = diag.wait("bam_driver: guard", lambda v: int(v["guard_cycles"]) > 1000)
    gp = GuardParams()
    # the tank's accounting survived the NaN/Inf flood: a finite level within its capacity
    assert math.isfinite(float(d["tank_level_j"]))
    assert float(d["tank_level_j"]) <= gp.tank_max_j
    sim = load_sim_params()
    assert (
        _envelope_ok(
            acts.messages, joints.messages, sim.plant.motor.torque_constant_NmpA, gp, gp.km_m
        )
        > 50
    )


def test_hostile_commander_flood_stays_in_the_guard(launch):
    """The expected commander's name, hostile content: the driver rejects, counts, clamps."""
    ctx = RosTestContext(node_name="bam_controller")  # the name the driver trusts
    try:
        node = ctx.node
        diag = Diagnostics(ctx)
        acts = ctx.subscribe(JointState, Topics.ACTUATOR_STATE, STATE_QOS)
        joints = ctx.subscribe(JointState, Topics.JOINT_STATES, SENSOR_QOS, keep=60_000)
        pub = node.create_publisher(JointState, Topics.COMMAND, STREAM_PUB_QOS)
        drv = launch(["driver", *DRIVER_ARGS])
        diag.wait("bam_driver: commander", lambda v: v["publishers"] == "/bam_controller")
        newest = {"ns": 0}

        def on_js(m):
            if list(m.name) == list(JOINT_NAMES):
                newest["ns"] = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec

        node.create_subscription(JointState, Topics.JOINT_STATES, on_js, SENSOR_QOS)
        wait_for(lambda: newest["ns"] > 0)

        @HYP
        @given(
            names=st.one_of(st.just(list(ACTUATOR_NAMES)), NAMES),
            effort=st.one_of(
                st.tuples(
                    st.floats(0.0, 2.0),
                    st.floats(0.0, 2.0),
                    st.floats(0.0, 2.0),
                    st.one_of(BAD_FLOATS, st.floats(-0.2, 0.2), st.just(0.129), st.just(-0.129)),
                ).map(list),
                st.lists(ANY_FLOATS, max_size=5),
            ),
            offset=st.sampled_from([None, -5.0, -0.001, 0.0, 0.0, 0.0, 0.5, 1e6]),
            burst=BURST,
        )
        def flood_commands(names, effort, offset, burst):
            m = JointState()
            m.name, m.effort = names, effort
            if offset is None:
                pass
            else:
                ns = max(0, newest["ns"] + int(offset * 1e9))
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
            for _ in range(burst):
                pub.publish(m)
            time.sleep(0.002)  # pacing: the driver keeps up with the flood

        flood_commands()
        # Whatever hypothesis drew, the two stamp rejections are exercised every run.
        for offset in (-5.0, 0.5):
            m = JointState(name=list(ACTUATOR_NAMES), effort=[0.0, 0.0, 0.0, 0.0])
            ns = max(0, newest["ns"] + int(offset * 1e9))
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
            for _ in range(20):
                pub.publish(m)
                time.sleep(0.002)  # pacing
        v = diag.wait(
            "bam_driver: commander",
            lambda v: (
                int(v["commands_rejected"]) > 0
                and int(v["commands_future"]) > 0
                and int(v["commands_past"]) > 0
            ),
        )
        assert drv.alive, drv.describe()
        assert v["refusing"] == "false"  # the one expected commander: content checks only
        diag.wait("bam_driver: state", lambda v: int(v["rejected"]) > 0)
        # DriverCore's count and the guard's own agree (two statuses: compare the newest of each,
        # waiting until both have caught up with the end of the flood).
        diag.wait(
            "bam_driver: guard",
            lambda v: (
                int(v["guard_clamped"]) > 0
                and int(v["guard_clamped"])
                == int(diag.latest("bam_driver: state")["guard_clamped"])
            ),
        )
        sim = load_sim_params()
        gp = GuardParams()
        assert (
            _envelope_ok(
                acts.messages, joints.messages, sim.plant.motor.torque_constant_NmpA, gp, gp.km_m
            )
            > 50
        )
    finally:
        ctx.close()
