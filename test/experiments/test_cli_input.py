"""Bad command-line input to the ``bam`` commands: one line on stderr, exit code 2, no traceback,
and nothing started (issue #19). The options several commands share are checked once, by the
argparse types of :mod:`bam_experiments.commands`: ``--duration`` (finite, > 0, at most what
this machine's memory holds of the run, the bound stated), ``--workers`` (≥ 1) and ``--out``
(a folder that can be made and written)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from bam_experiments import commands
from bam_experiments.cli import main

BAM = str(Path(sys.executable).with_name("bam"))


def refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``bam ARGV`` in process; assert exit 2 with one line on stderr and nothing on stdout;
    the line."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    out, err = capsys.readouterr()
    assert out == "", out
    assert err.count("\n") == 1 and "Traceback" not in err, err
    prog = "bam " + argv[0]
    assert err.startswith(f"{prog}: error: "), err
    return err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["demo", "--duration", "1e9"], "more than this machine can hold: at most "),
        (["experiment", "viscous", "--duration", "1e9"], "more than this machine can hold"),
        (["demo", "--duration", "nan"], "nan is not a finite number of seconds"),
        (["experiment", "viscous", "--duration", "nan"], "nan is not a finite number"),
        (["experiment", "viscous", "--duration", "inf"], "inf is not a finite number"),
        (["experiment", "viscous", "--duration", "-2"], "must be more than 0 s"),
        (["sweep", "--duration", "0"], "must be more than 0 s"),
        (["wall", "--duration", "nan"], "not a finite number"),
        (["zwidth", "--duration", "1e12"], "at most "),
        (["demo", "--duration", "4"], "at least 5 s (3 s settle + data)"),
        (["demo", "--duration", "twenty"], "expected a number of seconds, got 'twenty'"),
        (["sweep", "--workers", "-3"], "argument --workers: -3: at least 1 worker"),
        (["sweep", "--workers", "0"], "at least 1 worker"),
        (["calibrate", "--workers", "-1"], "at least 1 worker"),
        (["calibrate", "--workers", "two"], "expected a whole number of worker processes"),
        (["reproduce", "--out", "/proc/x"], "argument --out: cannot write to /proc/x"),
        (["demo", "--out", "/dev/null"], "argument --out: /dev/null exists and is not a folder"),
        (["sweep", "--out", "/dev/null/x"], "cannot write to /dev/null/x: Not a directory"),
        (["wall", "--out", "/proc/x/y"], "cannot write to /proc/x/y"),
        (["zwidth", "--out", "/dev/null"], "is not a folder"),
        (["analyze", "bag", "--out", "/proc/x"], "cannot write to /proc/x"),
        (["identify", "rec.csv", "--out", "/dev/null"], "is not a folder"),
        (["experiment", "spring"], "invalid choice: 'spring'"),
        (["demo", "--can-port", "5532767"], "5532767: the first of 2 ports must be between 1024"),
        (["demo", "--can-port", "65535"], "between 1024 and 65534"),
        (["demo", "--can-port", "80"], "80: the first of 2 ports"),
        (["demo", "--can-port", "x"], "expected a TCP port number, got 'x'"),
    ],
)
def test_bad_option_is_one_line_and_exit_2(argv, needle, capsys):
    err = refused(argv, capsys)
    assert needle in err, err


def test_the_duration_bound_is_the_memory_over_what_the_run_holds(monkeypatch, capsys):
    gib16 = 16 * 2**30
    monkeypatch.setattr(commands, "memory_bytes", lambda: gib16)
    per_s = commands.TRACE_BYTES_PER_PERIOD * 1000.0  # 1 kHz
    bound = int(gib16 // per_s)
    assert commands.BATCH_TRIAL(str(bound)) == bound
    with pytest.raises(argparse.ArgumentTypeError, match=rf"at most {bound} s .*16\.0 GiB"):
        commands.BATCH_TRIAL(str(bound + 1))
    # The demo's bag holds both phases: the bound per phase is half of one phase's.
    from bam_bringup.commands.demo import PHASE_DURATION

    demo_bound = int(gib16 // (2 * commands.BAG_ANALYSIS_BYTES_PER_PERIOD * 1000.0))
    assert PHASE_DURATION(str(demo_bound)) == demo_bound
    err = refused(["demo", "--duration", str(demo_bound + 1)], capsys)
    assert f"at most {demo_bound} s" in err and "3.0 MB per second" in err, err


def test_sweep_bounds_the_duration_by_its_workers(monkeypatch, capsys):
    monkeypatch.setattr(commands, "memory_bytes", lambda: 16 * 2**30)
    one = commands.BATCH_TRIAL.bound_s()
    # Accepted for one trial at a time, refused for four at once: one line, before any work.
    assert main(["sweep", "--duration", f"{one / 2:.0f}", "--workers", "4"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, err
    assert err.startswith("bam sweep: error: argument --duration: ") and "each of 4 workers" in err


def test_an_output_folder_is_checked_without_leaving_anything(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    assert commands.writable_dir(deep) == deep
    assert list(tmp_path.iterdir()) == []  # made to check, then removed
    existing = tmp_path / "there"
    existing.mkdir()
    assert commands.writable_dir(existing) == existing
    assert list(existing.iterdir()) == []
    (tmp_path / "file").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="exists and is not a folder"):
        commands.writable_dir(tmp_path / "file")
    with pytest.raises(argparse.ArgumentTypeError, match="Not a directory"):
        commands.writable_dir(tmp_path / "file" / "sub")


def test_the_default_output_folder_is_checked_too(tmp_path, monkeypatch, capsys):
    # bam analyze's default folder is out/analysis-<bag> in the current folder.
    (tmp_path / "out").write_text("not a folder")
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", "some.mcap"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, err
    assert "bam analyze: error: --out: cannot write to out/analysis-some" in err, err


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--duration", "1e9"],
        ["experiment", "viscous", "--duration", "1e9"],
        ["reproduce", "--out", "/proc/x"],
        ["demo", "--out", "/dev/null"],
        ["sweep", "--workers", "-3", "--quick"],
        ["demo", "--duration", "nan"],
        ["experiment", "viscous", "--duration", "nan"],
    ],
)
def test_the_issue_commands_in_a_fresh_process(argv, tmp_path):
    """The exact commands of issue #19: each ran for ever, ran a graph or ended in a traceback."""
    proc = subprocess.run([BAM, *argv], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stdout == "", proc.stdout[-2000:]
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith(f"bam {argv[0]}: error: argument "), proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written (no out/ folder, no bag)


def test_config_doc_that_cannot_write_is_one_line(capsys):
    assert main(["config-doc", "--out", "/proc/x/CONFIG.md"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, err
    assert err.startswith("bam config-doc: error: cannot write /proc/x/CONFIG.md: "), err


def test_the_demo_time_limit_holds_the_longest_accepted_duration():
    """A duration the bound accepts must not be cut off by the demo's wall-time limit (it was a
    fixed 600 s: a --duration of 400 s at real time took 800 s)."""
    from bam_bringup.commands.demo import PHASE_DURATION
    from bam_bringup.demo import DemoOptions

    longest = PHASE_DURATION.bound_s()
    assert DemoOptions(out=Path("x"), duration_s=longest).time_limit_s > 2 * longest
    assert DemoOptions(out=Path("x"), duration_s=20.0).time_limit_s >= 600.0
    assert DemoOptions(out=Path("x"), timeout_s=5.0).time_limit_s == 5.0


def test_the_progress_bar_draws_on_a_terminal_only() -> None:
    """A log or a pipe gets the command's own lines: no progress bar however slow the work, so
    an error stays one line on a loaded machine (seen in CI: a slow read drew the bar before
    bam identify's one-line refusal)."""
    import io

    from bam_experiments.commands.progress import Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    pipe, tty = io.StringIO(), Tty()
    for stream in (pipe, tty):
        bar = Progress("reading", delay_s=0.0, stream=stream)
        bar(0.5)
        bar.done()
    assert pipe.getvalue() == ""
    assert "50% reading" in tty.getvalue() and tty.getvalue().endswith("\n")


def test_progress_lines_redraw_on_a_terminal_and_are_sparse_lines_in_a_log() -> None:
    """A study's or demo's progress: in place on a terminal, whole lines at most every
    ``log_every_s`` in a log (no carriage returns), the last line always."""
    import io

    from bam_experiments.commands.progress import Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    pipe, tty = io.StringIO(), Tty()
    for stream in (pipe, tty):
        shown = Progress("trial", stream=stream)
        for k in range(5):
            shown.text(f"  trial 1/2: {k}/5 s", log_every_s=3600.0)
        shown.finish("  trial 1/2: 5/5 s")
    assert pipe.getvalue() == "  trial 1/2: 0/5 s\n  trial 1/2: 5/5 s\n"
    assert "\r" not in pipe.getvalue()
    assert tty.getvalue().count("\r") == 6 and tty.getvalue().endswith("5/5 s\n")
