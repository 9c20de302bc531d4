#!/usr/bin/env python3
"""The README's measured numbers, from the commands that measure them (issue #19).

Every measured number of README.md lives in a *block*: the text between
``<!-- numbers: NAME -->`` and ``<!-- /numbers: NAME -->`` (on lines of their own, or inline around
a few words), rendered by the block's template from named values. Every value comes from a
*source*: a command the project already has (``bam reproduce --seed 0``, ``bam sweep --quick``, a
bench script, ``make unit``, ...), run from the repository root under ``tools/loopback-only``
and parsed into named values. The values measured last, each source's with its command, date,
git commit and the machine's load, are committed in ``docs/numbers.json``; nobody edits a
generated number by hand (``test/infra/test_docs_numbers.py`` renders that file and compares).

    tools/loopback-only .venv/bin/python tools/docs_numbers.py COMMAND [--only A,B]

    update   (make docs)        run the sources, write docs/numbers.json, rewrite the README
                                blocks and the sources' files (docs/figures/sweep.md, .png)
    check    (make docs-check)  re-run the sources; name every block whose text a re-run changes
                                (a diff, with the source commands), exit 1
    render   [--check]          no run: the README blocks from docs/numbers.json (--check: exit 1
                                if they differ from the README's)
    list                        the sources, their commands and the blocks they feed

``--only`` names the sources to run (comma-separated); blocks of other sources keep their values.

Values are *exact* or *approximate*. Exact values come from lockstep and batch runs, which are
deterministic under a seed: a re-run must render exactly the same text. Approximate values are
timings and real-time figures: a template must render them with a leading "~" (its format spec
starts with "~"; rendering refuses an approximate value without it and an exact value with it),
and a re-run must stay within the value's stated tolerance (:data:`TIMING`: a factor of 3; the
machine is shared and its load is recorded with each source) or the block is stale. A *manual*
source (the whole ``make test``: too long to re-run every time) runs only when ``--only`` names
it; ``check`` lists it with the date it was last measured.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import difflib
import fnmatch
import hashlib
import json
import os
import re
import shlex
import shutil
import string
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
NUMBERS = ROOT / "docs" / "numbers.json"
LOOPBACK_ONLY = ROOT / "tools" / "loopback-only"
META_KEYS = frozenset({"@date", "@commit", "@load"})
"""Keys of a source's record (not measured values) that templates may name too."""
WIDTH = 100
"""The README's line length (a wrapped block's)."""
OUT = "DIR"
"""In a source's command: the fresh temporary folder the run writes into."""

# ================================================================================== the engine


class NumbersError(Exception):
    """A malformed README block, template or numbers file, or a source that failed."""


@dataclass(frozen=True)
class Tol:
    """How far a re-measured approximate value may move before its block counts as stale: within
    a ``factor`` of the committed value (both ways), or within ``plus_minus`` of it."""

    factor: float | None = None
    plus_minus: float | None = None

    def accepts(self, old: float, new: float) -> bool:
        if self.factor is not None:
            if old == new:
                return True
            if old <= 0.0 or new <= 0.0:
                return False
            return max(old / new, new / old) <= self.factor
        assert self.plus_minus is not None
        return abs(new - old) <= self.plus_minus

    def __str__(self) -> str:
        return f"×{self.factor:g}" if self.factor is not None else f"±{self.plus_minus:g}"


TIMING = Tol(factor=3.0)
"""Wall times and rates on the shared 2-core VM (measured: the same command 2-4× apart with the
other developers' load; each source records the load average it ran under)."""


@dataclass(frozen=True)
class Approx:
    """An approximate value as a template sees it: rendered only with a "~" format spec."""

    value: float


@dataclass
class Run:
    """One finished run of a source's command."""

    out: Path
    """The folder ``DIR`` of the command (its outputs)."""
    stdout: str
    stderr: str
    wall_s: float

    def json(self, name: str) -> Any:
        """A JSON file the command wrote into its folder."""
        return json.loads((self.out / name).read_text(encoding="utf-8"))

    def json_stdout(self) -> Any:
        """The command's stdout as one JSON document."""
        return json.loads(self.stdout)

    def last_json_line(self) -> Any:
        """The last line of stdout that is a JSON object."""
        for line in reversed(self.stdout.splitlines()):
            if line.startswith("{"):
                return json.loads(line)
        raise NumbersError("no JSON line in the output")

    def line(self, pattern: str) -> re.Match[str]:
        """The first match of ``pattern`` (a regular expression) in stdout."""
        m = re.search(pattern, self.stdout, flags=re.MULTILINE)
        if m is None:
            raise NumbersError(f"nothing in the output matches {pattern!r}")
        return m


@dataclass(frozen=True)
class Artifact:
    """A file a source's run writes that is committed too (e.g. docs/figures/sweep.md):
    ``update`` copies it from the run's folder, ``check`` compares it (when ``checked``; a PNG
    is not byte-stable across library versions, so only its Markdown twin is)."""

    produced: str
    """Path in the run's folder."""
    committed: str
    """Path in the repository."""
    checked: bool = True


@dataclass(frozen=True)
class Source:
    """A command that measures values, and how its output becomes named values."""

    name: str
    command: str
    """As a user types it from the repository root (``bam ...``, ``python bench/...``, ``make
    ...``); ``DIR`` is a fresh temporary folder. It runs under tools/loopback-only with the
    virtualenv's ``bam`` and ``python``."""
    parse: Callable[[Run], dict[str, Any]]
    about: str
    approx: Mapping[str, Tol] = field(default_factory=dict)
    """Approximate values: key (an fnmatch pattern) → tolerance. ``wall_s`` and ``wall_min`` (the
    command's wall time, which every source records) are always approximate (:data:`TIMING`)."""
    files: Mapping[str, str] = field(default_factory=dict)
    """Files written into ``DIR`` before the run (e.g. a ``--sim-config`` override)."""
    artifacts: tuple[Artifact, ...] = ()
    manual: bool = False
    """Run only when ``--only`` names it (too slow to re-run every time)."""
    timeout_s: float = 1800.0

    def tolerance(self, key: str) -> Tol | None:
        if key in ("wall_s", "wall_min"):
            return TIMING
        for pattern, tol in self.approx.items():
            if fnmatch.fnmatchcase(key, pattern):
                return tol
        return None

    def argv(self, out: Path) -> list[str]:
        words = [str(out) if w == OUT else w for w in shlex.split(self.command)]
        words = [w.replace(OUT + "/", f"{out}/") for w in words]
        exe = {"bam": str(Path(sys.executable).parent / "bam"), "python": sys.executable}
        return [str(LOOPBACK_ONLY), exe.get(words[0], words[0]), *words[1:]]


Template = str | Callable[["Values"], str]


@dataclass(frozen=True)
class Block:
    """A README region and the template that renders it. A template is a ``str.format`` string
    whose fields name values as ``{source.key:spec}`` (``{reproduce.wall_s:~.0f}``), or a function
    of :class:`Values` (for lists and conditions) that formats through :meth:`Values.fmt`."""

    name: str
    template: Template
    inline: bool = False
    """Markers around a few words inside a line; else on lines of their own around lines."""
    source: str = ""
    """A string template's ``{.key}`` fields name this source's values."""
    wrap: bool = False
    """A multi-line block whose text is one paragraph, filled to :data:`WIDTH` columns."""


class Values:
    """The values blocks are rendered from (``{source: {key: value}}``), recording which ones a
    rendering used (so a stale value names its blocks, and a block its sources)."""

    def __init__(self, data: Mapping[str, Mapping[str, Any]], sources: Mapping[str, Source]):
        self._data, self._sources = data, sources
        self.used: set[tuple[str, str]] = set()

    def _lookup(self, ref: str) -> tuple[Any, Tol | None]:
        name, _, key = ref.partition(".")
        if name not in self._sources:
            raise NumbersError(f"{ref}: no source {name!r}")
        if name not in self._data or key not in self._data[name]:
            raise NumbersError(f"{ref}: no value {key!r} measured by source {name!r}")
        self.used.add((name, key))
        return self._data[name][key], self._sources[name].tolerance(key)

    def __call__(self, ref: str) -> Any:
        """The raw value ``source.key`` (for a function template's loops and conditions)."""
        return self._lookup(ref)[0]

    def field(self, ref: str) -> Any:
        """``source.key`` as a format field sees it (an approximate one wrapped in Approx)."""
        value, tol = self._lookup(ref)
        return Approx(float(value)) if tol is not None else value

    def fmt(self, template: str, source: str = "", **local: Any) -> str:
        """``template`` formatted with these values (and ``local`` names, e.g. a loop's row); a
        field ``{.key}`` names ``source``'s value ``key``."""
        return _Formatter(self, source, local).format(template)


class _Formatter(string.Formatter):
    def __init__(self, values: Values, source: str, local: Mapping[str, Any]):
        self.values, self.source, self.local = values, source, local

    def get_field(self, field_name: str, args: Sequence[Any], kwargs: Mapping[str, Any]) -> Any:
        if field_name.startswith("."):
            if not self.source:
                raise NumbersError(f"{{{field_name}}}: no default source for '.'")
            field_name = self.source + field_name
        first = re.match(r"[^.\[]*", field_name)
        if first is not None and first.group(0) in self.local:
            return super().get_field(field_name, args, self.local)
        return self.values.field(field_name), field_name

    def format_field(self, value: Any, format_spec: str) -> str:
        if isinstance(value, Approx):
            if not format_spec.startswith("~"):
                raise NumbersError(
                    f"an approximate value ({value.value:g}) rendered without '~' in its format "
                    f"spec {format_spec!r}"
                )
            return "~" + format(value.value, format_spec[1:])
        if format_spec.startswith("~"):
            raise NumbersError(f"an exact value ({value!r}) rendered with '~' ({format_spec!r})")
        return format(value, format_spec)


def render_block(block: Block, values: Values) -> str:
    """The block's text (no surrounding newlines)."""
    if isinstance(block.template, str):
        text = values.fmt(block.template, block.source)
    else:
        text = block.template(values)
    text = text.strip("\n")
    if block.inline and "\n" in text:
        raise NumbersError(f"inline block {block.name!r} rendered more than one line")
    if block.wrap:
        glued = _UNIT.sub(lambda m: m.group(1) + "\xa0" + m.group(2), " ".join(text.split()))
        glued = _SIGN.sub(lambda m: m.group(1) + "\xa0", glued)
        text = textwrap.fill(glued, WIDTH, break_long_words=False, break_on_hyphens=False)
        text = text.replace("\xa0", " ")
    return text


_UNIT = re.compile(r"(\d|~) (%|N|s|ms|Hz|min|J|N·s/m|N·m|N²|s/m|µs)(?=[\s),;.:]|$)")
"""A number and its unit, which a wrapped line keeps together."""
_SIGN = re.compile(r"(≥|≤|<|>|±|×|→) (?=[\d~])")
"""A sign and the number after it, kept together too."""


# ------------------------------------------------------------------------- README regions

MARKER = re.compile(r"<!-- (/?)numbers: ([^ ]*) -->")


@dataclass(frozen=True)
class Region:
    """Where a block's text is in the README: ``text[start:end]``."""

    name: str
    start: int
    end: int
    inline: bool


def regions(text: str) -> list[Region]:
    """The README's blocks, in order; NumbersError for an unbalanced, nested, misplaced or
    repeated marker."""
    out: list[Region] = []
    open_: tuple[str, re.Match[str]] | None = None
    seen: set[str] = set()
    for m in MARKER.finditer(text):
        closing, name = m.group(1) == "/", m.group(2)
        where = f"README line {text.count(chr(10), 0, m.start()) + 1}"
        if not re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", name):
            raise NumbersError(f"{where}: block name {name!r} is not lower-case-with-dashes")
        if not closing:
            if open_ is not None:
                raise NumbersError(f"{where}: block {name!r} starts inside block {open_[0]!r}")
            if name in seen:
                raise NumbersError(f"{where}: block {name!r} appears twice")
            open_ = (name, m)
            continue
        if open_ is None or open_[0] != name:
            raise NumbersError(f"{where}: end of block {name!r} without its start")
        start_m = open_[1]
        line_start = text.rfind("\n", 0, start_m.start()) + 1
        line_end = text.find("\n", start_m.end())
        same_line = "\n" not in text[start_m.end() : m.start()]
        if same_line:
            if text[line_start : start_m.start()].strip() == "" and (
                text[m.end() : line_end if line_end >= 0 else len(text)].strip() != ""
                or text[start_m.end() : m.start()].strip() != ""
            ):
                raise NumbersError(
                    f"{where}: inline block {name!r} starts a line: a line that starts with "
                    "'<!--' ends the paragraph and is shown as raw HTML (CommonMark's HTML "
                    "block); put a word before it on its line"
                )
            out.append(Region(name, start_m.end(), m.start(), True))
        else:
            own_start = text[line_start : start_m.start()].strip() == "" and (
                text[start_m.end() : line_end].strip() == ""
            )
            end_line_start = text.rfind("\n", 0, m.start()) + 1
            end_line_end = text.find("\n", m.end())
            end_line_end = len(text) if end_line_end < 0 else end_line_end
            own_end = text[end_line_start : m.start()].strip() == "" and (
                text[m.end() : end_line_end].strip() == ""
            )
            if not (own_start and own_end):
                raise NumbersError(
                    f"{where}: the markers of multi-line block {name!r} must be on lines of "
                    "their own"
                )
            out.append(Region(name, line_end + 1, end_line_start, False))
        seen.add(name)
        open_ = None
    if open_ is not None:
        raise NumbersError(f"block {open_[0]!r} has no end marker")
    return out


def block_text(text: str, region: Region) -> str:
    """A region's text as :func:`render_block` renders it."""
    return text[region.start : region.end].strip("\n")


def rewrite(text: str, rendered: Mapping[str, str]) -> str:
    """``text`` with every region's content replaced by its rendering."""
    out, pos = [], 0
    for r in regions(text):
        out.append(text[pos : r.start])
        out.append(rendered[r.name] if r.inline else rendered[r.name] + "\n")
        pos = r.end
    out.append(text[pos:])
    return "".join(out)


# ------------------------------------------------------------------------------- registry ops


@dataclass(frozen=True)
class Registry:
    sources: Mapping[str, Source]
    blocks: Mapping[str, Block]

    @classmethod
    def of(cls, sources: Iterable[Source], blocks: Iterable[Block]) -> Registry:
        s, b = list(sources), list(blocks)
        if len({x.name for x in s}) != len(s) or len({x.name for x in b}) != len(b):
            raise NumbersError("a source or block name is registered twice")
        return cls({x.name: x for x in s}, {x.name: x for x in b})

    def render_all(self, data: Mapping[str, Mapping[str, Any]]) -> dict[str, tuple[str, set[str]]]:
        """Every block's text and the sources it uses, from ``data``."""
        out = {}
        for name, block in self.blocks.items():
            values = Values(data, self.sources)
            try:
                text = render_block(block, values)
            except NumbersError as exc:
                raise NumbersError(f"block {name!r}: {exc}") from None
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                raise NumbersError(f"block {name!r}: {type(exc).__name__}: {exc}") from None
            out[name] = (text, {s for s, _ in values.used})
        return out

    def check_readme(self, text: str) -> list[Region]:
        """The README's regions, each registered, every block present, of its declared kind."""
        found = regions(text)
        names = [r.name for r in found]
        unknown = [n for n in names if n not in self.blocks]
        missing = [n for n in self.blocks if n not in names]
        problems = []
        if unknown:
            problems.append(f"README blocks not registered in tools/docs_numbers.py: {unknown}")
        if missing:
            problems.append(f"registered blocks missing from the README: {missing}")
        for r in found:
            if r.name in self.blocks and self.blocks[r.name].inline != r.inline:
                kind = "inline" if self.blocks[r.name].inline else "multi-line"
                problems.append(f"block {r.name!r} is registered {kind}")
        if problems:
            raise NumbersError("; ".join(problems))
        return found


@dataclass
class Comparison:
    """What a re-run changes: per source the approximate values outside their tolerance and
    the exact values that differ, and the values to render the README from (a committed
    approximate value where the fresh one is within its tolerance)."""

    merged: dict[str, dict[str, Any]]
    moved: dict[str, list[str]]


def compare(
    registry: Registry,
    committed: Mapping[str, Mapping[str, Any]],
    fresh: Mapping[str, Mapping[str, Any]],
) -> Comparison:
    """What ``fresh`` (re-run sources) changes against ``committed``. An exact value moves when it
    differs; an approximate one when it leaves its tolerance, and then every approximate value of
    that source is taken from the re-run (the figures of one run belong together: a table of
    real-time figures is not mixed from two runs). ``wall_min`` moves with ``wall_s``."""
    merged = {k: dict(v) for k, v in committed.items()}
    moved: dict[str, list[str]] = {}
    for name, new in fresh.items():
        src, old = registry.sources[name], committed.get(name, {})
        row = merged.setdefault(name, {})
        notes = []
        timing_moved = False
        for key in sorted((set(old) | set(new)) - META_KEYS - set(DERIVED)):
            if key not in new:
                notes.append(f"{key}: no longer measured (was {old[key]!r})")
                row.pop(key, None)
            elif key not in old:
                notes.append(f"{key}: new value {new[key]!r}")
                row[key] = new[key]
            elif (tol := src.tolerance(key)) is not None:
                if not tol.accepts(float(old[key]), float(new[key])):
                    notes.append(f"{key}: {old[key]:.4g} → {new[key]:.4g}, outside {tol}")
                    timing_moved = True
            elif new[key] != old[key]:
                notes.append(f"{key}: {_short(old[key])} → {_short(new[key])}")
                row[key] = new[key]
        if timing_moved:
            row.update({k: v for k, v in new.items() if src.tolerance(k) is not None})
        if notes:
            moved[name] = notes
    return Comparison(merged, moved)


DERIVED = {"wall_min": "wall_s"}
"""Values computed from another one, which they follow in :func:`compare`."""


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# ---------------------------------------------------------------------------------- running


def git_state() -> dict[str, Any]:
    """HEAD's commit, and the tracked files that differ from it besides the generated ones."""

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout

    generated = {"README.md", str(NUMBERS.relative_to(ROOT))} | {
        a.committed for s in SOURCES for a in s.artifacts
    }
    changed = [
        line[3:]
        for line in git("status", "--porcelain", "--untracked-files=no").splitlines()
        if line[3:] not in generated
    ]
    return {"commit": git("rev-parse", "HEAD").strip(), "modified": changed}


def run_source(src: Source, keep: Path | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run ``src``'s command; (its values, the record's metadata). ``keep``: run in that folder
    (kept) instead of a temporary one."""
    out = keep if keep is not None else Path(tempfile.mkdtemp(prefix=f"bam-numbers-{src.name}-"))
    out.mkdir(parents=True, exist_ok=True)
    try:
        for name, content in src.files.items():
            (out / name).write_text(content, encoding="utf-8")
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                src.argv(out),
                cwd=ROOT,
                env=_child_env(),
                capture_output=True,
                text=True,
                timeout=src.timeout_s,
                stdin=subprocess.DEVNULL,
            )
        except subprocess.TimeoutExpired:
            raise NumbersError(
                f"{src.name}: `{src.command}` took more than {src.timeout_s:g} s"
            ) from None
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
        if proc.returncode != 0:
            tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-15:])
            raise NumbersError(
                f"{src.name}: `{src.command}` exited with {proc.returncode}:\n{tail}"
            )
        run = Run(out, proc.stdout, proc.stderr, wall)
        try:
            values = src.parse(run)
        except (KeyError, IndexError, ValueError, TypeError, NumbersError) as exc:
            raise NumbersError(
                f"{src.name}: cannot read the output of `{src.command}`: "
                f"{type(exc).__name__}: {exc}"
            ) from None
        values = {"wall_s": round(wall, 1), "wall_min": round(wall / 60.0, 2), **values}
        artifacts = {}
        for a in src.artifacts:
            data = (out / a.produced).read_bytes()
            artifacts[a.committed] = {"sha256": hashlib.sha256(data).hexdigest(), "data": data}
        meta = {
            "command": src.command,
            "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            **git_state(),
            "load_avg_1min": [round(load0, 2), round(load1, 2)],
            "cpus": os.cpu_count(),
            "artifacts": artifacts,
        }
        if src.files:
            meta["files"] = dict(src.files)
        return _jsonable(values), meta
    finally:
        if keep is None:
            shutil.rmtree(out, ignore_errors=True)


def _child_env() -> dict[str, str]:
    """This environment without a calling make's flags (``make docs ONLY=...`` must not reach
    the ``make unit`` it runs)."""
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}


def _jsonable(values: Mapping[str, Any]) -> dict[str, Any]:
    """Round-trip through JSON: what the numbers file will hold (tuples become lists)."""
    return json.loads(json.dumps(values))


def load_numbers(path: Path = NUMBERS) -> dict[str, Any]:
    if not path.exists():
        return {"sources": {}}
    return json.loads(path.read_text(encoding="utf-8"))


def committed_values(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Every source's values, and its record's ``@date`` (YYYY-MM-DD), ``@commit`` (10 hex
    digits) and ``@load`` (the higher 1-minute load average of its start and end): a template
    may name them too (e.g. when a manual source was last timed); a re-run never makes them
    stale."""
    return {
        name: {
            **rec["values"],
            "@date": rec["date"][:10],
            "@commit": rec["commit"][:10],
            "@load": max(rec["load_avg_1min"]),
        }
        for name, rec in doc.get("sources", {}).items()
    }


def write_numbers(doc: Mapping[str, Any], path: Path = NUMBERS) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")


def selected(registry: Registry, only: str | None, manual_too: bool = False) -> list[Source]:
    if not only:
        return [s for s in registry.sources.values() if manual_too or not s.manual]
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in registry.sources]
    if unknown:
        raise NumbersError(f"unknown source(s) {unknown}; known: {', '.join(registry.sources)}")
    return [registry.sources[n] for n in names]


def _diff(old: str, new: str, label: str) -> str:
    return "".join(
        difflib.unified_diff(
            (old + "\n").splitlines(keepends=True),
            (new + "\n").splitlines(keepends=True),
            f"README.md ({label}, as committed)",
            f"{label}, re-measured",
        )
    )


def _say(msg: str) -> None:
    print(msg, flush=True)


def _load_note(meta: Mapping[str, Any]) -> str:
    load = max(meta["load_avg_1min"])
    busy = load > (meta.get("cpus") or 1)
    return f"load {load:.1f}" + (" (busy: timings run long)" if busy else "")


ABOUT = (
    "Generated by tools/docs_numbers.py (make docs); do not edit by hand. Each source: its "
    "command (DIR: a temporary folder) and files written into DIR first, when and at which commit "
    "it ran (modified: tracked files that differed from that commit besides the generated ones), "
    "the 1-minute load average at its start and end on this many cpus, the sha256 of the files it "
    "wrote into the repository, and its values."
)


def _rewrite_readme(registry: Registry) -> None:
    """The README's blocks rendered from the numbers file (NumbersError if one cannot be)."""
    text = README.read_text(encoding="utf-8")
    registry.check_readme(text)
    rendered = registry.render_all(committed_values(load_numbers()))
    new_text = rewrite(text, {k: t for k, (t, _) in rendered.items()})
    if new_text != text:
        README.write_text(new_text, encoding="utf-8")


def cmd_update(registry: Registry, only: str | None) -> int:
    doc = load_numbers()
    sources = dict(doc.get("sources", {}))
    failed = []
    for src in selected(registry, only):
        _say(f"[{src.name}] {src.command} ...")
        try:
            values, meta = run_source(src)
        except NumbersError as exc:
            failed.append(src.name)
            _say(f"[{src.name}] FAILED: {exc}")
            continue
        artifacts = meta.pop("artifacts")
        for path, art in artifacts.items():
            (ROOT / path).write_bytes(art["data"])
        old = sources.get(src.name, {}).get("values", {})
        changed = sorted(k for k in values if old.get(k) != values[k] and k != "wall_min")
        sources[src.name] = {
            **meta,
            "artifacts": {p: a["sha256"] for p, a in artifacts.items()},
            "values": values,
        }
        # Saved after every source, the README with it (once every block can be rendered): a
        # later failure keeps what was measured, and a later source (make unit) sees the two
        # agree.
        write_numbers(
            {"about": ABOUT, "sources": {k: sources[k] for k in registry.sources if k in sources}}
        )
        with contextlib.suppress(NumbersError):
            _rewrite_readme(registry)
        _say(
            f"[{src.name}] {values['wall_s']:.0f} s, {_load_note(meta)}; "
            f"{len(changed)} value(s) changed" + (f": {', '.join(changed[:8])}" if changed else "")
        )
    _rewrite_readme(registry)
    _say(f"wrote {NUMBERS.relative_to(ROOT)} and README.md")
    if failed:
        _say(f"FAILED: {', '.join(failed)} (their values are the ones measured before)")
        return 1
    return 0


def cmd_check(registry: Registry, only: str | None) -> int:
    doc = load_numbers()
    committed = committed_values(doc)
    text = README.read_text(encoding="utf-8")
    found = {r.name: r for r in registry.check_readme(text)}
    t0 = time.perf_counter()
    fresh, metas = {}, {}
    failed = []
    chosen = selected(registry, only)
    for src in chosen:
        _say(f"[{src.name}] {src.command} ...")
        try:
            fresh[src.name], metas[src.name] = run_source(src)
        except NumbersError as exc:
            failed.append(str(exc))
            _say(f"[{src.name}] FAILED: {exc}")
            continue
        _say(f"[{src.name}] {fresh[src.name]['wall_s']:.0f} s, {_load_note(metas[src.name])}")
    cmp = compare(registry, committed, fresh)
    stale = 0
    for name, notes in cmp.moved.items():
        _say(f"\nsource {name} (`{registry.sources[name].command}`) measured differently:")
        for n in notes:
            _say(f"  {n}")
    new_render = registry.render_all(cmp.merged)
    for name, (new, used) in new_render.items():
        old = block_text(text, found[name])
        if new != old and used & set(fresh):
            stale += 1
            cmds = "; ".join(f"`{registry.sources[s].command}`" for s in sorted(used & set(fresh)))
            _say(f"\nREADME block {name!r} is stale (from {cmds}):")
            _say(_diff(old, new, f"block {name}").rstrip("\n"))
    for name, meta in metas.items():
        for path, art in meta["artifacts"].items():
            spec = next(a for a in registry.sources[name].artifacts if a.committed == path)
            current = (ROOT / path).read_bytes() if (ROOT / path).exists() else b""
            if spec.checked and art["data"] != current:
                stale += 1
                _say(f"\n{path} is stale (from `{registry.sources[name].command}`):")
                _say(
                    "".join(
                        difflib.unified_diff(
                            current.decode("utf-8", "replace").splitlines(keepends=True),
                            art["data"].decode("utf-8", "replace").splitlines(keepends=True),
                            f"{path} (committed)",
                            f"{path} (re-measured)",
                        )
                    ).rstrip("\n")
                )
    ran = {c.name for c in chosen}
    skipped = [s.name for s in registry.sources.values() if s.name not in ran and not s.manual]
    _say("")
    if skipped:
        _say(f"not re-run (not selected): {', '.join(skipped)}")
    for s in registry.sources.values():
        if s.manual and s.name not in ran:
            rec = doc.get("sources", {}).get(s.name, {})
            _say(
                f"not re-run (manual: ONLY={s.name}): `{s.command}`, last measured "
                f"{rec.get('date', 'never')} at {str(rec.get('commit', '-'))[:10]}"
            )
    total = time.perf_counter() - t0
    if failed or stale:
        _say(
            f"docs-check: {stale} stale block(s) or file(s), {len(failed)} failed source(s) "
            f"in {total:.0f} s; re-measure with `make docs` (ONLY=name,... for some sources)"
        )
        return 1
    _say(f"docs-check: every README number is current ({len(chosen)} sources, {total:.0f} s)")
    return 0


def cmd_render(registry: Registry, check: bool) -> int:
    text = README.read_text(encoding="utf-8")
    found = {r.name: r for r in registry.check_readme(text)}
    rendered = registry.render_all(committed_values(load_numbers()))
    differ = [n for n, (t, _) in rendered.items() if t != block_text(text, found[n])]
    if check:
        for n in differ:
            _say(_diff(block_text(text, found[n]), rendered[n][0], f"block {n}").rstrip("\n"))
        if differ:
            _say(f"README blocks that differ from docs/numbers.json: {', '.join(differ)}")
            return 1
        _say("README blocks are what docs/numbers.json renders")
        return 0
    README.write_text(rewrite(text, {k: t for k, (t, _) in rendered.items()}), encoding="utf-8")
    _say(f"rewrote {len(rendered)} blocks ({len(differ)} changed)")
    return 0


def cmd_list(registry: Registry) -> int:
    data = committed_values(load_numbers())
    uses: dict[str, list[str]] = {s: [] for s in registry.sources}
    try:
        for name, (_, used) in registry.render_all(data).items():
            for source in used:
                uses[source].append(name)
    except NumbersError as exc:
        _say(f"(cannot render from docs/numbers.json: {exc})")
    for src in registry.sources.values():
        flag = " [manual]" if src.manual else ""
        blocks = ", ".join(uses[src.name])
        _say(f"{src.name}{flag}: {src.command}\n    {src.about}\n    blocks: {blocks}")
    return 0


# ================================================================================ the sources
# Each parser turns one run into named values (JSON: numbers, strings, lists, dicts); the blocks
# further down say where each goes. A value is approximate when its source's ``approx`` names it.

TRIALS = [
    (e, a, c) for e in ("viscous", "coulomb") for a in ("pitch", "linear") for c in ("off", "on")
]
_TRIAL_KEYS = {
    "slope": "damping_estimate",
    "se": "damping_se",
    "r2": "damping_r2",
    "rms": "rms_error_joint",
    "itae": "itae_paper_length",
}


def _trial_values(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """``{exp}_{axis}_{control}_{slope|se|r2|rms|itae|free_pct}`` of bam reproduce's metrics."""
    out: dict[str, Any] = {}
    for e, a, c in TRIALS:
        m = metrics[f"{e}/{a}/{c}"]
        for key, name in _TRIAL_KEYS.items():
            out[f"{e}_{a}_{c}_{key}"] = m[name]
        out[f"{e}_{a}_{c}_free_pct"] = 100.0 * (m.get("free_fraction") or 0.0)
    return out


def _md_rows(text: str, heading: str) -> list[list[str]]:
    """The body rows (cells stripped) of the first Markdown table after the line ``heading``."""
    lines = text.splitlines()
    rows: list[list[str]] = []
    for line in lines[lines.index(heading) + 1 :]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not set("".join(cells)) <= set("-"):
                rows.append(cells)
        elif rows:
            break
    return rows[1:]


def _reproduce(run: Run) -> dict[str, Any]:
    m = run.json("metrics.json")
    f0, f1 = m["friction/linear/off"], m["friction/linear/on"]
    off = ("fc", "b", "alpha", "sigma2", "kc_bound", "fs", "fs_sd", "fs_gain_bound")
    return {
        **_trial_values(m),
        **{f"friction_off_{k}": f0[k] for k in off},
        "friction_off_fs_reversals": f0["fs_reversals"],
        "friction_off_truth_fs": f0["truth_fs"],
        **{f"friction_on_{k}": f1[k] for k in ("fc", "b", "alpha")},
        "goals": [
            {"goal": g, "ours": o, "met": ok == "yes"}
            for g, o, ok in _md_rows(run.stdout, "## Goals of the reproduction")
        ],
    }


def _friction(run: Run) -> dict[str, Any]:
    m = run.json_stdout()
    return {"sigma2": m["sigma2"], "kc_bound": m["kc_bound"]}


def _demo_segments(run: Run) -> dict[str, Any]:
    m = run.json("metrics.json")
    out: dict[str, Any] = {}
    for s in m["segments"]:
        x = s["metrics"]
        c = s["control"]
        out |= {
            f"{c}_slope": x["damping_estimate"],
            f"{c}_se": x["damping_se"],
            f"{c}_r2": x["damping_r2"],
            f"{c}_rms": x["rms_error_joint"],
            f"{c}_itae": x["itae_paper_length"],
            f"{c}_analysed_s": x["analysed_s"],
            f"{c}_itae_factor": x["itae_paper_length"] / x["itae_joint"],
        }
    from bam_msgs_py.names import Topics  # the recording's streams: the contract's names

    streams = m["recording"]["streams"]
    out["samples"] = streams[Topics.JOINT_STATES]["received"]
    out["missing"] = sum(s["missing"] for s in streams.values())
    return out


def _demo(run: Run) -> dict[str, Any]:
    lines = run.stdout.splitlines()
    stop = run.line(r"^  graph stopped: (.*); (\d+) s wall$")
    first = next(i for i, ln in enumerate(lines) if ln.startswith("Viscous field"))
    audit = next(i for i, ln in enumerate(lines) if ln.startswith("Passivity at the user's port"))
    audit_end = lines.index("", audit)
    return {
        **_demo_segments(run),
        "stopped": stop.group(1),
        "stopped_wall_s": int(stop.group(2)),
        "recording": run.line(r"^  recording: .*$").group(0).strip(),
        "analysis": "\n".join(lines[first : lines.index("", lines.index("", first) + 1)]),
        "audit": "\n".join(lines[audit:audit_end]),
    }


def _sweep_cells(run: Run) -> dict[str, Any]:
    doc = run.json("sweep.json")
    cells = [
        {
            "label": c["label"],
            "ratios": c["ratios"],
            "passive": c["passive"],
            "tank_lowest_J": c["tank_lowest_J"],
            "tank_clamps": c["tank_clamps"],
        }
        for c in doc["cells"]
    ]
    return {
        "cells": cells,
        "workers": doc["workers"],
        "duration_s": doc["duration_s"],
        "failures": doc["failures"],
    }


def _pitchmap(run: Run) -> dict[str, Any]:
    doc = run.json("pitchmap.json")
    points = [
        {
            "label": p["label"],
            "group": p["group"],
            "overrides": p["overrides"],
            "values": p["values"],
            "met": sum(p["met"].values()),
            "all_met": p["all_met"],
            "shortfall_pp": p["shortfall_pp"],
            "off_all_within": p["off_all_within"],
            "off_outside": [k for k, ok in p["off_within_tolerance"].items() if not ok],
        }
        for p in doc["points"]
    ]
    return {
        "points": points,
        "calibrated": doc["calibrated"],
        "duration_s": doc["duration_s"],
        "workers": doc["workers"],
    }


def _zwidth(run: Run) -> dict[str, Any]:
    doc = run.json_stdout()
    out: dict[str, Any] = {"trials": doc["trials"], "radii": [r["r_m"] for r in doc["table"]]}
    for row in doc["table"]:
        for sched in ("none", "inertia"):
            out[f"{sched}_{row['r_m']:g}".replace(".", "p")] = row[sched]
            if row[f"{sched}_censored"]:
                raise NumbersError(f"z-width at r = {row['r_m']} ({sched}) is censored")
    return out


def _wall(run: Run) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for rule, m in run.json_stdout()["metrics"].items():
        out |= {
            f"{rule}_release_ms": 1e3 * m["release_time_s"],
            f"{rule}_release_n": m["release_force_n"],
            f"{rule}_peak_n": m["peak_force_n"],
            f"{rule}_switches_per_s": m["switches_per_s"],
            f"{rule}_stuck": m["stuck_episodes"],
        }
    return out


def _closed_loop(run: Run) -> dict[str, Any]:
    res = run.json("closed_loop.json")
    cases = res["cases"]
    out: dict[str, Any] = {}
    for engine, prefix in (("numba", ""), ("python", "py_")):
        cpu = [
            c["cpu_us"]
            for name, c in cases.items()
            if name.startswith("closed loop") and name.endswith(f"[{engine}]")
        ]
        out |= {
            f"{prefix}cpu_us_min": min(cpu),
            f"{prefix}cpu_us_max": max(cpu),
            f"{prefix}rt_min": 1e3 / max(cpu),
            f"{prefix}rt_max": 1e3 / min(cpu),
        }
    first = res["first_call_s"]
    return out | {
        "compile_s": first["empty cache (compile)"],
        "load_s": first["cached (load)"],
    }


def _graph_latency(run: Run) -> dict[str, Any]:
    res = run.json("graph_latency.json")
    out: dict[str, Any] = {"loop_rate": res["loop"]["rate"]}
    for phase, key in (
        ("echo", "echo"),
        ("composed", "composed"),
        ("separate", "separate"),
        ("separate+recorder", "withrec"),
    ):
        r = res[phase]
        # Not the on-time share, the p99 latencies or the skipped cycles: runs minutes apart
        # differ by tens of points and several times (README: the bench prints them).
        out |= {
            f"{key}_answered_pct": 100.0 * r["answered"],
            f"{key}_p50_ms": r["p50"] / 1e3,
            f"{key}_cpu_pct": sum(r["cpu"].values()),
        }
        if phase != "echo":
            out[f"{key}_rate"] = r["rate"]
    rec = res["separate+recorder"]
    out["recorder_process_cpu_pct"] = rec["cpu_recorder"]
    check = rec["bag_check"]
    out["recorder_lost_none"] = abs(check["lost"]) <= check["tolerance"]
    return out


def _can_lockstep(run: Run) -> dict[str, Any]:
    res = run.last_json_line()
    return {
        "remote_rate": res["remote"]["rate"],
        "remote_fw_cpu_s": res["remote"]["fw_cpu"],
        "socketcand_rate": res["socketcand"]["rate"],
        "socketcand_fw_cpu_s": res["socketcand"]["fw_cpu"],
        "socketcand_tune_rate": res["socketcand_tcp_tune"]["rate"],
    }


def _recorder(run: Run) -> dict[str, Any]:
    doc = run.json("recorder.json")
    s, comp = doc["seconds"], doc["compressions"]
    return {
        "zstd_mb_per_s": comp["zstd"]["bytes"] / s / 1e6,
        "none_mb_per_s": comp["none"]["bytes"] / s / 1e6,
        "zstd_gb_per_h": comp["zstd"]["bytes"] / s * 3600 / 1e9,
        "none_gb_per_h": comp["none"]["bytes"] / s * 3600 / 1e9,
        "smaller": comp["none"]["bytes"] / comp["zstd"]["bytes"],
        "extra_core_pct": 100.0 * (comp["zstd"]["cpu_s"] - comp["none"]["cpu_s"]) / s,
    }


def _wall_only(run: Run) -> dict[str, Any]:
    return {}


def _timed(run: Run) -> dict[str, Any]:
    """A run measured by this script (a record carried over from a hand timing says so)."""
    return {"hand_timed": False}


def _quick_start(v: Values) -> str:
    test = (
        "more than {make-test.wall_min:~.1f}"
        if v("make-test.hand_timed")
        else "{make-test.wall_min:~.1f}"
    )
    return v.fmt(
        "```sh\n"
        "make demo   # set up .venv, run the main job on the simulated BAM ({demo.wall_s:~.0f} s)\n"
        f"make test   # set up .venv, run the whole test suite ({test} min: Tests)\n"
        "```"
    )


def _test_times(v: Values) -> str:
    unit = v.fmt("How long: `make unit` takes {make-unit.wall_s:~.0f} s ({make-unit.@date}); ")
    if v("make-test.hand_timed"):
        return unit + v.fmt(
            "the whole `make test` took {make-test.wall_min:~.1f} min when it was last timed, by "
            "hand ({make-test.@date}, commit {make-test.@commit}), before it also ran the Ubuntu "
            "24.04 profile: it takes longer now (`make docs ONLY=make-test` measures it)."
        )
    return unit + v.fmt(
        "the whole `make test` {make-test.wall_min:~.1f} min ({make-test.@date}, commit "
        "{make-test.@commit})."
    )


RT_PERCENT = Tol(plus_minus=15.0)
"""Real-time percentages (answered, on time): within 15 points."""

SOURCES = [
    Source(
        "demo",
        "bam demo --seed 0 --out DIR",
        _demo,
        "make demo's run (lockstep: its metrics are the same every run of seed 0)",
        approx={"stopped_wall_s": TIMING},
    ),
    Source(
        "demo-can",
        "bam demo --backend can --seed 1 --duration 8 --out DIR",
        _demo_segments,
        "the demo over CAN frames against sim_firmware, SYNC-clocked (lockstep)",
    ),
    Source(
        "demo-sim",
        "bam demo --seed 1 --duration 8 --out DIR",
        _demo_segments,
        "the same trial on the sim backend, to compare with demo-can",
    ),
    Source(
        "reproduce",
        "bam reproduce --seed 0 --out DIR",
        _reproduce,
        "the whole §4 protocol on the simulated BAM (batch, deterministic)",
    ),
    Source(
        "reproduce-no-assist",
        "bam reproduce --seed 0 --sim-config DIR/no_assist.yaml --out DIR",
        _reproduce,
        "the protocol without the static-friction assist (fs_hat_n 0: the paper's compensator)",
        files={"no_assist.yaml": "controller:\n  fs_hat_n: 0.0\n"},
    ),
    Source(
        "friction-full-breakaway",
        "bam experiment friction --axis linear --control off --seed 0 "
        "--sim-config DIR/full_breakaway.yaml --json",
        _friction,
        "the friction trial with the linear joint breaking away at the full F_c + w",
        files={"full_breakaway.yaml": "plant:\n  linear_static_friction_ratio: 1.0\n"},
    ),
    Source(
        "sweep",
        "bam sweep --seed 0 --workers 2 --out DIR",
        _sweep_cells,
        "the robustness sweep, 17 cells (also docs/figures/sweep.md and sweep.png)",
        artifacts=(
            Artifact("sweep.md", "docs/figures/sweep.md"),
            Artifact("sweep.png", "docs/figures/sweep.png", checked=False),
        ),
    ),
    Source(
        "pitchmap",
        "bam pitchmap --seed 0 --workers 2 --out DIR",
        _pitchmap,
        "the pitch goals over the unstated assumptions, 55 points × 4 trials (also "
        "docs/figures/pitchmap.md and its figures; `make docs ONLY=pitchmap`)",
        artifacts=(
            Artifact("pitchmap.md", "docs/figures/pitchmap.md"),
            Artifact("pitchmap.png", "docs/figures/pitchmap.png", checked=False),
            Artifact("pitchmap_slices.png", "docs/figures/pitchmap_slices.png", checked=False),
        ),
        manual=True,
        timeout_s=3600.0,
    ),
    Source(
        "sweep-quick",
        "bam sweep --quick --workers 2 --out DIR",
        _sweep_cells,
        "the quick sweep (3 cells, 8 s trials; the tests run it)",
    ),
    Source(
        "sweep-quick-1",
        "bam sweep --quick --workers 1 --out DIR",
        _sweep_cells,
        "the quick sweep on one worker (the same results, and how it scales)",
    ),
    Source("zwidth", "bam zwidth --json", _zwidth, "z-width per r, with and without scheduling"),
    Source("wall", "bam wall --seed 3 --json", _wall, "wall release: paper, filtered, none"),
    Source(
        "wall-light",
        "bam wall --seed 3 --amplitude 0.115 --duration 4 --json",
        _wall,
        "wall release on a light contact",
    ),
    Source(
        "bench-closed-loop",
        "python bench/closed_loop.py --seconds 3 --repeats 5 --json DIR/closed_loop.json",
        _closed_loop,
        "batch closed-loop speed (CPU time per 1 ms period)",
        approx={"*cpu_us_*": TIMING, "*rt_*": TIMING, "compile_s": TIMING, "load_s": TIMING},
    ),
    Source(
        "bench-graph-latency",
        "python bench/graph_latency.py --duration 20 --json DIR/graph_latency.json",
        _graph_latency,
        "the real-time graph at 1 kHz: composed, separate, with the recorder (ROS)",
        approx={"*_cpu_pct": TIMING, "*_pct": RT_PERCENT, "*_rate": TIMING, "*_ms": TIMING},
    ),
    Source(
        "bench-can-lockstep",
        "python bench/can_lockstep.py",
        _can_lockstep,
        "lockstep CAN cycles per second against sim_firmware",
        approx={"*": TIMING},
    ),
    Source(
        "bench-recorder",
        "python bench/recorder_compression.py --json DIR/recorder.json",
        _recorder,
        "the recorder's bag size and CPU with and without zstd",
        # The zstd bag's size moves by about 0.01 % from run to run; the uncompressed one's not.
        approx={
            "zstd_*": Tol(factor=1.05),
            "smaller": Tol(factor=1.05),
            "extra_core_pct": Tol(plus_minus=1.0),
        },
    ),
    Source("make-unit", "make unit", _wall_only, "the ROS-free unit tests (2 workers)"),
    Source(
        "make-test",
        "make test",
        _timed,
        "the whole suite (too long for every docs run: `make docs ONLY=make-test`)",
        manual=True,
        timeout_s=3600.0,
    ),
    Source(
        "calibrate",
        "bam calibrate --seed 0 --workers 2 --json",
        _wall_only,
        "the plant fit to the control-off trials (minutes: `make docs ONLY=calibrate`)",
        manual=True,
    ),
]


# ================================================================================= the blocks


def _and(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _goal(g: Mapping[str, Any], axis: str) -> str:
    """``"on viscous pitch R² ≥ 0.98"``, ``0.974`` → ``"viscous R² 0.974 (≥ 0.98)"``."""
    text = g["goal"].removeprefix("on ").replace(f" {axis}", "").replace("coulomb", "Coulomb")
    what, sep, crit = text.partition(" within ") if " within " in text else text.partition(" ≥ ")
    return f"{what} {g['ours']} ({sep.strip()} {crit})"


def _goals(v: Values) -> str:
    goals = v("reproduce.goals")
    off = [g for g in goals if g["goal"].startswith("off ")]
    missed_off = [f"{g['goal']} ({g['ours']})" for g in off if not g["met"]]
    parts = [
        "Every control-off row is within its tolerance."
        if not missed_off
        else f"Control-off rows outside their tolerance: {_and(missed_off)}."
    ]
    for axis in ("linear", "pitch"):
        rows = [g for g in goals if g not in off and f" {axis} " in f" {g['goal']} "]
        met = [_goal(g, axis) for g in rows if g["met"]]
        missed = [_goal(g, axis) for g in rows if not g["met"]]
        if not missed:
            parts.append(f"With control on, the {axis} axis meets every goal: {_and(met)}.")
        elif not met:
            parts.append(f"With control on, the {axis} axis misses every goal: {_and(missed)}.")
        else:
            parts.append(f"The {axis} axis meets {_and(met)}, and misses {_and(missed)}.")
    parts.append(
        v.fmt(
            "Free mode takes {reproduce.coulomb_pitch_on_free_pct:.0f} % of the Coulomb pitch "
            "trial."
        )
    )
    return "\n".join(parts)


REPRODUCE_TABLE = """\
| quantity | off: ours | off: paper | on: ours | on: paper |
|---|---|---|---|---|
| viscous 44 N·s/m, pitch: slope (R²) | {reproduce.viscous_pitch_off_slope:.2f} \
({reproduce.viscous_pitch_off_r2:.3f}) | 33.94 (0.92) | {reproduce.viscous_pitch_on_slope:.2f} \
({reproduce.viscous_pitch_on_r2:.3f}) | 45.69 (0.98) |
| viscous 44 N·s/m, linear: slope (R²) | {reproduce.viscous_linear_off_slope:.2f} \
({reproduce.viscous_linear_off_r2:.3f}) | 49.33 (0.83) | {reproduce.viscous_linear_on_slope:.2f} \
({reproduce.viscous_linear_on_r2:.3f}) | 44.77 (0.98) |
| Coulomb RMS error, pitch (N·m) / linear (N) | {reproduce.coulomb_pitch_off_rms:.2f} / \
{reproduce.coulomb_linear_off_rms:.2f} | 3.93 / 8.15 | {reproduce.coulomb_pitch_on_rms:.2f} / \
{reproduce.coulomb_linear_on_rms:.2f} | 2.07 / 3.94 |
| ITAE viscous pitch / linear | {reproduce.viscous_pitch_off_itae:.0f} / \
{reproduce.viscous_linear_off_itae:.0f} | 2160 / 2630 | {reproduce.viscous_pitch_on_itae:.0f} / \
{reproduce.viscous_linear_on_itae:.0f} | 456 / 436 |
| ITAE Coulomb pitch / linear | {reproduce.coulomb_pitch_off_itae:.0f} / \
{reproduce.coulomb_linear_off_itae:.0f} | 1900 / 3940 | {reproduce.coulomb_pitch_on_itae:.0f} / \
{reproduce.coulomb_linear_on_itae:.0f} | 620 / 1180 |
| Table I F̂c / B̂ / α / σ² | {reproduce.friction_off_fc:.2f} N / {reproduce.friction_off_b:.2f} \
N·s/m / {reproduce.friction_off_alpha:.1f} s/m / {reproduce.friction_off_sigma2:.2f} N² | \
15.81 / 7.59 / 19.72 / 5.47 | | |
| Kc bound (6) from our Table I | {reproduce.friction_off_kc_bound:.3f} | 0.704 | | |
| breakaway force F̂s at rest (beyond the paper) | {reproduce.friction_off_fs:.2f} N (σ_s \
{reproduce.friction_off_fs_sd:.2f}, gain bound {reproduce.friction_off_fs_gain_bound:.3f}) | | | |
| Table II F̂c / B̂ (compensated) | | | {reproduce.friction_on_fc:.2f} N / \
{reproduce.friction_on_b:.2f} N·s/m | 5.75 / 0.0013 |
"""


def _no_assist(v: Values) -> str:
    def same(axis: str) -> bool:
        return all(
            v(f"reproduce.{e}_{axis}_{c}_{k}") == v(f"reproduce-no-assist.{e}_{axis}_{c}_{k}")
            for e, _, c in TRIALS
            for k in _TRIAL_KEYS
        )

    text = v.fmt(
        "Without it (`controller: {{fs_hat_n: 0}}` in a `--sim-config`, the paper's compensator) "
        "the linear viscous trial has R² {.viscous_linear_on_r2:.3f} and ITAE "
        "{.viscous_linear_on_itae:.0f} (with it: {with_[viscous_linear_on_r2]:.3f} / "
        "{with_[viscous_linear_on_itae]:.0f}), the linear Coulomb trial RMS "
        "{.coulomb_linear_on_rms:.2f} N and ITAE {.coulomb_linear_on_itae:.0f} "
        "({with_[coulomb_linear_on_rms]:.2f} / {with_[coulomb_linear_on_itae]:.0f}), and Table II "
        "F̂c {.friction_on_fc:.2f} N / α {.friction_on_alpha:.1f} s/m "
        "({with_[friction_on_fc]:.2f} / {with_[friction_on_alpha]:.1f}; paper 5.75 / 13.83)",
        "reproduce-no-assist",
        with_=_Row(v, "reproduce"),
    )
    if same("pitch"):
        return text + "; pitch, which has no motor, does not change."
    return text + v.fmt(
        "; pitch, which has no motor, changes only slightly, through the linear joint (ITAE "
        "viscous / Coulomb {.viscous_pitch_on_itae:.0f} / {.coulomb_pitch_on_itae:.0f} against "
        "{with_[viscous_pitch_on_itae]:.0f} / {with_[coulomb_pitch_on_itae]:.0f}).",
        "reproduce-no-assist",
        with_=_Row(v, "reproduce"),
    )


class _Row:
    """``row[key]`` is ``source.key`` (through :class:`Values`, so it is recorded as used)."""

    def __init__(self, values: Values, source: str):
        self.values, self.source = values, source

    def __getitem__(self, key: str) -> Any:
        return self.values.field(f"{self.source}.{key}")


def _ratio_range(v: Values, source: str, crit: str) -> str:
    cells = v(f"{source}.cells")
    cal = next(c for c in cells if c["label"] == "calibrated")["ratios"][crit]
    rest = [c["ratios"][crit] for c in cells if c["label"] != "calibrated"]
    return f"{cal:.2f} → {min(rest):.2f}-{max(rest):.2f}"


def _sweep(v: Values) -> str:
    cells = v("sweep.cells")
    fails = v("sweep.failures")
    not_passive = [c["label"] for c in cells if not c["passive"]]
    beats = (
        "control on beats control off on RMS, ITAE and the damping error in every cell"
        if not fails
        else "control on beats control off on RMS, ITAE and the damping error except in "
        + _and([f"{f['cell']} ({_criterion(f['criterion'])} {f['ratio']:.2f})" for f in fails])
    )
    passive = (
        "every cell is passive at the user's port"
        if not not_passive
        else f"cells NOT passive at the user's port: {_and(not_passive)}"
    )
    crits = [k for k in cells[0]["ratios"] if not k.startswith("damping_error")]
    label, crit = max(
        ((c["label"], k) for c in cells for k in crits), key=lambda lk: _ratio(cells, *lk)
    )
    _, exp, axis = crit.split()

    def rng(crit: str) -> str:
        return _ratio_range(v, "sweep", crit)

    head = v.fmt(
        "`bam sweep --seed 0 --workers 2` ({n} cells × 8 trials, {sweep.wall_s:~.0f} s on the 2 "
        "cores): ",
        n=len(cells),
    )
    return (
        f"{head}{beats}, and {passive} (motor work never exceeds what friction and the brakes "
        "dissipate). On/off ratios (< 1: control on better), calibrated plant → range over the "
        f"{len(cells) - 1} deviations: viscous ITAE {rng('itae viscous pitch')} (pitch), "
        f"{rng('itae viscous linear')} (linear); Coulomb RMS {rng('rms coulomb pitch')} (pitch), "
        f"{rng('rms coulomb linear')} (linear). The weakest cell is {label} "
        f"on the {exp.capitalize() if exp == 'coulomb' else exp} {axis} trial (RMS "
        f"{_ratio(cells, label, f'rms {exp} {axis}'):.2f}, ITAE "
        f"{_ratio(cells, label, f'itae {exp} {axis}'):.2f})."
    )


_PITCH_GOALS = (
    ("r2", "Viscous R²", 0.98),
    ("viscous_itae_drop", "Viscous ITAE drop", 0.79),
    ("coulomb_rms_drop", "Coulomb RMS drop", 0.50),
    ("coulomb_itae_drop", "Coulomb ITAE drop", 0.67),
)


def _pitch_values(p: Mapping[str, Any]) -> str:
    """A map point's control-on values as prose: R², then the drops in whole percent."""
    v = p["values"]
    return (
        f"R² {v['r2']:.3f}, drops {100 * v['viscous_itae_drop']:.0f} / "
        f"{100 * v['coulomb_rms_drop']:.0f} / {100 * v['coulomb_itae_drop']:.0f} %"
    )


def _pitchmap_block(v: Values) -> str:
    points = v("pitchmap.points")
    cal = next(p for p in points if p["group"] == "calibrated")
    head = v.fmt(
        "`bam pitchmap --seed 0 --workers 2` ({n} points × 4 pitch trials of the protocol's "
        "length, {pitchmap.wall_s:~.0f} s on the 2 cores). Values are given as R², "
        "then the viscous ITAE / Coulomb RMS / Coulomb ITAE drops (goals 0.98 and 79 / 50 / "
        "67 %). ",
        n=len(points),
    )
    out = [head + f"Calibrated point: {_pitch_values(cal)}, {cal['met']} of 5 goals met."]
    full = [p for p in points if p["all_met"]]
    if full:
        out.append(
            "Every goal is met at "
            + _and([f"{p['label']} ({_pitch_values(p)})" for p in full])
            + "."
        )
    else:
        best = min(points, key=lambda p: p["shortfall_pp"])
        out.append(
            f"No point meets every goal; the closest is {best['label']} ({_pitch_values(best)}; "
            f"{best['met']} of 5 met, the worst {best['shortfall_pp']:.0f} points short)."
        )
    for key, name, goal in _PITCH_GOALS:
        # the drops are compared in whole percent, as bam reproduce states them
        margin = 0.0 if key == "r2" else 0.005
        ok = [p for p in points if p["values"][key] >= goal - margin]
        best = max(points, key=lambda p: p["values"][key])
        val = best["values"][key]
        shown = f"{val:.3f}" if key == "r2" else f"{100 * val:.0f} %"
        reach = (
            f"reached at {len(ok)} point(s), e.g. " + _and([p["label"] for p in ok[:4]])
            if ok
            else "reached at no point"
        )
        out.append(f"{name}: {reach}; best {shown} ({best['label']}).")
    inside = [p for p in points if p["off_all_within"]]
    out.append(
        f"The control-off rows stay within their tolerances of the paper's at {len(inside)} of "
        f"{len(points)} points (calibrated on the assumptions of config/sim.yaml, they move with "
        "every assumption)."
    )
    return " ".join(out)


def _criterion(name: str) -> str:
    """A sweep criterion as prose: ``damping_error viscous linear`` → ``damping error viscous
    linear``."""
    return name.replace("_", " ").replace("coulomb", "Coulomb")


def _ratio(cells: Sequence[Mapping[str, Any]], label: str, crit: str) -> float:
    return float(next(c for c in cells if c["label"] == label)["ratios"][crit])


def _sweep_quick(v: Values) -> str:
    same = v("sweep-quick.cells") == v("sweep-quick-1.cells")
    fails = v("sweep-quick.failures")
    full = v("sweep.cells")
    text = v.fmt(
        "`bam sweep --quick` (3 cells, 8 s trials; the tests run it) takes "
        "{sweep-quick-1.wall_s:~.0f} s on 1 worker and {sweep-quick.wall_s:~.0f} s on 2; the "
    )
    text += (
        "results are identical whatever the number of workers."
        if same
        else "results DIFFER between 1 and 2 workers (they must not: a bug)."
    )
    if not fails:
        return text + " In each of its cells control on is better."
    items = []
    for f in fails:
        crit = _criterion(f["criterion"])
        full_ratio = _ratio(full, f["cell"], f["criterion"])
        items.append(
            f"{f['cell']}, {crit}: {f['ratio']:.2f} ({f['cause']}; {full_ratio:.2f} in the full "
            "sweep's trials)"
        )
    n = len(fails)
    return f"{text} Its {n} cell{'s' if n > 1 else ''} where control on is not better: " + (
        "; ".join(items) + "."
    )


def _graph_row(label: str, key: str, rate: bool = True) -> str:
    """One row of the graph-latency table (fields of the block's source)."""
    timing = key != "loop"
    cells = [
        f"{{.{key}_rate:~.0f}} Hz" if rate else "",
        f"{{.{key}_answered_pct:~.1f}} %" if timing else "",
        f"{{.{key}_p50_ms:~.2f}} ms" if timing else "",
        f"{{.{key}_cpu_pct:~.0f}}" if timing else "",
    ]
    return f"| {label} | " + " | ".join(cells) + " |"


GRAPH_TABLE = "\n".join(
    [
        "| phase | driver rate | commands answered | latency p50 | CPU (% of a core) |",
        "|---|---|---|---|---|",
        _graph_row("bare loop", "loop"),
        _graph_row("echo", "echo", rate=False),
        _graph_row("composed", "composed"),
        _graph_row("separate", "separate"),
        _graph_row("separate + recorder", "withrec").removesuffix(" |")
        + " + recorder {.recorder_process_cpu_pct:~.0f} |",
    ]
)


def _graph_after(v: Values) -> str:
    lost = (
        "the recorder lost none of the samples the driver published (the bench's bag check)"
        if v("bench-graph-latency.recorder_lost_none")
        else "the recorder LOST samples the driver published (the bench's bag check)"
    )
    return (
        v.fmt(
            "(One run, {.@date}, load average {.@load:.1f} on the 2 cores; ", "bench-graph-latency"
        )
        + lost
        + ".)"
    )


def _docs_time(v: Values) -> str:
    """How long ``make docs`` runs: the sum of every non-manual source's wall time."""
    total = sum(float(v(f"{s.name}.wall_s")) for s in SOURCES if not s.manual)
    return f"~{total / 60.0:.0f} min on the 2-core VM"


BLOCKS = [  # in the README's order
    Block("quick-start", _quick_start),
    Block(
        "demo-output",
        """\
```
  graph stopped: {demo.stopped}; {demo.stopped_wall_s:~.0f} s wall
  {demo.recording}

{demo.analysis}
```""",
    ),
    Block(
        "demo-window",
        "{demo.wall_s:~.0f} s wall for `bam demo --seed 0`; each segment analyses "
        "{demo.on_analysed_s:.1f} s, so its ITAE is × {demo.on_itae_factor:.2f}",
        inline=True,
    ),
    Block("demo-audit", "```\n{demo.audit}\n```"),
    Block("make-unit-time", "{make-unit.wall_s:~.0f} s", inline=True),
    Block("test-times", _test_times, wrap=True),
    Block("docs-time", _docs_time, inline=True),
    Block(
        "record-compression",
        "{.zstd_mb_per_s:~.2f} MB/s, {.zstd_gb_per_h:~.2f} GB per hour of 1 kHz session instead "
        "of {.none_mb_per_s:.2f} MB/s, {.none_gb_per_h:.1f} GB/h ({.smaller:~.1f}× smaller), for "
        "{.extra_core_pct:~.1f} % more of a core",
        inline=True,
        source="bench-recorder",
    ),
    Block("graph-latency", GRAPH_TABLE, source="bench-graph-latency"),
    Block("graph-latency-notes", _graph_after, wrap=True),
    Block(
        "can-lockstep",
        "seed 1, 8 s per phase: control off {demo-can.off_slope:.2f} ± {demo-can.off_se:.2f} "
        "N·s/m (R² {demo-can.off_r2:.3f}), on {demo-can.on_slope:.2f} ± {demo-can.on_se:.2f} "
        "(R² {demo-can.on_r2:.3f}, RMS {demo-can.on_rms:.2f} N) against the sim backend's "
        "{demo-sim.off_slope:.2f} ± {demo-sim.off_se:.2f} (R² {demo-sim.off_r2:.3f}) and "
        "{demo-sim.on_slope:.2f} ± {demo-sim.on_se:.2f} (R² {demo-sim.on_r2:.3f}, RMS "
        "{demo-sim.on_rms:.2f} N), all {demo-can.samples} samples of a stream over CAN frames; "
        "{demo-can.wall_s:~.0f} s wall against {demo-sim.wall_s:~.0f} s",
        inline=True,
    ),
    Block(
        "can-bench",
        "{bench-can-lockstep.remote_rate:~.0f} lockstep cycles/s over python-can-remote "
        "({bench-can-lockstep.remote_fw_cpu_s:~.2f} s firmware CPU per 1000 cycles) against "
        "{bench-can-lockstep.socketcand_rate:~.0f} over socketcand "
        "({bench-can-lockstep.socketcand_fw_cpu_s:~.2f} s; "
        "{bench-can-lockstep.socketcand_tune_rate:~.0f} with TCP_NODELAY)",
        inline=True,
    ),
    Block("calibrate-time", "{calibrate.wall_s:~.0f} s on the 2 cores", inline=True),
    Block("reproduce-time", "{reproduce.wall_s:~.0f} s", inline=True),
    Block("reproduce-table", REPRODUCE_TABLE),
    Block("reproduce-goals", _goals, wrap=True),
    Block(
        "full-breakaway",
        "with breakaway at the full F_c + w the friction trial's σ² comes out "
        "{friction-full-breakaway.sigma2:.2f} N² (paper 5.47) and the bound (6) "
        "{friction-full-breakaway.kc_bound:.3f} (paper 0.704)",
        inline=True,
    ),
    Block(
        "assist-breakaway",
        "F̂s = {reproduce.friction_off_fs:.2f} N, spread σ_s = {reproduce.friction_off_fs_sd:.2f} N "
        "over {reproduce.friction_off_fs_reversals} reversals",
        inline=True,
    ),
    Block(
        "assist-capacity",
        "the plant's mean capacity is {reproduce.friction_off_truth_fs:.2f} N",
        inline=True,
    ),
    Block("assist-bound", "{reproduce.friction_off_fs_gain_bound:.3f}", inline=True),
    Block("assist-without", _no_assist, wrap=True),
    Block("pitchmap", _pitchmap_block, wrap=True),
    Block("sweep", _sweep, wrap=True),
    Block("sweep-quick", _sweep_quick, wrap=True),
    Block(
        "batch-speed",
        "{.rt_min:~.0f} to {.rt_max:~.0f}× real time per core with the batch kernel "
        "({.cpu_us_min:~.1f} to {.cpu_us_max:~.1f} µs of CPU per 1 ms period, control off and on), "
        "against {.py_rt_min:~.1f} to {.py_rt_max:~.1f}× for the Python loop "
        "({.py_cpu_us_min:~.0f} to {.py_cpu_us_max:~.0f} µs); the kernel's first call in a "
        "process compiles it in {.compile_s:~.0f} s, or loads it from the cache in "
        "{.load_s:~.1f} s",
        inline=True,
        source="bench-closed-loop",
    ),
    Block(
        "zwidth",
        "`bam zwidth` finds {.none_1p25:.0f} N·s/m at r = 1.25 m without gain scheduling and "
        "{.inertia_1p25:.0f} N·s/m with it (paper: 122 N·s/m on the real device); at r = 0.5 / "
        "0.75 / 1.0 m {.none_0p5:.0f} / {.none_0p75:.0f} / {.none_1:.0f} without and "
        "{.inertia_0p5:.0f} / {.inertia_0p75:.0f} / {.inertia_1:.0f} with it ({.trials} trials, "
        "{.wall_s:~.0f} s).",
        source="zwidth",
        wrap=True,
    ),
    Block(
        "wall",
        "`bam wall` (seed 3, wall at φ = 0.1 rad, r = 0.76 m, 2000 N/m, 7 s): firm pushes (peak "
        "{wall.paper_peak_n:.0f} N) release after {wall.paper_release_ms:.0f} ms / "
        "{wall.paper_release_n:.1f} N of pull with the paper's free mode and "
        "{wall.filtered_release_ms:.0f} ms / {wall.filtered_release_n:.1f} N with the filtered "
        "rule, which switches {wall.filtered_switches_per_s:.1f} times per second of contact "
        "against the paper's {wall.paper_switches_per_s:.1f}; without free mode the user has to "
        "pull {wall.none_release_n:.1f} N for {wall.none_release_ms:.0f} ms to leave (the 'stuck' "
        "wall). The static-friction assist acts on r, which has a small share of the wall's "
        "normal, so it hardly moves the release (commit 5f38ec2 has a comparison on five seeds). "
        "On a light contact (`--amplitude 0.115 --duration 4`, peak "
        "{wall-light.paper_peak_n:.1f} N) the paper's rule releases in "
        "{wall-light.paper_release_ms:.0f} ms and the filtered rule in "
        "{wall-light.filtered_release_ms:.0f} ms, which chatters "
        "{wall-light.filtered_switches_per_s:.1f} against {wall-light.paper_switches_per_s:.1f} "
        "switches/s.",
        wrap=True,
    ),
]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("update", "check", "render", "list"))
    ap.add_argument("--only", default=None, help="comma-separated source names")
    ap.add_argument("--check", action="store_true", help="render: exit 1 if the README differs")
    args = ap.parse_args(argv)
    registry = Registry.of(SOURCES, BLOCKS)
    try:
        if args.command == "update":
            return cmd_update(registry, args.only)
        if args.command == "check":
            return cmd_check(registry, args.only)
        if args.command == "render":
            return cmd_render(registry, args.check)
        return cmd_list(registry)
    except NumbersError as exc:
        print(f"docs_numbers: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
