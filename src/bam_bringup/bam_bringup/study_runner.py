"""``bam study STUDY.yaml``: a study run on the live graph, trial by trial, into one bag.

The study file and its order are :mod:`bam_experiments.study`'s. The runner:

1. starts the session recorder and the graph — driver, controller and task (``graph.layout``:
   composed in one ``container`` without a VE, or one process each), on the simulated BAM in
   lockstep or real time, or over CAN (``graph.backend: can``: the real device, or with
   ``--firmware`` the simulated firmware) — or, with ``--attach``, uses the graph the lab
   already started (``ros2 launch bam_bringup graph.launch.py ve:=none record:=true``);
2. for each trial, in the planned order:

   - swaps the VE the way a lab does: stops the previous VE node process (SIGINT) and starts
     the trial's (``ros2 run bam_virtual_env <kind>`` with its parameters), then waits until the
     graph is settled: the controller sees exactly the VE publishers it should, and
     ``pause_s`` of device time has passed since the last trial;
   - on the real device waits for the operator (Enter; ``--no-wait`` skips it);
   - schedules the trial at a device-time instant T a little ahead: the VE's time origin
     (``time_origin_s``), the dot (the task node's trajectory with ``switch_after_s``: the
     simulated operator follows it from the same sample), the controller's parameters and mode
     (``mode_switch_after_s``) and a restart of its dynamic state as at start-up
     (``restart_after_s``: integrators, brake-gain estimates, ...; a batch trial's fresh
     controller), all set through the nodes' parameter services in one request each;
   - marks the trial in the bag (:class:`bam_msgs_py.study_marks.TrialMark` on
     ``/bam/study/trial``: start at T, end at T + duration, or abort) and shows its progress
     ("trial 3/12 coulomb pitch on: 14/38 s");
   - records the trial as done in ``progress.json``;
3. stops the recorder, then the graph (SIGINT: the driver applies its safe command, motor 0),
   and analyses the bag(s) per trial and per condition.

Ctrl-C at any point stops the device safely (the trial gets an ``abort`` mark) and keeps what
was recorded; ``--resume`` continues in the same output folder from the first unfinished trial,
into a new bag. Every process runs in the caller's network namespace: start it through
``tools/loopback-only``.
"""

from __future__ import annotations

import json
import os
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
from bam_experiments.study import Condition, PlannedTrial, Progress, Study, plan
from bam_msgs_py.config import config_file, executable
from bam_msgs_py.names import Executables, NodeNames
from bam_msgs_py.study_marks import TrialMark

if TYPE_CHECKING:
    from bam_bringup.demo_operator import DemoOperator

LEAD_S = 0.5
"""Device time (s) between scheduling a trial and its first sample: every node has the request
by then (they answer their parameter services within a few ms; a lockstep driver at one times
real time leaves them 0.5 s of wall time)."""
SCHEDULE_ATTEMPTS = 4
"""How often a trial is scheduled again, each time twice as far ahead, before the run fails."""
SETTLE_TIMEOUT_S = 60.0
"""Wall time (s) a VE swap may take until the graph is settled."""
SLOWEST_SPEED = 0.1
"""A trial slower than this fraction of real time counts as hung."""


@dataclass
class StudyOptions:
    """What ``bam study`` runs (the command's options)."""

    out: Path
    seed: int = 0
    attach: bool = False
    resume: bool = False
    no_wait: bool = False
    max_speed: float = 1.0
    """Lockstep at most this many times real time (0: as fast as the graph answers)."""
    sim_config: str | None = None
    """A YAML overriding config/sim.yaml sections (the plant, operator and protocol)."""
    namespace: str = "/"
    """The graph's namespace (``--namespace``): the processes it starts, the operator, and the
    graph ``--attach`` joins."""
    prio: int = 0
    """Real time: SCHED_FIFO ``prio`` for the driver's loop thread and ``prio`` − 10 for every
    process it starts (``BAM_RT_PRIORITY``), where the machine grants it; 0: normal scheduling."""


class StudyInterrupted(Exception):  # noqa: N818 - not an error: Ctrl-C
    """Ctrl-C / SIGTERM during the run."""


def graph_files(study: Study, opts: StudyOptions, first: Condition) -> Path:
    """The graph's ROS params file in ``opts.out`` (driver, controller, task; the VEs get theirs
    per trial): the simulated BAM of ``config/sim.yaml`` with ``--sim-config`` over it (the
    plant and operator of the study's protocol, as ``bam reproduce`` runs them) whose dot
    starts as the first trial's, the controller in mode off. Returns its path."""
    from bam_experiments.protocols import load_config
    from bam_msgs_py.settings import to_dict

    cfg = load_config(opts.sim_config)
    sim = {"plant": to_dict(cfg.sim.plant), "operator": to_dict(cfg.sim.operator)}
    sim["trajectory"] = dict(first.trajectory)
    sim_path = opts.out / "study_sim.yaml"
    sim_path.write_text(yaml.safe_dump(sim, sort_keys=False), encoding="utf-8")
    lock = study.lockstep
    driver: dict[str, Any] = {"sim_config": str(sim_path), "seed": opts.seed, "lockstep": lock}
    if lock:
        driver.update(
            {
                # controller, task and recorder before the first sample (the VEs come and go)
                "lockstep_wait_subscribers": 3,
                "lockstep_max_speed": opts.max_speed,
                "lockstep_wait_recorder": True,
            }
        )
    if study.backend == "can":
        driver.update({"backend": "can"})
    if opts.prio > 0:
        driver["realtime_priority"] = opts.prio
    params = {
        NodeNames.DRIVER: {"ros__parameters": driver},
        NodeNames.CONTROLLER: {"ros__parameters": {"mode": "off", "use_sim_time": lock}},
        NodeNames.TASK: {"ros__parameters": {"sim_config": str(sim_path), "use_sim_time": lock}},
    }
    path = opts.out / "study_params.yaml"
    params = keyed_params(params, opts.namespace)
    path.write_text(yaml.safe_dump(params, sort_keys=False), encoding="utf-8")
    return path


def graph_commands(study: Study, opts: StudyOptions, params: Path) -> list[tuple[str, list[str]]]:
    """(name, argv) of the graph's processes (no VE: the trials bring theirs)."""
    pf = ["--ros-args", "--params-file", str(params), *namespace_args(opts.namespace)]
    if study.layout == "composed":
        lock = ["--lockstep"] if study.lockstep else []
        argv = [executable(*Executables.CONTAINER), "--ve", "none", *lock, "--seed", str(opts.seed)]
        return [("container", [*argv, *pf])]
    return [
        ("controller", [executable(*Executables.CONTROLLER), *pf]),
        ("task", [executable(*Executables.TASK), *pf]),
        ("driver", [executable(*Executables.DRIVER), *pf]),
    ]


def ve_command(cond: Condition, lockstep: bool, namespace: str = "/") -> list[str]:
    """``<kind> --ros-args -p ...``: the trial's VE node process with its parameters."""
    assert cond.ve_kind is not None
    args = [executable(*Executables.virtual_env(cond.ve_kind)), "--ros-args"]
    args += namespace_args(namespace)
    args += ["--params-file", str(config_file("ve.yaml"))]
    for k, v in {**cond.ve_params, "use_sim_time": lockstep}.items():
        args += ["-p", f"{k}:={json.dumps(v) if not isinstance(v, str) else v}"]
    return args


def _mark(study: Study, t: PlannedTrial, event: str, start_ns: int, end_ns: int = -1) -> TrialMark:
    c = t.condition
    return TrialMark(
        event=event,  # type: ignore[arg-type]
        study=study.name,
        session=study.session,
        index=t.index,
        of=t.of,
        condition=c.name,
        repetition=t.repetition,
        axis=c.axis,
        control=c.control,
        ve_kind=c.ve_kind,
        settle_s=c.settle_s,
        duration_s=c.duration_s,
        start_ns=start_ns,
        end_ns=end_ns,
        ve_params=dict(c.ve_params),
        controller=dict(c.controller),
        trajectory=dict(c.trajectory),
    )


class _Runner:
    """One run of the trials from ``first`` on (the module docstring's step 2)."""

    def __init__(
        self,
        study: Study,
        opts: StudyOptions,
        op: DemoOperator,
        procs: ChildProcesses,
        watched: list[str],
        stop: threading.Event,
        progress: Progress,
    ) -> None:
        from bam_control.params import ControllerParams

        self.study, self.opts, self.op, self.procs = study, opts, op, procs
        self.watched, self.stop, self.progress = watched, stop, progress
        self.baseline = ControllerParams.default_file().to_ros_parameters()
        """What a trial's overrides go back to in the next trial (config/controller.yaml)."""
        self._overridden: set[str] = set()
        self._ve: str | None = None  # the running VE process' name
        self._last_end_ns: int | None = None
        self.current: PlannedTrial | None = None
        self.started_ns: int | None = None

    def _check(self) -> None:
        if self.stop.is_set():
            raise StudyInterrupted
        dead = [n for n in self.watched if n in self.procs.procs and not self.procs.alive(n)]
        if dead:
            raise RuntimeError(f"{', '.join(dead)} exited early; see {self.procs.log_dir}")

    def _now_ns(self) -> int:
        self.op.wait_for(lambda: self.op.stamp_ns is not None, "the device time", 60.0, self.stop)
        assert self.op.stamp_ns is not None
        return self.op.stamp_ns

    def _swap_ve(self, t: PlannedTrial) -> None:
        c = t.condition
        if self._ve is not None:
            self.procs.stop(self._ve)
            self._ve = None
        if c.ve_kind is not None:
            self._ve = f"ve-{t.index + 1:02d}-{c.ve_kind}"
            self.procs.start(self._ve, ve_command(c, self.study.lockstep, self.opts.namespace))
        want = 0 if c.ve_kind is None else 1
        vename = None if c.ve_kind is None else f"{NodeNames.virtual_env(c.ve_kind)}: state"

        def settled() -> bool:
            self._check()
            ctl = self.op.statuses.get(f"{NodeNames.CONTROLLER}: state", {})
            if ctl.get("ve_publishers") != str(want):
                return False
            if vename is None:
                return True
            ve = self.op.statuses.get(vename, {})
            return ve.get("published", "0") not in ("0", "")

        self.op.wait_for(settled, f"the graph to settle for {t.label}", SETTLE_TIMEOUT_S, self.stop)
        if self._last_end_ns is not None:
            until = self._last_end_ns + round(self.study.pause_s * 1e9)

            def paused() -> bool:
                self._check()
                return self._now_ns() >= until

            self.op.wait_for(
                paused,
                "the pause between trials",
                SETTLE_TIMEOUT_S + self.study.pause_s / SLOWEST_SPEED,
                self.stop,
            )

    def _schedule(self, t: PlannedTrial) -> int:
        """Schedule ``t`` at a device-time instant ahead (:data:`LEAD_S`, doubled after each
        attempt whose instant had passed before every node had the request: a loaded machine
        in real time; each attempt overrides the last, so the trial starts at the last one's
        instant and what ran before it is part of the pause). Returns the instant (ns)."""
        lead_s = LEAD_S
        for _attempt in range(SCHEDULE_ATTEMPTS):
            start_ns = self._now_ns() + round(lead_s * 1e9)
            self._request(t, start_ns * 1e-9)
            if self._now_ns() < start_ns:
                return start_ns
            print(
                f"\n  {t.label}: the nodes had the request only after its instant "
                f"({lead_s:g} s ahead); scheduling it {2 * lead_s:g} s ahead",
                file=sys.stderr,
                flush=True,
            )
            lead_s *= 2.0
        raise RuntimeError(
            f"{t.label}: scheduled {SCHEDULE_ATTEMPTS} times, each instant had passed when the "
            "nodes had the request (a slow machine: lower --max-speed)"
        )

    def _request(self, t: PlannedTrial, at_s: float) -> None:
        """Ask every node to start ``t`` at device time ``at_s`` (s)."""
        c, op = t.condition, self.op
        if c.ve_kind is not None:
            op.set_parameters(NodeNames.virtual_env(c.ve_kind), {"time_origin_s": at_s})
        op.set_parameters(NodeNames.TASK, {**c.trajectory, "switch_after_s": at_s})
        restore = {k: self.baseline[k] for k in self._overridden - set(c.controller)}
        # the trial starts as a fresh controller would (the batch trial's): its dynamic state
        # (integrators, brake-gain estimates, ...) starts over at T, with the trial's mode
        op.set_parameters(
            NodeNames.CONTROLLER,
            {
                **restore,
                **c.controller,
                "mode": c.control,
                "mode_switch_after_s": at_s,
                "restart_after_s": at_s,
            },
        )
        self._overridden = set(c.controller)

    def _wait_operator(self, t: PlannedTrial) -> None:
        if not self.study.waits_for_operator(self.opts.no_wait):
            return
        print(f"\n  {t.label}: {t.condition.name}; Enter when the user is ready", flush=True)
        line = sys.stdin.readline()
        if not line:
            raise StudyInterrupted

    def run(self, trials: list[PlannedTrial]) -> None:
        for t in trials:
            if t.index in self.progress.done:
                continue
            self.current, self.started_ns = t, None
            self._swap_ve(t)
            self._wait_operator(t)
            start = self._schedule(t)
            self.started_ns = start
            self.op.publish_mark(_mark(self.study, t, "start", start))
            end = start + round(t.condition.duration_s * 1e9)
            self._show(t, start, end)
            self.op.publish_mark(_mark(self.study, t, "end", start, end))
            self._last_end_ns = end
            self.progress.done.append(t.index)
            self.progress.save(self.opts.out)
            self.current = None

    def _show(self, t: PlannedTrial, start: int, end: int) -> None:
        total = t.condition.duration_s
        deadline = time.monotonic() + 60.0 + (total + LEAD_S) / SLOWEST_SPEED
        last = 0.0
        shown = ProgressBar(t.label)
        while True:
            self._check()
            now = self._now_ns()
            done = min(total, max(0.0, (now - start) * 1e-9))
            if now >= end:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"{t.label} took longer than its time-out")
            if time.monotonic() - last >= 1.0:
                shown.text(f"  {t.label}: {done:4.0f}/{total:.0f} s")
                last = time.monotonic()
            time.sleep(0.05)
        shown.finish(f"  {t.label}: {total:4.0f}/{total:.0f} s")

    def abort(self) -> None:
        """Mark the trial under way as aborted (its samples stay in the bag)."""
        t = self.current
        if t is None or self.started_ns is None:
            return
        now = self.op.stamp_ns or self.started_ns
        self.op.publish_mark(_mark(self.study, t, "abort", self.started_ns, now))
        self.progress.aborted.append(t.index)
        self.progress.save(self.opts.out)

    def close(self) -> None:
        if self._ve is not None:
            self.procs.stop(self._ve)
            self._ve = None


def run_study(study: Study, opts: StudyOptions) -> int:
    """The whole run; 0 when every trial ran and the analysis worked, 130 on Ctrl-C."""
    opts.out.mkdir(parents=True, exist_ok=True)
    trials = plan(study)
    progress = (
        Progress.load(opts.out, study, trials) if opts.resume else Progress.start(study, trials)
    )
    if opts.resume and progress.next_index() is None:
        print(f"bam study: every trial in {opts.out} ran already; analysing", flush=True)
        return analyse(study, opts, progress)
    bag = opts.out / f"bag-{len(progress.bags) + 1}"
    progress.bags.append(bag.name)
    progress.save(opts.out)
    procs = ChildProcesses(opts.out)
    if opts.prio > 0:  # inherited by every process the run starts
        from bam_msgs_py.node_process import RT_PRIORITY_ENV  # rclpy: only for a run

        os.environ[RT_PRIORITY_ENV] = str(opts.prio - 10)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    first = next(t for t in trials if t.index not in progress.done)
    timing = "lockstep" if study.lockstep else "real time"
    print(
        f"bam study {study.name!r} (session {study.session or '-'}): {len(trials)} trials, "
        f"{study.order} order, from trial {first.index + 1}; {timing}, backend {study.backend}, "
        f"seed {opts.seed}\n  output: {opts.out}",
        flush=True,
    )
    names: list[str] = []
    interrupted, problems = False, []
    op: DemoOperator | None = None
    runner: _Runner | None = None
    codes: dict[str, int] = {}
    try:
        rec = [executable(*Executables.RECORDER), "--out", str(bag), "--ros-args"]
        rec += [*namespace_args(opts.namespace), "-p"]
        procs.start("recorder", [*rec, f"use_sim_time:={'true' if study.lockstep else 'false'}"])
        if not opts.attach:
            params = graph_files(study, opts, first.condition)
            for name, argv in graph_commands(study, opts, params):
                procs.start(name, argv)
                names.append(name)
        from bam_bringup.demo_operator import DemoOperator  # rclpy: only once the graph runs

        op = DemoOperator("bam_study", namespace=opts.namespace, lockstep=study.lockstep)
        runner = _Runner(study, opts, op, procs, [*names, "recorder"], stop, progress)
        runner.run(trials)
    except (StudyInterrupted, InterruptedError):
        interrupted = True
        print("\n  interrupted: stopping the graph cleanly (motor 0)", file=sys.stderr, flush=True)
    except RuntimeError as exc:
        problems.append(str(exc))
    finally:
        if runner is not None and (interrupted or problems):
            runner.abort()
        if runner is not None:
            runner.close()
        if op is not None:
            time.sleep(0.2)  # the last mark reaches the recorder before it stops
            op.close()
        if "recorder" in procs.procs:
            codes["recorder"] = procs.stop("recorder", grace_s=30.0)
        for name in sorted(names, key=lambda n: n not in ("driver", "container")):
            codes[name] = procs.stop(name)
        for s, h in previous.items():
            signal.signal(s, h)
    for name, code in codes.items():
        if name != "recorder" and code != 0:
            problems.append(f"{name} exited with {code} (log: {opts.out / (name + '.log')})")
    print(f"  graph stopped: {', '.join(f'{n} exit {c}' for n, c in codes.items())}", flush=True)
    for p in problems:
        print(f"bam study: {p}", file=sys.stderr)
    done = len(progress.done)
    print(f"  {done} of {len(trials)} trials done; bags: {', '.join(progress.bags)}", flush=True)
    code = analyse(study, opts, progress)
    if interrupted:
        print(f"  resume with: bam study {study.source} --out {opts.out} --resume", flush=True)
        return 130
    return 1 if problems else code


def analyse(study: Study, opts: StudyOptions, progress: Progress) -> int:
    """The study's bags analysed as ``bam analyze`` does (each bag's report in
    ``<bag>-report/``), then per condition: ``metrics.json`` with ``bam reproduce``'s keys and
    ``report.md`` (:func:`bam_experiments.study_results.study_metrics`,
    :func:`~bam_experiments.study_results.study_report`). 0, or 1 if a bag could not be analysed."""
    from bam_experiments.bag_analysis import analyze_bag, write_report
    from bam_experiments.jsonable import json_ready
    from bam_experiments.study_results import study_metrics, study_report

    results = []
    code = 0
    for name in progress.bags:
        bag = opts.out / name
        if not (bag / "metadata.yaml").is_file():
            continue
        try:
            result, extras = analyze_bag(bag)
            write_report(result, extras, opts.out / f"{name}-report")
        except Exception as exc:  # one bag's failure must not hide the others
            print(f"bam study: {bag}: analysis failed: {exc}", file=sys.stderr)
            code = 1
            continue
        results.append(result)
    metrics = study_metrics(study, results, opts.seed)
    (opts.out / "metrics.json").write_text(
        json.dumps(json_ready(metrics), indent=1) + "\n", encoding="utf-8"
    )
    report = study_report(study, metrics, progress)
    (opts.out / "report.md").write_text(report, encoding="utf-8")
    print(f"\n{report}\nwrote {opts.out / 'report.md'} and {opts.out / 'metrics.json'}")
    return code
