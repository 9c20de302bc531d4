"""Whole-graph timing at 1 kHz: composed container vs separate processes, against two baselines.

    tools/loopback-only .venv/bin/python bench/graph_latency.py [--duration 30] [--only PHASES]
                                                                [--prio 80]

Five phases run one after the other in this one invocation, each for ``--duration`` seconds of
measurement after a warm-up, each on its own ROS_DOMAIN_ID (nothing of one phase can talk to the
next):

1. ``loop``: a bare :class:`~bam_msgs_py.rt_loop.RtLoop` at 1 kHz with an empty body (one process):
   the best rate and missed-deadline count this machine gives a Python timed loop.
2. ``echo``: a bare rclpy echo: process A publishes a JointState from an RtLoop thread at 1 kHz
   (STREAM_PUB_QOS), process B subscribes (SENSOR_QOS) and republishes it, A receives it
   (SENSOR_QOS) on its EventsExecutor: the least one hop each way costs here, on the same QoS and
   threading as the driver (publish from the loop thread, receive on the executor).
3. ``composed``: ``container --ve viscous --no-task`` (driver + controller + viscous VE in one
   process on one EventsExecutor; the task node is left out so both layouts run the same nodes).
4. ``separate``: ``driver``, ``controller`` and ``viscous``, one process each (as ``ros2 run``
   starts them on the lab PC).
5. ``separate+recorder``: the same with the session ``recorder`` (reliable raw subscriptions to
   every bam topic, MCAP bag in a temporary folder) beside them, as ``make demo`` runs it but in
   real time. The recorder is stopped first (SIGINT, it drains and prints its summary), then the
   graph.

Every graph phase runs the controller with its default ``assembly: auto``, which in real time is
``newest_ve`` (:mod:`bam_control.sample_assembler`); ``--assembly same_sample`` measures the
same-sample wait instead.

Where the figures come from (the most faithful source for each):

- Driver rate, missed cycles, fraction answered: the driver's own cumulative counters on
  ``/diagnostics`` (``bam_driver: loop`` ``cycles``/``missed``, ``bam_driver: state``
  ``commands``/``late_commands``), differenced between the first and the last snapshot of the
  window. They are exact (every cycle and every command the driver received is counted) and need
  no extra 1 kHz subscriber, which on a 2-vCPU machine would compete with the graph it measures.
  answered = commands received / cycles; on time = (commands − late ones) / cycles, where late
  means it arrived after the driver had already published the next sample.
- Latency: the driver's ``latency_p50_us``/``latency_p99_us``: steady clock from the moment the
  sample is published to the moment the command with that sample's stamp is received by the
  driver's command subscription: the hop that matters, measured where it ends, on one clock. The
  driver keeps the last 4096 latencies, so the bench takes snapshots ≥ 4.1 s apart (disjoint
  windows) and reports the median of their p50s and the mean of their p99s. The echo's latencies
  (publish → echo received, steady clock, same definition) are reduced by exactly the same
  estimator over consecutive 4096-sample windows, so the ratio compares like with like; the
  echo's exact whole-run percentiles are printed too.
- ``--prio P``: the driver's ``realtime_priority`` (SCHED_FIFO loop thread) and
  ``BAM_RT_PRIORITY=P-10`` (whole process, see ``bam_msgs_py.node_process``) for every graph
  process;
  the baselines get the same (their loop thread at P, the rest at P-10), so ratios stay fair.
- CPU: user+sys ticks of each process from ``/proc/<pid>/stat`` between the same two snapshots,
  as a percentage of one core (the graph's total leaves the recorder out; it is shown apart).
- VE-force age: the controller's ``ve_age_p50_us``/``ve_age_p99_us`` (sample stamp minus the
  stamp of the f_ve its step used), median / mean over the same disjoint snapshots.
- Recording: the recorder's own summary (``{"recording": ...}``): per stream the samples
  missing by their stamps, which include the cycles the driver skipped itself (never published)
  and, on the command and VE streams, samples never answered. What the recording itself lost is
  judged from the bag (:func:`recording_lost`): the joint states the driver published between
  its first and last recorded loop status (its ``cycles`` counter) against those in the bag.

The bench stops by itself: every phase has a start-up timeout, every child is started in its own
process group and is sent SIGINT, then SIGKILL if it has not ended within a few seconds; nothing
is left behind, even on Ctrl-C or an error. Goals (the README's
performance targets) are printed met / NOT met at the end.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from bam_bringup.processes import Child, ChildProcesses
from bam_control.sample_assembler import ASSEMBLY_POLICIES
from bam_msgs_py.names import NodeNames, Topics

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
PERIOD_NS = 1_000_000
WINDOW = 4096
SNAP_GAP_S = 4.1  # > 4096 samples at 1 kHz: disjoint latency windows
STARTUP_TIMEOUT_S = 30.0
CLK_TCK = os.sysconf("SC_CLK_TCK")
PHASES = ("loop", "echo", "composed", "separate", "separate+recorder")
GRAPH_PHASES = PHASES[2:]
DRIVER_STREAMS = (Topics.JOINT_STATES, Topics.WRENCH)  # one message per driver cycle
RECORDER_STOP_S = 45.0  # drain (≤ 20 s) + parameters + bag close


# ============================================================ child roles (each its own process)


def role_loop(duration: float, prio: int) -> None:
    from bam_msgs_py.rt_loop import RtLoop

    loop = RtLoop(PERIOD_NS, lambda _k, _d: None, name="bare_loop", realtime_priority=prio or None)
    loop.start()
    time.sleep(1.0)  # warm-up, as the graph phases have
    c0, m0, t0 = loop.cycles, loop.missed, time.monotonic()
    time.sleep(duration)
    c1, m1, t1 = loop.cycles, loop.missed, time.monotonic()
    loop.stop()
    s = loop.stats()
    print(
        json.dumps(
            {
                "cycles": c1 - c0,
                "missed": m1 - m0,
                "elapsed": t1 - t0,
                "realtime": s.realtime,
                "jitter_p99_us": s.jitter.p99 * 1e6,
            }
        ),
        flush=True,
    )


def _ros_imports():
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    return rclpy, EventsExecutor, SignalHandlerOptions, Future, JointState


def role_echo() -> None:
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from bam_msgs_py.node_process import run_nodes
    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS

    class Echo(Node):
        def __init__(self) -> None:
            super().__init__("bench_echo")
            self._pub = self.create_publisher(JointState, "/bench/pong", STREAM_PUB_QOS)
            self.create_subscription(JointState, "/bench/ping", self._pub.publish, SENSOR_QOS)

    run_nodes(lambda _a: [Echo()], [sys.argv[0]])


def role_ping(duration: float, prio: int) -> None:
    import gc

    rclpy, EventsExecutor, SignalHandlerOptions, Future, JointState = _ros_imports()
    from bam_msgs_py.convert import fill_joint_state, ns_to_stamp
    from bam_msgs_py.node_process import apply_rt_priority_from_env
    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
    from bam_msgs_py.rt_loop import RtLoop

    apply_rt_priority_from_env()  # as run_nodes does for the nodes
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_ping")
    pub = node.create_publisher(JointState, "/bench/ping", STREAM_PUB_QOS)
    msg = fill_joint_state(JointState(), 1, (0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    lat: list[int] = []
    state = {"measuring": False, "sent": 0, "answered": 0, "last": 0}

    def on_pong(m: JointState) -> None:
        now = time.monotonic_ns()
        st = m.header.stamp
        stamp = st.sec * 1_000_000_000 + st.nanosec
        if stamp != state["last"] and state["measuring"]:
            state["last"] = stamp
            state["answered"] += 1
            lat.append(now - stamp)

    def cycle(_k: int, _d: int) -> None:
        ns_to_stamp(time.monotonic_ns(), msg.header.stamp)
        pub.publish(msg)
        if state["measuring"]:
            state["sent"] += 1

    node.create_subscription(JointState, "/bench/pong", on_pong, SENSOR_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    never = Future()
    t_end = time.monotonic() + STARTUP_TIMEOUT_S
    while pub.get_subscription_count() < 1 and time.monotonic() < t_end:
        executor.spin_until_future_complete(never, timeout_sec=0.1)
    loop = RtLoop(PERIOD_NS, cycle, name="bench_ping", realtime_priority=prio or None)
    gc.collect()
    gc.freeze()
    loop.start()
    t_warm = time.monotonic() + 2.0
    while time.monotonic() < t_warm:
        executor.spin_until_future_complete(never, timeout_sec=0.1)
    c0, m0, t0 = loop.cycles, loop.missed, time.monotonic()
    state["measuring"] = True
    while time.monotonic() < t0 + duration:
        executor.spin_until_future_complete(never, timeout_sec=0.1)
    state["measuring"] = False
    c1, m1, t1 = loop.cycles, loop.missed, time.monotonic()
    loop.stop()
    print(
        json.dumps(
            {
                "sent": state["sent"],
                "answered": state["answered"],
                "cycles": c1 - c0,
                "missed": m1 - m0,
                "elapsed": t1 - t0,
                "lat_ns": lat,
            }
        ),
        flush=True,
    )
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()


def role_monitor() -> None:
    """Print one JSON line per /diagnostics array with a bam_driver or bam_controller status:
    the newest status of every such name so far."""
    from diagnostic_msgs.msg import DiagnosticArray

    from bam_msgs_py.qos import STATE_QOS

    rclpy, EventsExecutor, SignalHandlerOptions, Future, _ = _ros_imports()
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_monitor")

    latest: dict[str, dict[str, str]] = {}  # the newest status of each name, whichever node

    def on_diag(arr: DiagnosticArray) -> None:
        fresh = False
        for st in arr.status:
            if st.name.startswith(("bam_driver: ", "bam_controller: ")):
                latest[st.name] = {kv.key: kv.value for kv in st.values}
                fresh = True
        if fresh:
            print(json.dumps({"t": time.monotonic(), "status": latest}), flush=True)

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, STATE_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    never = Future()
    while not stop.is_set() and rclpy.ok():
        executor.spin_until_future_complete(never, timeout_sec=0.2)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()


# ============================================================ orchestration


@contextlib.contextmanager
def phase_children(domain: int, prio: int = 0) -> Iterator[ChildProcesses]:
    """The child processes of one phase (:class:`bam_bringup.processes.ChildProcesses`: own
    process groups, logs in a temporary folder), always stopped together at the end (SIGINT, then
    harder); when the phase fails, the tail of each one's log is printed."""
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    env.pop("BAM_RT_PRIORITY", None)
    if prio:  # whole process (executor, DDS threads) SCHED_FIFO just below the loop thread
        env["BAM_RT_PRIORITY"] = str(max(1, prio - 10))
    logs = Path(tempfile.mkdtemp(prefix="graph_latency_logs_"))
    ch = ChildProcesses(logs, env, cwd=ROOT)
    failed = False
    try:
        yield ch
    except BaseException:
        failed = True
        raise
    finally:
        ch.stop_all(grace_s=8.0)
        if failed:
            for name, child in ch.procs.items():
                print(f"----- {name} (exit {child.returncode}):\n{child.tail(40)}", file=sys.stderr)
        shutil.rmtree(logs, ignore_errors=True)


def cpu_ticks(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime (fields 14, 15)


def self_cmd(role: str, *extra: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--role", role, *extra]


def run_loop_phase(args: argparse.Namespace) -> dict:
    with phase_children(args.domain) as ch:
        p = ch.start(
            "loop",
            self_cmd("loop", "--duration", str(args.duration), "--prio", str(args.prio)),
            stdout=subprocess.PIPE,
        )
        out, _ = p.popen.communicate(timeout=args.duration + 30)
        r = json.loads(out.strip().splitlines()[-1])
    scheduled = r["cycles"] + r["missed"]
    return {
        "rate": r["cycles"] / r["elapsed"],
        "missed": r["missed"],
        "missed_frac": r["missed"] / scheduled if scheduled else 0.0,
        "realtime": r["realtime"],
    }


def pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


def windowed(lat_us: list[float]) -> tuple[float, float]:
    """The estimator applied to the driver's snapshots: disjoint 4096-sample windows,
    median of their p50s, mean of their p99s."""
    chunks = [lat_us[i : i + WINDOW] for i in range(0, len(lat_us) - WINDOW + 1, WINDOW)]
    if not chunks:
        chunks = [lat_us]
    return (
        statistics.median(pct(c, 50) for c in chunks),
        statistics.fmean(pct(c, 99) for c in chunks),
    )


def run_echo_phase(args: argparse.Namespace) -> dict:
    with phase_children(args.domain + 1, args.prio) as ch:
        ch.start("echo", self_cmd("echo"))
        p = ch.start(
            "ping",
            self_cmd("ping", "--duration", str(args.duration), "--prio", str(args.prio)),
            stdout=subprocess.PIPE,
        )
        pids = {n: q.pid for n, q in ch.procs.items()}
        # CPU over the measurement: sample after the warm-up (ping waits for matching + 2 s)
        time.sleep(4.0)
        t0, c0 = time.monotonic(), {n: cpu_ticks(pid) for n, pid in pids.items()}
        time.sleep(max(0.0, args.duration - 4.0))
        t1, c1 = time.monotonic(), {n: cpu_ticks(pid) for n, pid in pids.items()}
        out, _ = p.popen.communicate(timeout=args.duration + STARTUP_TIMEOUT_S + 10)
        r = json.loads(out.strip().splitlines()[-1])
    lat = [x / 1e3 for x in r["lat_ns"]]
    w50, w99 = windowed(lat)
    scheduled = r["cycles"] + r["missed"]
    return {
        "rate": r["cycles"] / r["elapsed"],
        "missed": r["missed"],
        "missed_frac": r["missed"] / scheduled if scheduled else 0.0,
        "answered": r["answered"] / max(1, r["sent"]),
        "ontime": float("nan"),
        "p50": w50,
        "p99": w99,
        "p50_exact": pct(lat, 50),
        "p99_exact": pct(lat, 99),
        "cpu": {n: 100.0 * (c1[n] - c0[n]) / CLK_TCK / (t1 - t0) for n in pids},
    }


def _f(status: dict, key: str) -> float:
    return float(status[key])


def _median_of(snaps: list[dict], key: str) -> float:
    vals = [float(s[key]) for s in snaps if key in s]
    return statistics.median(vals) if vals else float("nan")


def _mean_of(snaps: list[dict], key: str) -> float:
    vals = [float(s[key]) for s in snaps if key in s]
    return statistics.fmean(vals) if vals else float("nan")


def _stop_recorder(p: Child) -> dict:
    """SIGINT the recorder, wait for it to drain and close the bag: its summary."""
    p.signal(signal.SIGINT)
    try:
        out, _ = p.popen.communicate(timeout=RECORDER_STOP_S)
    except subprocess.TimeoutExpired:
        return {"error": f"recorder did not end within {RECORDER_STOP_S:g} s"}
    for line in reversed(out.strip().splitlines()):
        if line.startswith('{"recording"'):
            return json.loads(line)["recording"]
    return {"error": f"no summary from the recorder (exit {p.returncode})"}


def run_graph_phase(args: argparse.Namespace, layout: str) -> dict:
    domain = args.domain + 2 + GRAPH_PHASES.index(layout)
    prio = ["-p", f"realtime_priority:={args.prio}"] if args.prio else []
    drv = ["--ros-args", "--params-file", "config/driver.yaml", *prio]
    ctl_args = ["-p", f"{NodeNames.CONTROLLER}:assembly:={args.assembly}"]
    recorder = None
    summary: dict = {}
    out = Path(tempfile.mkdtemp(prefix="graph_latency_")) / "bag"
    try:
        with phase_children(domain, args.prio) as ch:
            mon = ch.start("monitor", self_cmd("monitor"), stdout=subprocess.PIPE)
            if layout == "composed":
                ch.start(
                    "container",
                    [
                        str(BIN / "container"),
                        "--ve",
                        "viscous",
                        "--no-task",
                        "--params-file",
                        "config/driver.yaml",
                        "--params-file",
                        "config/controller.yaml",
                        "--params-file",
                        "config/ve.yaml",
                        "--ros-args",
                        *prio,
                        *ctl_args,
                    ],
                )
            else:
                if layout == "separate+recorder":
                    recorder = ch.start(
                        "recorder",
                        [str(BIN / "recorder"), "--out", str(out), "--progress", "3600"],
                        stdout=subprocess.PIPE,
                    )
                ch.start("driver", [str(BIN / "driver"), *drv])
                ch.start(
                    "controller",
                    [
                        str(BIN / "controller"),
                        "--ros-args",
                        "--params-file",
                        "config/controller.yaml",
                        *ctl_args,
                    ],
                )
                ch.start(
                    "viscous",
                    [str(BIN / "viscous"), "--ros-args", "--params-file", "config/ve.yaml"],
                )
            pids = {n: p.pid for n, p in ch.procs.items() if n != "monitor"}
            lines: list[tuple[dict, dict[str, int]]] = []
            alarm = threading.Timer(STARTUP_TIMEOUT_S + args.duration + 15, mon.popen.kill)
            alarm.start()  # bounded even if /diagnostics never comes
            try:
                start = None
                for line in mon.stdout:  # type: ignore[union-attr]
                    snap = json.loads(line)
                    st = snap["status"]
                    if "bam_driver: loop" not in st or "bam_driver: state" not in st:
                        continue
                    ticks = {n: cpu_ticks(pid) for n, pid in pids.items()}
                    if start is None:
                        # warm-up: loop running ≥ 3 s and commands flowing (VE matched too)
                        if (
                            _f(st["bam_driver: loop"], "cycles") >= 3000
                            and _f(st["bam_driver: state"], "commands") > 1000
                        ):
                            start = snap["t"]
                            lines.append((snap, ticks))
                        continue
                    lines.append((snap, ticks))
                    if snap["t"] >= start + args.duration:
                        break
            finally:
                alarm.cancel()
            if start is None or len(lines) < 2:
                raise RuntimeError(f"{layout}: no driver diagnostics within the timeout")
            if recorder is not None:
                summary = _stop_recorder(recorder)
        check = recording_lost(out) if recorder is not None and "error" not in summary else {}
    finally:
        shutil.rmtree(out.parent, ignore_errors=True)
    (s0, k0), (s1, k1) = lines[0], lines[-1]
    dt = s1["t"] - s0["t"]
    L0, L1 = s0["status"]["bam_driver: loop"], s1["status"]["bam_driver: loop"]
    S0, S1 = s0["status"]["bam_driver: state"], s1["status"]["bam_driver: state"]
    cycles = _f(L1, "cycles") - _f(L0, "cycles")
    missed = _f(L1, "missed") - _f(L0, "missed")
    cmds = _f(S1, "commands") - _f(S0, "commands")
    late = _f(S1, "late_commands") - _f(S0, "late_commands")
    chosen, ctl_chosen, t_next = [], [], s0["t"] + SNAP_GAP_S
    for snap, _ in lines[1:]:
        if snap["t"] >= t_next:
            chosen.append(snap["status"]["bam_driver: state"])
            ctl_chosen.append(snap["status"].get("bam_controller: state", {}))
            t_next = snap["t"] + SNAP_GAP_S
    ctl = s1["status"].get("bam_controller: state", {})
    cpu = {n: 100.0 * (k1[n] - k0[n]) / CLK_TCK / dt for n in pids}
    res = {
        "rate": cycles / dt,
        "missed": int(missed),
        "missed_frac": missed / (cycles + missed) if cycles + missed else 0.0,
        "answered": cmds / cycles,
        "ontime": (cmds - late) / cycles,
        "p50": statistics.median(_f(s, "latency_p50_us") for s in chosen),
        "p99": statistics.fmean(_f(s, "latency_p99_us") for s in chosen),
        "windows": len(chosen),
        "exec_p50": _f(L1, "exec_p50_us"),
        "exec_p99": _f(L1, "exec_p99_us"),
        "step_p50": float(ctl.get("step_p50_us", "nan")),
        "assembly": ctl.get("assembly", "?"),
        "ve_age_p50": _median_of(ctl_chosen, "ve_age_p50_us"),
        "ve_age_p99": _mean_of(ctl_chosen, "ve_age_p99_us"),
        "realtime": L1.get("realtime_sched_fifo"),
        "cpu": {n: v for n, v in cpu.items() if n != "recorder"},
    }
    if recorder is not None:
        res["cpu_recorder"] = cpu.get("recorder", float("nan"))
        res["recording"] = summary
        res["bag_check"] = check
    return res


def recording_lost(bag: Path) -> dict:
    """What the recording lost of the driver's samples, from the bag itself: between the first
    and the last driver loop status in it (header stamps t_a, t_b: the node clock, as the
    samples' stamps), the driver published ``cycles(t_b) − cycles(t_a)`` joint states; the bag
    holds those stamped in (t_a, t_b]. Exact up to the one cycle in flight at each status
    (``tolerance``)."""
    from bam_session.bag_arrays import open_reader
    from bam_session.session_bag import deserialize, header_stamp_ns

    loop = f"{NodeNames.DRIVER}: loop"
    statuses: list[tuple[int, int]] = []  # (header stamp ns, cumulative cycles)
    stamps: list[int] = []
    reader = open_reader(bag)
    try:
        conns = [c for c in reader.connections if c.topic in (Topics.DIAGNOSTICS, *DRIVER_STREAMS)]
        for conn, _t, raw in reader.messages(connections=conns):
            if conn.topic == Topics.JOINT_STATES:
                stamps.append(header_stamp_ns(raw))
            elif conn.topic == Topics.DIAGNOSTICS:
                arr = deserialize(raw, conn.msgtype)
                for st in arr.status:
                    if st.name == loop:
                        cycles = {kv.key: kv.value for kv in st.values}.get("cycles")
                        if cycles is not None:
                            stamp = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
                            statuses.append((stamp, int(cycles)))
    finally:
        reader.close()
    if len(statuses) < 2:
        return {"error": "fewer than two driver loop statuses in the bag"}
    (t_a, c_a), (t_b, c_b) = min(statuses), max(statuses)
    held = sum(1 for t in stamps if t_a < t <= t_b)
    return {"published": c_b - c_a, "recorded": held, "lost": c_b - c_a - held, "tolerance": 2}


def goals_of(res: dict) -> list[tuple[str, float, str, bool]]:
    """Every performance goal the results can judge: (text, value, unit, met)."""
    goals: list[tuple[str, float, str, bool]] = []
    loop, e = res.get("loop"), res.get("echo")

    def add(text: str, value: float, unit: str, ok: bool) -> None:
        goals.append((text, value, unit, ok))

    for name in GRAPH_PHASES:
        r = res.get(name)
        if r and loop:
            ratio = r["rate"] / loop["rate"]
            add(f"{name}: driver rate ≥ 0.98× bare loop", ratio, "×", ratio >= 0.98)
    for name, answered, ontime, p50_ratio, p99_ratio, cpu_max in (
        ("composed", 0.999, 0.995, 1.3, None, 55.0),
        ("separate", 0.995, 0.98, 1.5, 1.5, 90.0),
    ):
        r = res.get(name)
        if not r:
            continue
        add(
            f"{name}: ≥ {100 * answered:g} % answered",
            100 * r["answered"],
            "%",
            r["answered"] >= answered,
        )
        add(f"{name}: ≥ {100 * ontime:g} % on time", 100 * r["ontime"], "%", r["ontime"] >= ontime)
        if e:
            ratio = r["p50"] / e["p50"]
            add(f"{name}: p50 ≤ {p50_ratio:g}× bare echo p50", ratio, "×", ratio <= p50_ratio)
            if p99_ratio is not None:
                ratio = r["p99"] / e["p99"]
                add(f"{name}: p99 ≤ {p99_ratio:g}× bare echo p99", ratio, "×", ratio <= p99_ratio)
        total = sum(r["cpu"].values())
        add(f"{name}: graph ≤ {cpu_max:g} % of one core", total, "%", total <= cpu_max)
    r = res.get("separate+recorder")
    if r:
        add(
            "separate+recorder: ≤ 1 % of cycles skipped",
            100 * r["missed_frac"],
            "%",
            r["missed_frac"] <= 0.01,
        )
        check = r["bag_check"]
        lost = check.get("lost", float("nan"))
        tol = check.get("tolerance", 0)
        add(f"separate+recorder: recording lost 0 (±{tol}) samples", lost, "", abs(lost) <= tol)
    return goals


def report(res: dict, args: argparse.Namespace) -> None:
    print(
        f"\ngraph_latency: {args.duration:g} s per phase at 1 kHz, "
        f"realtime_priority {args.prio}, {os.cpu_count()} CPUs, controller assembly "
        f"{args.assembly}"
    )
    hdr = (
        f"{'phase':<17} {'rate Hz':>8} {'missed':>13} {'answered':>9} {'on time':>8} "
        f"{'p50 ms':>7} {'p99 ms':>7}  CPU % of one core"
    )
    print(hdr)
    print("-" * len(hdr))
    for name in PHASES:
        r = res.get(name)
        if r is None:
            continue
        ans = f"{100 * r['answered']:.2f}%" if "answered" in r else "—"
        ont = (
            f"{100 * r['ontime']:.2f}%"
            if r.get("ontime") == r.get("ontime") and "ontime" in r
            else "—"
        )
        p50 = f"{r['p50'] / 1e3:.3f}" if "p50" in r else "—"
        p99 = f"{r['p99'] / 1e3:.3f}" if "p99" in r else "—"
        cpu = r.get("cpu", {})
        cpus = (
            (
                " + ".join(f"{n} {v:.0f}" for n, v in cpu.items())
                + (f" = {sum(cpu.values()):.0f}" if len(cpu) > 1 else "")
            )
            if cpu
            else "—"
        )
        if "cpu_recorder" in r:
            cpus += f" (+ recorder {r['cpu_recorder']:.0f})"
        missed = f"{r['missed']} ({100 * r['missed_frac']:.2f}%)"
        print(
            f"{name:<17} {r['rate']:>8.1f} {missed:>13} {ans:>9} {ont:>8} {p50:>7} {p99:>7}  {cpus}"
        )
    e = res.get("echo")
    if e:
        print(
            f"echo exact whole-run percentiles: p50 {e['p50_exact'] / 1e3:.3f} ms, "
            f"p99 {e['p99_exact'] / 1e3:.3f} ms"
        )
    for name in GRAPH_PHASES:
        r = res.get(name)
        if r:
            print(
                f"{name}: driver cycle exec p50 {r['exec_p50']:.0f} µs p99 "
                f"{r['exec_p99']:.0f} µs, controller step p50 {r['step_p50']:.0f} µs, "
                f"assembly {r['assembly']}, VE-force age p50 {r['ve_age_p50'] / 1e3:.2f} ms "
                f"p99 {r['ve_age_p99'] / 1e3:.2f} ms, SCHED_FIFO {r['realtime']}, "
                f"{r['windows']} latency windows"
            )
    r = res.get("separate+recorder")
    if r:
        rec, check = r["recording"], r["bag_check"]
        if "error" in rec:
            print(f"recording: {rec['error']}")
        else:
            print(
                f"recording (recorder's summary, by stamps; the driver skipped "
                f"{rec['driver_skipped']} cycles while it recorded): "
                f"{'complete' if rec['complete'] else 'INCOMPLETE'}"
            )
            for topic, st in rec["streams"].items():
                print(
                    f"  {topic}: {st['received']} received, {st['missing']} missing, "
                    f"{st['duplicates']} duplicate, {st['reordered']} reordered"
                )
        if "error" in check:
            print(f"bag check: {check['error']}")
        elif check:
            print(
                f"bag check: the driver published {check['published']} joint states between "
                f"its first and last recorded loop status, the bag holds {check['recorded']}: "
                f"lost {check['lost']} (±{check['tolerance']})"
            )
    goals = goals_of(res)
    if goals:
        print("\ngoals:")
        for text, value, unit, ok in goals:
            print(f"  {'met    ' if ok else 'NOT met'}  {text:<48} {value:8.3f} {unit}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds measured per phase")
    ap.add_argument("--only", default=",".join(PHASES), help="comma-separated phases to run")
    ap.add_argument(
        "--prio",
        type=int,
        default=0,
        help="SCHED_FIFO priority for the driver and the baselines' loops (0 = off)",
    )
    ap.add_argument(
        "--domain",
        type=int,
        default=60 + os.getpid() % 30,
        help="first ROS_DOMAIN_ID (phases use this .. +4)",
    )
    ap.add_argument(
        "--assembly",
        default="auto",
        choices=ASSEMBLY_POLICIES,
        help="the controller's assembly parameter in the graph phases (default auto)",
    )
    ap.add_argument("--json", default="", help="also write the results to this file")
    ap.add_argument("--role", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "loop":
        role_loop(args.duration, args.prio)
        return 0
    if args.role == "echo":
        role_echo()
        return 0
    if args.role == "ping":
        role_ping(args.duration, args.prio)
        return 0
    if args.role == "monitor":
        role_monitor()
        return 0
    phases = [p for p in args.only.split(",") if p]
    res: dict = {}
    runners = {
        "loop": run_loop_phase,
        "echo": run_echo_phase,
        **{name: (lambda a, n=name: run_graph_phase(a, n)) for name in GRAPH_PHASES},
    }
    for name in PHASES:
        if name in phases:
            print(f"[graph_latency] {name} ...", flush=True)
            res[name] = runners[name](args)
    report(res, args)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
