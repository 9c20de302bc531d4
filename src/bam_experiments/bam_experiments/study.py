"""A study on the live graph (``bam study STUDY.yaml``): the study file, its trials in order, and
what was done (no ROS import). The runner that starts nodes and swaps VEs is
:mod:`bam_bringup.study_runner`; this is everything it decides without them.

After PsychoPy's TrialHandler / ExperimentHandler (conditions, repetitions, an ordering method,
participant and session information, per-trial data) and the paper's §4 (trials of a VE on one
axis, control off and on, a settle interval, then the analysed data). A study file (YAML)::

    study:                      # all optional but conditions
      name: paper               # names the study in the bag's trial marks and the report
      session: P01              # participant or session id (--session overrides)
      repetitions: 2            # each condition this many times
      order: randomized         # as_written | randomized | alternate_control | latin_square
      order_seed: 7             # randomized / latin_square: the same seed, the same order
      pause_s: 2.0              # free motion between trials (device time; the VE swap is in it)
      wait_for_operator: auto   # wait for Enter before each trial: auto = on the real device only
    graph:                      # the graph `bam study` starts (not with --attach)
      backend: sim              # sim | can
      lockstep: true            # device time under the driver's control (sim only)
      layout: composed          # composed (driver, controller, task in one process) | separate
    conditions:
      - protocol: viscous       # a trial of config/sim.yaml's protocol: its VE, dot and duration
        axis: pitch
        control: off
      - name: soft wall         # or everything given: the VE and its parameters, the dot, ...
        ve: {kind: wall, params: {stiffness_n_per_m: 800.0}}
        axis: linear
        control: on
        controller: {kp: [3.0, 3.0, 4.0]}   # controller parameter overrides for this trial
        trajectory: {axis: linear, amplitude: 0.2}
        duration_s: 20.0
        settle_s: 3.0

Every key is checked when the file is read (:func:`load_study`): an unknown key, an unknown VE
kind, a parameter outside its range (by the VE's, the controller's and the trajectory's own
specs), a trial without a duration — one line (:class:`StudyError`) before anything moves.

Orders (:func:`plan`): ``as_written`` runs the conditions in the file's order, repetition after
repetition; ``randomized`` shuffles all (condition, repetition) pairs under ``order_seed``;
``alternate_control`` runs each repetition with control off and on alternated, starting with off
in even repetitions and on in odd ones (counterbalanced); ``latin_square`` orders repetition r by
row r of a balanced (Williams) Latin square over the conditions, its rows permuted under
``order_seed``. :class:`Progress` records which trials ran, so ``--resume`` continues from the
first unfinished one.

Over 500 lines because the study file's checks, its orderings, the progress of a run and its
per-condition results are one schema (the trial marks and the report read the same fields).
"""

from __future__ import annotations

import hashlib
import json
import os
import random
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from bam_experiments.analysis import JOINT_UNIT
from bam_experiments.paper import ANALYSED_S

__all__ = [
    "ORDERS",
    "Condition",
    "PlannedTrial",
    "Progress",
    "Study",
    "StudyError",
    "load_study",
    "plan",
    "study_metrics",
    "study_report",
    "williams_square",
]

ORDERS = ("as_written", "randomized", "alternate_control", "latin_square")
BACKENDS = ("sim", "can")
LAYOUTS = ("composed", "separate")
MAX_DURATION_S = 3600.0
"""Longest trial (s): an hour of 1 kHz samples is what one trial's analysis holds comfortably."""

_STUDY_KEYS = (
    "name",
    "session",
    "repetitions",
    "order",
    "order_seed",
    "pause_s",
    "wait_for_operator",
)
_GRAPH_KEYS = ("backend", "lockstep", "layout")
_CONDITION_KEYS = (
    "name",
    "protocol",
    "ve",
    "axis",
    "control",
    "controller",
    "trajectory",
    "duration_s",
    "settle_s",
)


class StudyError(ValueError):
    """A study file that cannot be run: one line naming the file, the place and the reason."""


@dataclass(frozen=True)
class Condition:
    """One condition of a study: what a trial of it shows and runs. ``ve_kind`` None: no VE
    (free motion; the friction trial). ``controller``: parameter overrides (``mode`` is
    ``control``); ``trajectory``: the dot's TrajectoryParams fields, complete."""

    name: str
    axis: str
    control: str
    ve_kind: str | None
    ve_params: Mapping[str, Any]
    controller: Mapping[str, Any]
    trajectory: Mapping[str, Any]
    duration_s: float
    settle_s: float
    protocol: str | None = None
    """The protocol trial it was taken from (``friction``, ``viscous``, ``coulomb``), if any."""

    @property
    def key(self) -> str:
        """``<protocol or VE kind>/<axis>/<control>``: the key of ``bam reproduce``'s metrics."""
        return f"{self.protocol or self.ve_kind or 'none'}/{self.axis}/{self.control}"


@dataclass(frozen=True)
class Study:
    """A checked study file (module docstring)."""

    name: str
    session: str
    repetitions: int
    order: str
    order_seed: int
    pause_s: float
    wait_for_operator: str
    """``auto`` (on the real device only), ``always`` or ``never``."""
    backend: str
    lockstep: bool
    layout: str
    conditions: tuple[Condition, ...]
    source: str = ""
    """The file it was read from."""
    digest: str = ""
    """SHA-256 of the file's text: a resumed run must be the same study."""

    def waits_for_operator(self, no_wait: bool = False) -> bool:
        """Whether each trial waits for the operator's Enter."""
        if no_wait or self.wait_for_operator == "never":
            return False
        return self.wait_for_operator == "always" or self.backend == "can"


@dataclass(frozen=True)
class PlannedTrial:
    """Trial ``index`` (0-based, of ``of``) in the order run: a condition's ``repetition``."""

    index: int
    of: int
    condition: Condition
    repetition: int

    @property
    def label(self) -> str:
        """``trial 3/12 coulomb pitch on``: what the progress line says."""
        c = self.condition
        ve = c.ve_kind or "no VE"
        return f"trial {self.index + 1}/{self.of} {ve} {c.axis} {c.control}"


def _check_keys(where: str, mapping: Mapping[str, Any], known: Sequence[str]) -> None:
    unknown = [k for k in mapping if k not in known]
    if unknown:
        raise StudyError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(known)})")


def _mapping(where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise StudyError(f"{where}: expected a mapping, got {type(value).__name__}")
    return dict(value)


def _number(where: str, value: Any, lo: float, hi: float, integer: bool = False) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(f"{where}: expected a number, got {value!r}")
    if integer and value != int(value):
        raise StudyError(f"{where}: expected a whole number, got {value!r}")
    if not lo <= value <= hi:  # NaN fails too
        raise StudyError(f"{where}: must be in [{lo:g}, {hi:g}], got {value!r}")
    return int(value) if integer else float(value)


def _choice(where: str, value: Any, choices: Sequence[str]) -> str:
    if value not in choices:
        raise StudyError(f"{where}: must be one of {', '.join(choices)}, got {value!r}")
    return str(value)


def _condition(where: str, raw: Any, cfg: Any) -> Condition:
    """One condition, checked against the VE registry and the controller's and trajectory's
    specs; ``cfg`` is the protocol configuration (:func:`bam_experiments.protocols.load_config`)."""
    from bam_control.params import ControllerParams
    from bam_experiments.protocols import EXPERIMENTS, trial_setup
    from bam_msgs_py.settings import SettingsError, merge, to_dict
    from bam_sim.params import TrajectoryParams
    from bam_virtual_env.registry import KINDS, make_params

    c = _mapping(where, raw)
    _check_keys(where, c, _CONDITION_KEYS)
    axis = _choice(f"{where}.axis", c.get("axis", "linear"), ("pitch", "linear"))
    control = c.get("control", "off")
    control = {True: "on", False: "off"}.get(control, control)  # YAML reads bare on/off as bools
    control = _choice(f"{where}.control", control, ("on", "off"))
    protocol = c.get("protocol")
    ve_kind: str | None
    if protocol is not None:
        protocol = _choice(f"{where}.protocol", protocol, EXPERIMENTS)
        try:
            base = trial_setup(cfg, protocol, axis)
        except ValueError as exc:
            raise StudyError(f"{where}: {exc}") from None
        ve_kind, ve_params = base.ve_kind, dict(base.ve_params)
        trajectory, duration, settle = dict(base.trajectory), base.duration_s, base.settle_s
    else:
        ve_kind, ve_params, trajectory = None, {}, dict(to_dict(cfg.sim.trajectory))
        duration, settle = None, float(cfg.protocol["settle_s"])
    if "ve" in c:
        ve = _mapping(f"{where}.ve", c["ve"])
        _check_keys(f"{where}.ve", ve, ("kind", "params"))
        kind = ve.get("kind", ve_kind)
        ve_kind = None if kind in (None, "none") else _choice(f"{where}.ve.kind", kind, KINDS)
        params = _mapping(f"{where}.ve.params", ve.get("params"))
        ve_params = {**ve_params, **params} if kind == (ve_kind or "none") else params
    if ve_kind is not None:
        try:
            make_params(ve_kind, ve_params)
        except (SettingsError, ValueError) as exc:
            raise StudyError(f"{where}.ve.params: {exc}") from None
    trajectory = {**trajectory, **_mapping(f"{where}.trajectory", c.get("trajectory"))}
    try:
        trajectory = to_dict(merge(TrajectoryParams(), trajectory))
    except (SettingsError, ValueError) as exc:
        raise StudyError(f"{where}.trajectory: {exc}") from None
    controller = _mapping(f"{where}.controller", c.get("controller"))
    if "mode" in controller:
        raise StudyError(f"{where}.controller: 'mode' is the condition's control (on/off)")
    try:
        ControllerParams().with_changes(**controller, mode=control)
    except (SettingsError, ValueError) as exc:
        raise StudyError(f"{where}.controller: {exc}") from None
    if "duration_s" in c:
        duration = _number(f"{where}.duration_s", c["duration_s"], 0.0, MAX_DURATION_S)
    if duration is None:
        raise StudyError(f"{where}: no duration_s (and no protocol to take it from)")
    if "settle_s" in c:
        settle = _number(f"{where}.settle_s", c["settle_s"], 0.0, MAX_DURATION_S)
    if not duration > settle + 1.0:
        raise StudyError(
            f"{where}: duration_s {duration:g} s must exceed settle_s + 1 s = {settle + 1.0:g} s"
        )
    cond = Condition(
        name="",
        axis=axis,
        control=control,
        ve_kind=ve_kind,
        ve_params=ve_params,
        controller=controller,
        trajectory=trajectory,
        duration_s=duration,
        settle_s=settle,
        protocol=protocol,
    )
    name = c.get("name", cond.key)
    if not isinstance(name, str) or not name:
        raise StudyError(f"{where}.name: expected a non-empty text, got {name!r}")
    return replace(cond, name=name)


def load_study(
    path: str | Path, session: str | None = None, sim_config: str | Path | None = None
) -> Study:
    """Read and check the study file ``path`` (module docstring); ``session`` replaces the
    file's; ``sim_config`` overrides ``config/sim.yaml`` (its protocol section gives the trials
    named by ``protocol:``). Raises :class:`StudyError` (one line)."""
    import yaml

    from bam_experiments.protocols import load_config
    from bam_msgs_py.settings import SettingsError

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StudyError(f"{p}: not YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(doc, Mapping):
        raise StudyError(f"{p}: expected a mapping with 'conditions'")
    try:
        _check_keys(str(p), doc, ("study", "graph", "conditions"))
        head = _mapping(f"{p}: study", doc.get("study"))
        _check_keys(f"{p}: study", head, _STUDY_KEYS)
        graph = _mapping(f"{p}: graph", doc.get("graph"))
        _check_keys(f"{p}: graph", graph, _GRAPH_KEYS)
        raw = doc.get("conditions")
        if not isinstance(raw, list) or not raw:
            raise StudyError(f"{p}: conditions: expected a non-empty list")
        try:
            cfg = load_config(sim_config)
        except (SettingsError, ValueError, OSError) as exc:
            raise StudyError(f"{p}: the sim config: {exc}") from None
        conditions = tuple(_condition(f"{p}: conditions[{i}]", c, cfg) for i, c in enumerate(raw))
        names = [c.name for c in conditions]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise StudyError(f"{p}: conditions: the name {dup!r} is used twice (name them)")
        backend = _choice(f"{p}: graph.backend", graph.get("backend", "sim"), BACKENDS)
        lockstep = graph.get("lockstep", backend == "sim")
        if not isinstance(lockstep, bool):
            raise StudyError(f"{p}: graph.lockstep: expected true or false, got {lockstep!r}")
        wait = head.get("wait_for_operator", "auto")
        wait = {True: "always", False: "never"}.get(wait, wait)
        study = Study(
            name=str(head.get("name", p.stem)),
            session=str(session if session is not None else head.get("session", "")),
            repetitions=_number(
                f"{p}: study.repetitions", head.get("repetitions", 1), 1, 1000, True
            ),
            order=_choice(f"{p}: study.order", head.get("order", "as_written"), ORDERS),
            order_seed=_number(f"{p}: study.order_seed", head.get("order_seed", 0), 0, 2**32, True),
            pause_s=_number(f"{p}: study.pause_s", head.get("pause_s", 2.0), 0.0, 600.0),
            wait_for_operator=_choice(
                f"{p}: study.wait_for_operator", wait, ("auto", "always", "never")
            ),
            backend=backend,
            lockstep=lockstep,
            layout=_choice(f"{p}: graph.layout", graph.get("layout", "composed"), LAYOUTS),
            conditions=conditions,
            source=str(p),
            digest=hashlib.sha256(text.encode()).hexdigest(),
        )
    except StudyError:
        raise
    if study.lockstep and study.backend == "can":
        raise StudyError(
            f"{p}: graph: lockstep over CAN is for the simulated firmware only; "
            "a real device runs in real time (lockstep: false)"
        )
    return study


def williams_square(n: int) -> list[list[int]]:
    """A balanced Latin square of ``n`` conditions (Williams 1949): every condition once in every
    row and column, and (for even n) every condition directly after every other exactly once.
    Rows are orders of 0..n−1."""
    if n < 1:
        raise ValueError("a Latin square needs at least one condition")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    return [[(x + r) % n for x in first] for r in range(n)]


def _alternate(conds: list[Condition], start_on: bool) -> list[Condition]:
    off = [c for c in conds if c.control == "off"]
    on = [c for c in conds if c.control == "on"]
    first, second = (on, off) if start_on else (off, on)
    out: list[Condition] = []
    while first or second:
        if first:
            out.append(first.pop(0))
        if second:
            out.append(second.pop(0))
    return out


def plan(study: Study) -> list[PlannedTrial]:
    """The study's trials in the order they run (module docstring); deterministic: the same
    study file and ``order_seed`` give the same order."""
    conds = list(study.conditions)
    pairs: list[tuple[Condition, int]] = []
    if study.order == "as_written":
        pairs = [(c, r) for r in range(study.repetitions) for c in conds]
    elif study.order == "randomized":
        pairs = [(c, r) for r in range(study.repetitions) for c in conds]
        random.Random(study.order_seed).shuffle(pairs)
    elif study.order == "alternate_control":
        pairs = [
            (c, r) for r in range(study.repetitions) for c in _alternate(conds, start_on=r % 2 == 1)
        ]
    else:  # latin_square
        rows = williams_square(len(conds))
        random.Random(study.order_seed).shuffle(rows)
        pairs = [(conds[i], r) for r in range(study.repetitions) for i in rows[r % len(rows)]]
    n = len(pairs)
    return [PlannedTrial(i, n, c, r) for i, (c, r) in enumerate(pairs)]


@dataclass
class Progress:
    """What a study run has done, kept as ``progress.json`` in its output folder, so that
    ``--resume`` continues from the first unfinished trial. ``done``: the indices of the trials
    that ran their whole duration; ``bags``: the bag folders of the run and its resumptions, in
    order; ``order``: the planned (condition name, repetition) pairs, which a resumed run must
    match."""

    digest: str
    session: str
    order: list[tuple[str, int]]
    done: list[int] = field(default_factory=list)
    aborted: list[int] = field(default_factory=list)
    bags: list[str] = field(default_factory=list)

    FILE = "progress.json"

    @classmethod
    def start(cls, study: Study, trials: Sequence[PlannedTrial]) -> Progress:
        """A new run's progress."""
        return cls(
            study.digest,
            study.session,
            [(t.condition.name, t.repetition) for t in trials],
        )

    @classmethod
    def load(cls, folder: Path, study: Study, trials: Sequence[PlannedTrial]) -> Progress:
        """The progress of an interrupted run in ``folder``; StudyError unless it is this study,
        session and order."""
        path = folder / cls.FILE
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            prog = cls(
                doc["digest"],
                doc["session"],
                [(str(n), int(r)) for n, r in doc["order"]],
                [int(i) for i in doc["done"]],
                [int(i) for i in doc.get("aborted", [])],
                [str(b) for b in doc["bags"]],
            )
        except FileNotFoundError:
            raise StudyError(f"--resume: no {cls.FILE} in {folder} (nothing to resume)") from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise StudyError(f"--resume: {path} is not a study's progress: {exc}") from None
        if prog.digest != study.digest:
            raise StudyError(f"--resume: {folder} ran another study file (its text changed)")
        if prog.session != study.session:
            raise StudyError(
                f"--resume: {folder} is session {prog.session!r}, not {study.session!r}"
            )
        if prog.order != [(t.condition.name, t.repetition) for t in trials]:
            raise StudyError(f"--resume: {folder} planned another order")
        return prog

    def next_index(self) -> int | None:
        """The first trial not yet done; None when every trial ran."""
        return next((i for i in range(len(self.order)) if i not in self.done), None)

    def save(self, folder: Path) -> None:
        """Write ``progress.json`` atomically (a temporary file renamed over it): a reader, or a
        ``--resume`` after a crash mid-write, sees the old state or the new, never half of one."""
        tmp = folder / f".{self.FILE}.tmp"
        tmp.write_text(json.dumps(asdict(self), indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, folder / self.FILE)


# ------------------------------------------------------------------ results


def _trial_segments(results: Sequence[Mapping[str, Any]]) -> dict[int, Mapping[str, Any]]:
    """The analysed segment of each trial index over the bags (in the order run): a trial that
    ran its whole duration wins over an aborted run of it (an interrupted bag, then --resume)."""
    out: dict[int, Mapping[str, Any]] = {}
    for result in results:
        for seg in result.get("segments", []):
            trial = seg.get("trial")
            if not trial:
                continue
            i = int(trial["index"])
            if i not in out or out[i]["trial"].get("aborted") or not trial.get("aborted"):
                out[i] = seg
    return out


def _numbers(metrics: Mapping[str, Any]) -> dict[str, float]:
    return {
        k: float(v)
        for k, v in metrics.items()
        if isinstance(v, (int, float)) and not isinstance(v, bool)
    }


def study_metrics(
    study: Study, results: Sequence[Mapping[str, Any]], seed: int = 0
) -> dict[str, Any]:
    """The study's ``metrics.json``: per condition, under ``bam reproduce``'s key
    (:attr:`Condition.key`: ``viscous/pitch/off``, ...), the mean of every numeric metric over
    its repetitions that ran whole, ``n``, the sample SD of each (``sd``, None for one) and
    every repetition kept (``repetitions``: trial index, repetition, bag segment metrics);
    aborted or unanalysed trials are listed in ``excluded``. ``results``: ``bam analyze``'s
    result of each bag of the run (:func:`bam_experiments.bag_analysis.analyze_bag`)."""
    import math

    segs = _trial_segments(results)
    by_name: dict[str, list[tuple[int, Mapping[str, Any]]]] = {}
    for i, seg in sorted(segs.items()):
        by_name.setdefault(str(seg["trial"]["condition"]), []).append((i, seg))
    out: dict[str, Any] = {}
    for cond in study.conditions:
        reps, excluded = [], []
        for i, seg in by_name.get(cond.name, []):
            metrics = seg.get("metrics") or {}
            if seg["trial"].get("aborted") or not metrics:
                excluded.append(i)
                continue
            reps.append(
                {"trial": i, "repetition": int(seg["trial"]["repetition"]), **dict(metrics)}
            )
        numeric = [_numbers(r) for r in reps]
        keys = sorted(set.intersection(*(set(n) for n in numeric))) if numeric else []
        keys = [k for k in keys if k not in ("trial", "repetition")]
        mean = {k: sum(n[k] for n in numeric) / len(numeric) for k in keys}
        sd: dict[str, float | None] = {}
        for k in keys:
            if len(numeric) < 2:
                sd[k] = None
                continue
            m = mean[k]
            sd[k] = math.sqrt(sum((n[k] - m) ** 2 for n in numeric) / (len(numeric) - 1))
        out[cond.key] = {
            **mean,
            "condition": cond.name,
            "axis": cond.axis,
            "control": cond.control,
            "ve_kind": cond.ve_kind,
            "n": len(reps),
            "sd": sd,
            "repetitions": reps,
            "excluded": excluded,
        }
    out["_meta"] = {
        "study": study.name,
        "session": study.session,
        "source": study.source,
        "order": study.order,
        "order_seed": study.order_seed,
        "repetitions": study.repetitions,
        "seed": seed,
        "trials_analysed": len(segs),
    }
    return out


_REPORT_METRICS = (
    ("damping_estimate", "damping (N·s/m)", ".2f"),
    ("damping_r2", "R²", ".3f"),
    ("rms_error_joint", "RMS error ({unit})", ".2f"),
    ("itae_paper_length", "ITAE ({unit}·s², on the paper's {paper_s:g} s)", ".0f"),
    ("fc", "F̂c (N)", ".2f"),
    ("b", "B̂ (N·s/m)", ".2f"),
    ("alpha", "α (s/m)", ".2f"),
    ("sigma2", "σ² (N²)", ".2f"),
)


def _cell(entry: Mapping[str, Any], key: str, fmt: str) -> str:
    if key not in entry:
        return "–"
    sd = (entry.get("sd") or {}).get(key)
    value = format(entry[key], fmt)
    return value if sd is None else f"{value} ± {format(sd, fmt)}"


def study_report(study: Study, metrics: Mapping[str, Any], progress: Progress) -> str:
    """The study's ``report.md``: what ran, then per condition its mean ± SD over the
    repetitions (the paper's §4 and Table I/II quantities that apply), control off and on side
    by side; the paper's own numbers are in each bag's report (``bam analyze``)."""
    meta = metrics.get("_meta", {})
    lines = [
        f"# Study {study.name}" + (f", session {study.session}" if study.session else ""),
        "",
        f"{len(progress.order)} trials ({len(study.conditions)} conditions × "
        f"{study.repetitions} repetitions, {study.order} order, order seed "
        f"{study.order_seed}); done {len(progress.done)}, aborted {len(progress.aborted)}; "
        f"bags {', '.join(progress.bags)}; simulation seed {meta.get('seed', '–')}.",
        "",
        "Each value: the mean over the condition's repetitions that ran whole ± their sample SD "
        "(no SD for one repetition); each trial analysed from its settle interval to its end "
        "(the one analysed window of every tool).",
        "",
    ]
    pairs: dict[tuple[str, str], dict[str, Mapping[str, Any]]] = {}
    for cond in study.conditions:
        base = cond.key.rsplit("/", 1)[0]
        pairs.setdefault((base, cond.axis), {})[cond.control] = metrics.get(cond.key, {})
    for (base, axis), by_control in pairs.items():
        unit = JOINT_UNIT.get(axis, "N")  # the paper's unit of the axis: N·m pitch, N linear
        shown = [
            (k, label, fmt)
            for k, label, fmt in _REPORT_METRICS
            if any(k in e for e in by_control.values())
        ]
        lines += [f"## {base}", "", "| | " + " | ".join(by_control) + " |"]
        lines.append("|---|" + "---|" * len(by_control))
        lines.append("| n | " + " | ".join(str(e.get("n", 0)) for e in by_control.values()) + " |")
        for k, label, fmt in shown:
            cells = " | ".join(_cell(e, k, fmt) for e in by_control.values())
            lines.append(f"| {label.format(unit=unit, paper_s=ANALYSED_S)} | {cells} |")
        lines.append("")
    return "\n".join(lines)
