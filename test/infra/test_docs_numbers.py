"""The README's measured numbers (``tools/docs_numbers.py``, issue #19), without re-running them.

Every README block is registered and well-formed, and ``docs/numbers.json`` renders each exactly
as it stands in the README, so no generated number is edited by hand and no template changes
without the README; each source's record names its command, date and commit, and the files a
source writes into the repository are the ones it recorded. Re-running the sources is ``make
docs-check`` (minutes); the engine's rules (markers, the "~" of approximate values, what a re-run
makes stale) are checked here on small made-up registries.
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "docs_numbers", REPO / "tools" / "docs_numbers.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("docs_numbers", module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


dn = _load()
REGISTRY = dn.Registry.of(dn.SOURCES, dn.BLOCKS)
README = (REPO / "README.md").read_text(encoding="utf-8")
NUMBERS = dn.load_numbers(REPO / "docs" / "numbers.json")


def test_every_readme_block_is_registered_and_every_block_is_in_the_readme():
    found = REGISTRY.check_readme(README)
    assert [r.name for r in found] == list(REGISTRY.blocks)


def test_docs_numbers_json_renders_the_readme_blocks_exactly():
    found = {r.name: r for r in REGISTRY.check_readme(README)}
    rendered = REGISTRY.render_all(dn.committed_values(NUMBERS))
    diffs = [
        dn._diff(dn.block_text(README, found[name]), text, f"block {name}")
        for name, (text, _) in rendered.items()
        if text != dn.block_text(README, found[name])
    ]
    assert not diffs, (
        "".join(diffs) + "\nREADME blocks differ from what docs/numbers.json renders: change a "
        "block's words in its template (tools/docs_numbers.py) and run "
        "`.venv/bin/python tools/docs_numbers.py render`, and its numbers with `make docs`"
    )


def test_every_block_uses_a_measured_value():
    for name, (_, used) in REGISTRY.render_all(dn.committed_values(NUMBERS)).items():
        assert used, f"block {name!r} renders no measured value: it is not a numbers block"


def test_each_source_is_recorded_with_its_command_date_and_commit():
    records = NUMBERS["sources"]
    assert list(records) == list(REGISTRY.sources), "a source was never measured: make docs"
    for name, rec in records.items():
        src = REGISTRY.sources[name]
        assert rec["command"] == src.command, f"{name}: its command changed; re-measure it"
        assert rec.get("files", {}) == dict(src.files), f"{name}: its files changed; re-measure"
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", rec["date"]), name
        assert re.fullmatch(r"[0-9a-f]{40}", rec["commit"]), name
        assert isinstance(rec["modified"], list) and len(rec["load_avg_1min"]) == 2, name
        assert rec["values"]["wall_s"] > 0.0, name
        if "provenance" in rec:  # a record this script did not measure says so
            assert src.manual and rec["values"].get("hand_timed") is True, name


def test_the_files_sources_wrote_are_committed_as_written():
    for name, rec in NUMBERS["sources"].items():
        expected = {a.committed for a in REGISTRY.sources[name].artifacts}
        assert set(rec["artifacts"]) == expected, name
        for path, sha in rec["artifacts"].items():
            data = (REPO / path).read_bytes()
            assert hashlib.sha256(data).hexdigest() == sha, f"{path} is not what {name} wrote"


# ---------------------------------------------------------------------------- the engine


def _toy(*blocks: object, approx: dict | None = None) -> object:
    src = dn.Source("toy", "toy --out DIR", lambda run: {}, "a toy", approx=approx or {})
    return dn.Registry.of([src], blocks)


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("<!-- numbers: a -->\n", "no end marker"),
        ("<!-- /numbers: a -->\n", "without its start"),
        (
            "<!-- numbers: a --><!-- numbers: b --><!-- /numbers: b --><!-- /numbers: a -->",
            "inside",
        ),
        (
            "a <!-- numbers: a -->x<!-- /numbers: a -->\n"
            "b <!-- numbers: a -->y<!-- /numbers: a -->",
            "twice",
        ),
        ("<!-- numbers: a -->x<!-- /numbers: a --> and more\n", "starts a line"),
        ("<!-- numbers: A_b -->x<!-- /numbers: A_b -->", "lower-case"),
        ("text <!-- numbers: a -->\nx\n<!-- /numbers: a -->\n", "lines of their own"),
    ],
)
def test_malformed_markers_are_refused(text, error):
    with pytest.raises(dn.NumbersError, match=error):
        dn.regions(text)


def test_rewrite_replaces_only_what_is_between_the_markers():
    text = (
        "a <!-- numbers: x -->old<!-- /numbers: x --> b\n"
        "<!-- numbers: y -->\nold\nlines\n<!-- /numbers: y -->\ntail\n"
    )
    out = dn.rewrite(text, {"x": "new", "y": "one\ntwo"})
    assert out == (
        "a <!-- numbers: x -->new<!-- /numbers: x --> b\n"
        "<!-- numbers: y -->\none\ntwo\n<!-- /numbers: y -->\ntail\n"
    )
    assert dn.rewrite(out, {"x": "new", "y": "one\ntwo"}) == out
    assert [dn.block_text(out, r) for r in dn.regions(out)] == ["new", "one\ntwo"]


def test_an_approximate_value_renders_only_with_its_marker():
    data = {"toy": {"wall_s": 21.7, "count": 3}}
    ok = _toy(dn.Block("ok", "{toy.wall_s:~.0f} s, {toy.count} runs"))
    assert ok.render_all(data)["ok"][0] == "~22 s, 3 runs"
    for template in ("{toy.wall_s:.0f} s", "{toy.count:~d}"):
        with pytest.raises(dn.NumbersError, match="'~'"):
            _toy(dn.Block("bad", template)).render_all(data)
    with pytest.raises(dn.NumbersError, match="no value 'other'"):
        _toy(dn.Block("bad", "{toy.other}")).render_all(data)


def test_a_rerun_is_stale_where_an_exact_value_changes_or_a_timing_leaves_its_tolerance():
    reg = _toy(dn.Block("b", "{toy.n}"), approx={"rate": dn.Tol(factor=2.0)})
    committed = {"toy": {"n": 1, "wall_s": 20.0, "rate": 100.0, "@date": "2026-01-01"}}
    same = dn.compare(reg, committed, {"toy": {"n": 1, "wall_s": 50.0, "rate": 190.0}})
    assert same.moved == {} and same.merged["toy"]["wall_s"] == 20.0  # within ×3 and ×2: kept
    moved = dn.compare(reg, committed, {"toy": {"n": 2, "wall_s": 70.0, "rate": 150.0}})
    # A timing outside its tolerance: every approximate value of that run is taken with it.
    assert moved.merged["toy"] == {"n": 2, "wall_s": 70.0, "rate": 150.0, "@date": "2026-01-01"}
    assert [m.split(":")[0] for m in moved.moved["toy"]] == ["n", "wall_s"]
    minutes = {"toy": {"wall_s": 11.0, "wall_min": 0.18}}
    ok = dn.compare(reg, minutes, {"toy": {"wall_s": 32.0, "wall_min": 0.54}})
    assert ok.moved == {} and ok.merged == minutes  # wall_min follows wall_s (×2.9), not ×3.0


def test_tolerances():
    assert dn.Tol(factor=3.0).accepts(10.0, 29.0) and not dn.Tol(factor=3.0).accepts(10.0, 31.0)
    assert dn.Tol(factor=3.0).accepts(10.0, 3.4) and not dn.Tol(factor=3.0).accepts(10.0, 0.0)
    assert dn.Tol(plus_minus=15.0).accepts(99.0, 85.0) and not dn.Tol(plus_minus=15.0).accepts(
        99.0, 83.0
    )
