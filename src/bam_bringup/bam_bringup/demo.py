"""The main job (``make demo`` / ``bam demo``): the whole graph on the simulated BAM.

1. Writes the trial's settings into the output folder: the paper's viscous field (44 N·s/m,
   Fig. 4) on one axis, the oscillating-dot trajectory of that trial (``config/sim.yaml``
   ``protocol.viscous.<axis>``), the controller starting in mode ``off`` (the paper's open loop).
2. Starts the session recorder (its own process, MCAP bag) and the graph — driver (sim backend,
   lockstep: reproducible and immune to machine stalls), controller, viscous VE and task — composed
   in one process (``container``) or as separate processes (``--layout separate``).
3. Runs the trial with control off for ``--duration`` seconds of device time and as long again
   with control on: the switch is scheduled through the controller's parameter service at the
   start (``mode: on`` after ``mode_switch_after_s`` = ``--duration``), so it lands on the first
   sample stamped after that device time, and in lockstep the driver ends the run at twice it
   (``lockstep_end_s``): two lockstep runs of a seed record the same samples and give the same
   metrics.
4. Stops the recorder (it stores the nodes' parameters in force in the bag), then the graph
   (SIGINT: every node exits, the driver applies the safe command, motor 0), and checks both.
5. Analyses the bag as ``bam analyze`` does (:mod:`bam_experiments.bag_analysis`, the one
   analysed window): per controller mode the damping regression ± SE and R², RMS force error
   and ITAE (joint units, ITAE on the paper's trial length); prints ``bam analyze``'s table
   beside the paper's numbers,
   then the session's passivity audit (the verdict at the user's port, and the motor's net work
   against the friction dissipated: :func:`bam_experiments.passivity_audit.passivity_audit`),
   and writes ``report.md``, ``metrics.json`` and the figures.

``--backend can`` runs the same trial over CAN frames: ``sim_firmware`` (the simulated device,
its own process, python-can-remote on 127.0.0.1) with the trial's plant and seed, and the driver
with ``backend: can`` against it. In lockstep (default) the firmware is SYNC-clocked (one
plant step per SYNC) and the driver waits for each cycle's replies, with the lab frame map
unchanged: the trial is the sim backend's, frame by frame. ``--realtime`` runs either backend on
the wall clock instead (``can``: the firmware's own clock and the relaxed-timing map of
:mod:`bam_sim.firmware.loopback`; the loopback transport does not keep 1 kHz on two cores with the
graph beside it, so expect stale-frame faults there).

Ctrl-C at any point stops the run the same clean way (and still analyses what was recorded).
Every process runs in the caller's network namespace: start it through ``tools/loopback-only``.
"""

from __future__ import annotations

import datetime as dt
import json
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from bam_bringup.processes import ChildProcesses, keyed_params, namespace_args
from bam_experiments.commands.progress import Progress as ProgressBar
from bam_msgs_py.config import config_file, executable
from bam_msgs_py.names import Executables, NodeNames

if TYPE_CHECKING:
    from bam_bringup.demo_operator import DemoOperator

COMMANDED_DAMPING = 44.0
END_TIMEOUT_S = 30.0
"""Wall time (s) the demo waits for the lockstep driver's word that its last sample is in."""
TIMEOUT_BASE_S = 600.0
"""Wall time (s) a run may take beyond its device time at :data:`SLOWEST_SPEED`."""
SLOWEST_SPEED = 0.1
"""A run slower than this fraction of real time counts as hung (its time-out)."""


@dataclass
class DemoOptions:
    """What ``bam demo`` runs."""

    out: Path
    axis: str = "linear"
    duration_s: float = 20.0
    seed: int = 0
    layout: str = "composed"
    max_speed: float = 1.0
    """Lockstep at most this many times real time (0: as fast as the graph answers). Real time
    leaves the recorder, a separate process, room to keep every sample on a busy machine."""
    timeout_s: float | None = None
    """Wall-time limit of the trial (s); None: :meth:`time_limit_s` from the duration."""
    backend: str = "sim"
    """sim (the driver simulates the BAM) or can (sim_firmware in its own process, over CAN)."""
    realtime: bool = False
    """Real time instead of lockstep."""
    can_port: int = 54721
    """backend can: sim_firmware's ports (main, ft) on 127.0.0.1."""
    transport: str = "remote"
    """backend can: sim_firmware's loopback transport, remote (python-can-remote) or socketcand."""
    namespace: str = "/"
    """The graph's namespace (``--namespace``): every process's nodes, topics and ``/clock``."""

    @property
    def lockstep(self) -> bool:
        return not self.realtime

    @property
    def time_limit_s(self) -> float:
        """The trial's wall-time limit (s): ``timeout_s``, or :data:`TIMEOUT_BASE_S` plus both
        phases' device time at :data:`SLOWEST_SPEED` (a long ``--duration`` is not cut off)."""
        if self.timeout_s is not None:
            return self.timeout_s
        return TIMEOUT_BASE_S + 2.0 * self.duration_s / SLOWEST_SPEED


class DemoInterrupted(Exception):  # noqa: N818 - not an error: Ctrl-C
    """Ctrl-C / SIGTERM during the run."""


def write_trial_files(opts: DemoOptions) -> tuple[Path, Path]:
    """The trial's sim config and ROS params file in ``opts.out``; (sim yaml, params yaml)."""
    base = yaml.safe_load(config_file("sim.yaml").read_text(encoding="utf-8"))
    trial = base["protocol"]["viscous"][opts.axis]
    sim = {k: base[k] for k in ("plant", "operator")}
    sim["trajectory"] = {**base["trajectory"], **trial["trajectory"]}
    sim_path = opts.out / "trial_sim.yaml"
    sim_path.write_text(yaml.safe_dump(sim, sort_keys=False), encoding="utf-8")
    wait_for = 4  # joint-state subscribers before the first sample: controller, VE, task, recorder
    lock = opts.lockstep
    driver: dict[str, Any] = {"sim_config": str(sim_path), "seed": opts.seed, "lockstep": lock}
    if lock:
        # the run ends at a device-time instant: two runs of a seed hold the same samples
        driver.update(
            {
                "lockstep_wait_subscribers": wait_for,
                "lockstep_max_speed": opts.max_speed,
                "lockstep_end_s": 2.0 * opts.duration_s,
                "lockstep_wait_recorder": True,  # the bag starts with the run's first sample
            }
        )
    if opts.backend == "can":
        from bam_sim.firmware.loopback import driver_channels, write_loopback_map

        port = opts.can_port
        can_map = (
            config_file("can_map.yaml")
            if lock
            else write_loopback_map(opts.out / "can_map_loopback.yaml")
        )
        driver.update(
            {
                "backend": "can",
                "can_map": str(can_map),
                # sim_firmware's F/T has no bias, as the sim backend's: no tare before the trial
                "can_ft_bias_free": True,
                **driver_channels(opts.transport, port),
            }
        )
    params = {
        NodeNames.DRIVER: {"ros__parameters": driver},
        NodeNames.CONTROLLER: {"ros__parameters": {"mode": "off", "use_sim_time": lock}},
        NodeNames.virtual_env("viscous"): {
            "ros__parameters": {**{k: v for k, v in trial["ve"].items()}, "use_sim_time": lock}
        },
        NodeNames.TASK: {"ros__parameters": {"sim_config": str(sim_path), "use_sim_time": lock}},
    }
    params_path = opts.out / "trial_params.yaml"
    params = keyed_params(params, opts.namespace)
    params_path.write_text(yaml.safe_dump(params, sort_keys=False), encoding="utf-8")
    return sim_path, params_path


def graph_commands(opts: DemoOptions, params_path: Path) -> list[tuple[str, list[str]]]:
    """(name, argv) of the graph's processes for the chosen layout."""
    pf = ["--ros-args", "--params-file", str(params_path), *namespace_args(opts.namespace)]
    if opts.layout == "composed":
        lock = ["--lockstep"] if opts.lockstep else []
        return [
            (
                "container",
                [
                    executable(*Executables.CONTAINER),
                    "--ve",
                    "viscous",
                    *lock,
                    "--seed",
                    str(opts.seed),
                    *pf,
                ],
            )
        ]
    return [
        ("controller", [executable(*Executables.CONTROLLER), *pf]),
        ("viscous", [executable(*Executables.virtual_env("viscous")), *pf]),
        ("task", [executable(*Executables.TASK), *pf]),
        ("driver", [executable(*Executables.DRIVER), *pf]),
    ]


def _wait_sim_time(
    op: DemoOperator,
    until_s: float,
    procs: ChildProcesses,
    names: list[str],
    stop: threading.Event,
    deadline: float,
    label: str,
) -> None:
    last_print = 0.0
    shown = ProgressBar(label)
    # A lockstep run that ends at until_s may publish its last device time (the decimated
    # actuator state) a few samples before it: the driver's "ended" ends the wait as well.
    while op.sim_time_s < until_s and not op.driver_ended:
        if stop.is_set():
            raise DemoInterrupted
        dead = [n for n in names if not procs.alive(n)]
        if dead:
            raise RuntimeError(f"{', '.join(dead)} exited early; see {procs.log_dir}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"the trial took longer than its time-out ({label})")
        now = time.monotonic()
        if now - last_print >= 2.0:
            frac = min(1.0, op.sim_time_s / until_s)
            bar = "#" * int(30 * frac)
            shown.text(
                f"  {label:<12} [{bar:<30}] {op.sim_time_s:5.1f} / {until_s:.0f} s device time"
            )
            last_print = now
        time.sleep(0.05)
    shown.finish(f"  {label:<12} [{'#' * 30}] {until_s:5.1f} / {until_s:.0f} s device time")


def _wait_log(procs: ChildProcesses, name: str, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while text not in procs.log(name):
        if not procs.alive(name) or time.monotonic() > deadline:
            raise RuntimeError(f"{name} did not start; see {procs.log_dir / (name + '.log')}")
        time.sleep(0.1)


def run_demo(opts: DemoOptions) -> int:
    """The whole main job; exit code 0 when every step worked."""
    opts.out.mkdir(parents=True, exist_ok=True)
    _, params_path = write_trial_files(opts)
    bag = opts.out / "bag"
    procs = ChildProcesses(opts.out)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    graph = graph_commands(opts, params_path)
    names = [n for n, _ in graph]
    interrupted = False
    problems: list[str] = []
    op: DemoOperator | None = None
    timing = "lockstep" if opts.lockstep else "real time"
    print(
        f"bam demo: viscous field {COMMANDED_DAMPING:.0f} N·s/m on the {opts.axis} axis, "
        f"control off then on, {opts.duration_s:.0f} s each (device time, {timing}), "
        f"{opts.layout} graph, backend {opts.backend}, seed {opts.seed}",
        flush=True,
    )
    print(f"  output: {opts.out}", flush=True)
    t_wall = time.monotonic()
    try:
        if opts.backend == "can":
            clock = (
                ["--sync-clocked", "--can-map", str(config_file("can_map.yaml"))]
                if opts.lockstep
                else ["--hold-until-host", "--can-map", str(opts.out / "can_map_loopback.yaml")]
            )
            procs.start(
                "sim_firmware",
                [
                    executable(*Executables.SIM_FIRMWARE),
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(opts.can_port),
                    "--seed",
                    str(opts.seed),
                    "--sim-config",
                    str(opts.out / "trial_sim.yaml"),
                    "--transport",
                    opts.transport,
                    *clock,
                ],
            )
            _wait_log(procs, "sim_firmware", '"event": "ready"', 30.0)
        procs.start(
            "recorder",
            [
                executable(*Executables.RECORDER),
                "--out",
                str(bag),
                "--ros-args",
                "-p",
                f"use_sim_time:={'true' if opts.lockstep else 'false'}",
                *namespace_args(opts.namespace),
            ],
        )
        for name, argv in graph:
            procs.start(name, argv)
        from bam_bringup.demo_operator import DemoOperator  # rclpy: only once the graph runs

        op = DemoOperator(namespace=opts.namespace, lockstep=opts.lockstep)
        deadline = time.monotonic() + opts.time_limit_s
        # The switch is scheduled now, ahead of its device time: the controller steps the first
        # sample stamped after duration_s in mode on, whenever this request arrived.
        op.schedule_controller_mode("on", op.device_stamp_s(opts.duration_s, opts.time_limit_s))
        if op.sim_time_s >= opts.duration_s:
            raise RuntimeError("the mode switch was scheduled after its device time")
        watched = [*names, "recorder"]
        _wait_sim_time(op, opts.duration_s, procs, watched, stop, deadline, "control off")
        _wait_sim_time(op, 2.0 * opts.duration_s, procs, watched, stop, deadline, "control on")
        if opts.lockstep:  # the driver's statuses of its last sample, then the recorder stops
            end = time.monotonic() + END_TIMEOUT_S
            while not op.driver_ended and time.monotonic() < min(end, deadline):
                if stop.is_set():
                    raise DemoInterrupted
                time.sleep(0.05)
            if not op.driver_ended:
                raise RuntimeError("the lockstep driver did not report the end of its run")
    except DemoInterrupted:
        interrupted = True
        print("\n  interrupted: stopping the graph cleanly", file=sys.stderr, flush=True)
    except RuntimeError as exc:
        problems.append(str(exc))
    finally:
        if op is not None:
            op.close()
        codes = {}
        # The recorder first, while the nodes still answer for their parameters in force; then
        # the driver (the device goes safe: motor 0; in the composed layout the container), then
        # the rest.
        if "recorder" in procs.procs:
            codes["recorder"] = procs.stop("recorder", grace_s=30.0)
        for name in sorted(names, key=lambda n: n not in ("driver", "container")):
            if name in procs.procs:
                codes[name] = procs.stop(name)
        if "sim_firmware" in procs.procs:  # after the driver: the device outlives its host
            procs.stop("sim_firmware")
        for s, h in previous.items():
            signal.signal(s, h)
    wall = time.monotonic() - t_wall

    driver_name = "container" if opts.layout == "composed" else "driver"
    driver_ran = driver_name in procs.procs  # not when the graph failed before it started
    driver_log = procs.log(driver_name) if driver_ran else ""
    safe = "safe command applied (motor 0)" in driver_log
    for name, code in codes.items():
        if name != "recorder" and code != 0:
            problems.append(f"{name} exited with {code} (log: {opts.out / (name + '.log')})")
    if driver_ran and not safe:
        problems.append("the driver did not report its safe command at shutdown")
    rec_log = procs.log("recorder") if "recorder" in procs.procs else ""
    summary_line = next((ln for ln in rec_log.splitlines() if ln.startswith('{"recording"')), "")
    recording = json.loads(summary_line)["recording"] if summary_line else None
    if not driver_ran:
        driver_state = "driver not started (the device was never commanded)"
    else:
        driver_state = f"driver safe state {'confirmed (motor 0)' if safe else 'NOT confirmed'}"
    stopped = ", ".join(f"{n} exit {c}" for n, c in codes.items()) or "no node started"
    print(
        f"  graph stopped: {stopped}; {driver_state}; {wall:.0f} s wall",
        flush=True,
    )
    if recording is None:
        if "recorder" in procs.procs:
            problems.append("the recorder wrote no summary")
        return _finish(problems, interrupted)
    streams = recording["streams"]
    print(
        "  recording: "
        + ("complete" if recording["complete"] else "INCOMPLETE")
        + "; "
        + ", ".join(
            f"{t} {s['received']} (missing {s['missing']})"
            for t, s in streams.items()
            if s["received"]
        ),
        flush=True,
    )

    try:
        result, lines, paths = analyse_bag(bag, opts.out)
    except Exception as exc:  # the analysis must say what went wrong, not crash the demo
        problems.append(f"analysis failed: {exc}")
        return _finish(problems, interrupted)
    print()
    for line in lines:
        print(line)
    print(f"\nwrote {', '.join(str(p) for p in paths)} and the bag {bag}")
    ve = result["ve"]
    if (ve["kind"], ve["axis"]) != ("viscous", opts.axis):
        problems.append(
            f"the bag reads as a {ve['kind']} field on the {ve['axis']} axis "
            f"({ve['kind_source']}; {ve['axis_source']}), not the viscous {opts.axis} trial run"
        )
    controls = {s.get("control") for s in result.get("segments", [])}
    if not controls >= {"off", "on"} and not interrupted:
        problems.append("the bag does not hold both an 'off' and an 'on' segment")
    return _finish(problems, interrupted)


def analyse_bag(bag: Path, out: Path) -> tuple[dict[str, Any], list[str], list[Path]]:
    """Step 5: the bag analysed exactly as ``bam analyze BAG`` does (VE and axis detected from
    the bag, every segment over the one analysed window), its report written to ``out``; returns
    (result, the lines the demo prints: the metrics beside the paper's, the table of ``bam
    analyze``'s report line for line, then the passivity audit, and the paths written)."""
    from bam_experiments.bag_analysis import analyze_bag, write_report
    from bam_experiments.session_report import metrics_table, passivity_lines

    result, extras = analyze_bag(bag)
    paths = write_report(result, extras, out)
    return result, [*metrics_table(result), "", *passivity_lines(result)], paths


def _finish(problems: list[str], interrupted: bool) -> int:
    for p in problems:
        print(f"bam demo: {p}", file=sys.stderr)
    if interrupted:
        return 130
    return 1 if problems else 0


def default_out() -> Path:
    """out/demo-<UTC stamp>."""
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
    return Path("out") / f"demo-{stamp}"
