"""docs/CONFIG.md is generated from the config files and every key there is explained."""

from __future__ import annotations

from pathlib import Path

from bam_experiments.config_reference import FILES, file_rows, render
from bam_msgs_py.config import config_dir

DOC = Path(__file__).resolve().parents[2] / "docs" / "CONFIG.md"


def test_config_reference_is_current():
    assert DOC.read_text(encoding="utf-8") == render(), (
        "docs/CONFIG.md is stale: run .venv/bin/python -m bam_experiments.config_reference "
        "> docs/CONFIG.md")


def test_every_config_key_has_a_comment():
    for name, _ in FILES:
        rows = file_rows(config_dir() / name)
        assert rows, name
        undocumented = [k for k, _v, d in rows if not d]
        assert not undocumented, f"{name}: keys without a comment: {undocumented}"


def test_parser_reads_nesting_and_comments(tmp_path):
    f = tmp_path / "x.yaml"
    f.write_text("node:\n  ros__parameters:\n    # the gain\n    k: [1, 2]  # N\n"
                 "    sub:\n      a: 'x # y'  # quoted hash\n")
    assert file_rows(f) == [("node.k", "[1, 2]", "the gain N"),
                            ("node.sub.a", "'x # y'", "quoted hash")]
