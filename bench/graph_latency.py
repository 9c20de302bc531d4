"""Whole-graph timing at 1 kHz: composed container vs separate processes, against two baselines.

    tools/loopback-only .venv/bin/python bench/graph_latency.py [--duration 30] [--only PHASES]
                                                                [--prio 80]

Four phases run one after the other in this one invocation, each for ``--duration`` seconds of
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
4. ``separate``: ``driver``, ``controller`` and ``viscous``, one process each.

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
  ``BAM_RT_PRIORITY=P-10`` (whole process, see ``bam_msgs_py.run_node``) for every graph process;
  the baselines get the same (their loop thread at P, the rest at P-10), so ratios stay fair.
- CPU: user+sys ticks of each process from ``/proc/<pid>/stat`` between the same two snapshots,
  as a percentage of one core.

The bench stops by itself: every phase has a start-up timeout, every child is started in its own
process group and is sent SIGINT, then SIGKILL if it has not ended within a few seconds; nothing
is left behind, even on Ctrl-C or an error. Goals (issue 4) are printed met / NOT met at the end.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
PERIOD_NS = 1_000_000
WINDOW = 4096
SNAP_GAP_S = 4.1  # > 4096 samples at 1 kHz: disjoint latency windows
STARTUP_TIMEOUT_S = 30.0
CLK_TCK = os.sysconf("SC_CLK_TCK")
PHASES = ("loop", "echo", "composed", "separate")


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

    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
    from bam_msgs_py.run_node import run_nodes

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
    from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
    from bam_msgs_py.rt_loop import RtLoop
    from bam_msgs_py.run_node import apply_rt_priority_from_env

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
    """Print one JSON line per /diagnostics array that holds a bam_driver status."""
    from diagnostic_msgs.msg import DiagnosticArray

    from bam_msgs_py.qos import STATE_QOS

    rclpy, EventsExecutor, SignalHandlerOptions, Future, _ = _ros_imports()
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_monitor")

    def on_diag(arr: DiagnosticArray) -> None:
        out: dict[str, dict[str, str]] = {}
        for st in arr.status:
            if st.name.startswith(("bam_driver: ", "bam_controller: ")):
                out[st.name] = {kv.key: kv.value for kv in st.values}
        if out:
            print(json.dumps({"t": time.monotonic(), "status": out}), flush=True)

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


class Children:
    """Child processes of one phase: own process groups, always ended (SIGINT, then SIGKILL)."""

    def __init__(self, domain: int, prio: int = 0) -> None:
        self.env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "PYTHONUNBUFFERED": "1"}
        self.env.pop("BAM_RT_PRIORITY", None)
        if prio:  # whole process (executor, DDS threads) SCHED_FIFO just below the loop thread
            self.env["BAM_RT_PRIORITY"] = str(max(1, prio - 10))
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, cmd: list[str], stdout=subprocess.DEVNULL) -> subprocess.Popen:
        p = subprocess.Popen(
            cmd,
            cwd=ROOT,
            env=self.env,
            stdout=stdout,
            stderr=subprocess.DEVNULL,
            text=True,
            start_new_session=True,
        )
        self.procs[name] = p
        return p

    def stop(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGINT)
        deadline = time.monotonic() + 8.0
        for p in self.procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(max(0.1, deadline - time.monotonic()))
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(5.0)


def cpu_ticks(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime (fields 14, 15)


def self_cmd(role: str, *extra: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--role", role, *extra]


def run_loop_phase(args: argparse.Namespace) -> dict:
    ch = Children(args.domain)
    try:
        p = ch.start(
            "loop",
            self_cmd("loop", "--duration", str(args.duration), "--prio", str(args.prio)),
            stdout=subprocess.PIPE,
        )
        out, _ = p.communicate(timeout=args.duration + 30)
        r = json.loads(out.strip().splitlines()[-1])
    finally:
        ch.stop()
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
    ch = Children(args.domain + 1, args.prio)
    try:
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
        out, _ = p.communicate(timeout=args.duration + STARTUP_TIMEOUT_S + 10)
        r = json.loads(out.strip().splitlines()[-1])
    finally:
        ch.stop()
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


def run_graph_phase(args: argparse.Namespace, layout: str) -> dict:
    domain = args.domain + (2 if layout == "composed" else 3)
    ch = Children(domain, args.prio)
    prio = ["-p", f"realtime_priority:={args.prio}"] if args.prio else []
    drv = ["--ros-args", "--params-file", "config/driver.yaml", *prio]
    try:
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
                    *(["--ros-args", *prio] if prio else []),
                ],
            )
        else:
            ch.start("driver", [str(BIN / "driver"), *drv])
            ch.start(
                "controller",
                [str(BIN / "controller"), "--ros-args", "--params-file", "config/controller.yaml"],
            )
            ch.start(
                "viscous", [str(BIN / "viscous"), "--ros-args", "--params-file", "config/ve.yaml"]
            )
        pids = {n: p.pid for n, p in ch.procs.items() if n != "monitor"}
        lines: list[tuple[dict, dict[str, int]]] = []
        ctl: dict[str, str] = {}
        alarm = threading.Timer(STARTUP_TIMEOUT_S + args.duration + 15, mon.kill)
        alarm.start()  # bounded even if /diagnostics never comes
        try:
            start = None
            for line in mon.stdout:  # type: ignore[union-attr]
                snap = json.loads(line)
                st = snap["status"]
                if start is not None and "bam_controller: state" in st:
                    ctl = st["bam_controller: state"]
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
    finally:
        ch.stop()
    (s0, k0), (s1, k1) = lines[0], lines[-1]
    dt = s1["t"] - s0["t"]
    L0, L1 = s0["status"]["bam_driver: loop"], s1["status"]["bam_driver: loop"]
    S0, S1 = s0["status"]["bam_driver: state"], s1["status"]["bam_driver: state"]
    cycles = _f(L1, "cycles") - _f(L0, "cycles")
    missed = _f(L1, "missed") - _f(L0, "missed")
    cmds = _f(S1, "commands") - _f(S0, "commands")
    late = _f(S1, "late_commands") - _f(S0, "late_commands")
    chosen, t_next = [], s0["t"] + SNAP_GAP_S
    for snap, _ in lines[1:]:
        if snap["t"] >= t_next:
            chosen.append(snap["status"]["bam_driver: state"])
            t_next = snap["t"] + SNAP_GAP_S
    return {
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
        "realtime": L1.get("realtime_sched_fifo"),
        "cpu": {n: 100.0 * (k1[n] - k0[n]) / CLK_TCK / dt for n in pids},
    }


def report(res: dict, args: argparse.Namespace) -> None:
    print(
        f"\ngraph_latency: {args.duration:g} s per phase at 1 kHz, "
        f"realtime_priority {args.prio}, {os.cpu_count()} CPUs"
    )
    hdr = (
        f"{'phase':<10} {'rate Hz':>8} {'missed':>8} {'answered':>9} {'on time':>8} "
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
        missed = f"{r['missed']} ({100 * r['missed_frac']:.2f}%)"
        print(
            f"{name:<10} {r['rate']:>8.1f} {missed:>8} {ans:>9} {ont:>8} {p50:>7} {p99:>7}  {cpus}"
        )
    e = res.get("echo")
    if e:
        print(
            f"echo exact whole-run percentiles: p50 {e['p50_exact'] / 1e3:.3f} ms, "
            f"p99 {e['p99_exact'] / 1e3:.3f} ms"
        )
    for name in ("composed", "separate"):
        r = res.get(name)
        if r:
            print(
                f"{name}: driver cycle exec p50 {r['exec_p50']:.0f} µs p99 "
                f"{r['exec_p99']:.0f} µs, controller step p50 {r['step_p50']:.0f} µs, "
                f"SCHED_FIFO {r['realtime']}, {r['windows']} latency windows"
            )
    loop = res.get("loop")
    goals: list[tuple[str, float, str, bool]] = []
    for name in ("composed", "separate"):
        r = res.get(name)
        if r and loop:
            ratio = r["rate"] / loop["rate"]
            goals.append((f"{name}: driver rate ≥ 0.98× bare loop", ratio, "×", ratio >= 0.98))
    c = res.get("composed")
    if c:
        goals.append(
            ("composed: 100 % answered", 100 * c["answered"], "%", c["answered"] >= 0.99995)
        )
        goals.append(("composed: latency p50 ≤ 0.4 ms", c["p50"] / 1e3, "ms", c["p50"] <= 400))
        if e:
            ratio = c["p99"] / e["p99"]
            goals.append(("composed: p99 ≤ 1.2× bare echo p99", ratio, "×", ratio <= 1.2))
        total = sum(c["cpu"].values())
        goals.append(("composed: whole graph ≤ 60 % of one core", total, "%", total <= 60))
    s = res.get("separate")
    if s:
        goals.append(("separate: ≥ 99 % answered", 100 * s["answered"], "%", s["answered"] >= 0.99))
    if goals:
        print("\ngoals:")
        for text, value, unit, ok in goals:
            print(f"  {'met    ' if ok else 'NOT met'}  {text:<44} {value:8.3f} {unit}")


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
        help="first ROS_DOMAIN_ID (phases use this .. +3)",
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
        "composed": lambda a: run_graph_phase(a, "composed"),
        "separate": lambda a: run_graph_phase(a, "separate"),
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
