"""Fixtures for every bam test (see ``test/support/ros_helpers.py`` for the helpers behind them).

- ``launch``: start real processes (node executables, ``python script.py``); each one gets
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the session's ROS_DOMAIN_ID, its own process group
  and a log file; all are stopped (SIGINT → SIGTERM → SIGKILL) at teardown, and their logs are
  printed when the test failed.
- ``ros_context``: a test-side rclpy context + node + executor spinning in a background thread.
- ``ros_domain_id``: the session's domain id (1..100, from the pytest pid).
- ``colcon_ws``: the repository built with ``colcon build`` in a workspace outside it, once per
  session, and the lab PC's shell around it (``test/support/colcon_ws.py``).

Nothing the session started outlives it: every child inherits the variable :data:`SESSION_MARK`,
and at the end of the session whatever still carries it (a ``ros2 daemon`` that a ``ros2`` CLI
command of a test started in the background) is ended (``ros_helpers.marked_processes``), as
``tools/loopback-only`` does for the whole run.

Tests that use rclpy (``ros_context``, node processes, rclpy imported by the test module) are
marked ``@pytest.mark.ros``; a missing rclpy fails them. Tests that take more than about a second
on the CI machine's 2 cores (a long simulation, a ``bam`` run, a build: the time decides, not the
means) are marked ``@pytest.mark.slow`` (test/README.md). ``--unit`` (``make unit``) runs the rest
with rclpy blocked (``test/support/unit_run.py``).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_helpers import (
    SUPPORT,
    Launcher,
    RosTestContext,
    end_processes,
    marked_processes,
    process_command,
    session_domain_id,
)
from unit_run import UNIT_EXCLUDED, RclpyBlocker, block_rclpy, module_marks

SESSION_MARK = f"BAM_TEST_SESSION_{os.getpid()}"
"""The environment variable every process of this test session inherits (module doc)."""
_REPORTS = pytest.StashKey[dict]()
_UNIT_DIR = pytest.StashKey[Path]()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--unit",
        action="store_true",
        help="the ROS-free in-process tests, rclpy blocked (make unit; test/support/unit_run.py)",
    )
    parser.addoption(
        "--integration",
        action="store_true",
        help="the rest: only the tests marked ros or slow (make test's second stage)",
    )


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("--unit") and config.getoption("--integration"):
        raise pytest.UsageError("--unit and --integration select complementary tests: pick one")
    # rosidl's type-description code imports lark, which imports deprecated sre_* modules.
    config.addinivalue_line(
        "filterwarnings", "ignore:module 'sre_.*' is deprecated:DeprecationWarning"
    )
    # The session's own rclpy contexts and every child inherit these.
    os.environ["ROS_DOMAIN_ID"] = str(session_domain_id())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ[SESSION_MARK] = "1"
    # The support modules (pyproject's pythonpath for this process): the children's too, such as
    # a node script of test/support run with ``python -m``.
    path = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(SUPPORT), *(p for p in path if p != str(SUPPORT))]
    )
    if config.getoption("--unit"):
        if "rclpy" in sys.modules:
            raise pytest.UsageError("--unit: rclpy was imported before the run started")
        blocked = block_rclpy(Path(tempfile.mkdtemp(prefix="bam-unit-")))
        config.stash[_UNIT_DIR] = blocked
        sys.meta_path.insert(0, RclpyBlocker())
        os.environ["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(blocked), os.environ.get("PYTHONPATH")) if p
        )


def pytest_unconfigure(config: pytest.Config) -> None:
    left = marked_processes(SESSION_MARK)
    what = "; ".join(process_command(pid) for pid in left)
    if end_processes(left):
        sys.stderr.write(f"test session: ended {len(left)} process(es) it left running: {what}\n")
    blocked = config.stash.get(_UNIT_DIR, None)
    if blocked is not None:
        shutil.rmtree(blocked, ignore_errors=True)


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """--unit: test modules marked ``ros`` or ``slow`` as a whole are not imported at all."""
    if not config.getoption("--unit") or collection_path.suffix != ".py":
        return None
    if not collection_path.name.startswith("test_"):
        return None
    return bool(module_marks(collection_path) & set(UNIT_EXCLUDED)) or None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """--unit: leave out the tests marked ``ros`` or ``slow``; --integration: keep only those."""
    unit, integration = config.getoption("--unit"), config.getoption("--integration")
    if not (unit or integration):
        return
    keep, drop = [], []
    for item in items:
        marked = any(item.get_closest_marker(m) for m in UNIT_EXCLUDED)
        (keep if marked == integration else drop).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep
    # pytest-xdist with --dist loadgroup (make test): a module's tests stay on one worker (its
    # module fixtures, such as a demo run, run once), and every test of the colcon workspace on
    # the same one: it is built once per worker process, and two lab-PC modules at once (two
    # real-time graphs and a second workspace build) load the 2 cores enough to starve a
    # graph's 1 Hz /diagnostics (a CI rehearsal: the lifecycle session's resumed segment lost).
    # The groups with a module marked `long` are handed out first, then the others, each lot by
    # its number of tests (make test: --no-loadscope-reorder keeps this order): the last groups
    # are short ones, and the workers finish together instead of one starting a 20 s module
    # while the other runs out of work.
    groups: dict[str, list[pytest.Item]] = {}
    for item in items:
        group = "colcon_ws" if "colcon_ws" in getattr(item, "fixturenames", ()) else item.nodeid
        group = group.split("::", 1)[0]
        item.add_marker(pytest.mark.xdist_group(group))
        groups.setdefault(group, []).append(item)
    order = sorted(
        groups.values(),
        key=lambda group: (not any(i.get_closest_marker("long") for i in group), -len(group)),
    )
    items[:] = [item for group in order for item in group]


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    report = yield
    item.stash.setdefault(_REPORTS, {})[report.when] = report
    return report


def _failed(item: pytest.Item) -> bool:
    reports = item.stash.get(_REPORTS, {})
    return any(r.failed for r in reports.values())


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return session_domain_id()


@pytest.fixture(scope="session")
def colcon_ws(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """The lab PC's workspace (``colcon_ws.Workspace``), built once for the whole session."""
    if request.config.getoption("--unit"):
        pytest.fail("--unit builds nothing: mark a test that needs colcon_ws @pytest.mark.slow")
    from colcon_ws import build_workspace

    try:
        return build_workspace(tmp_path_factory.mktemp("labpc"))
    except (RuntimeError, FileNotFoundError) as exc:
        pytest.fail(str(exc))


@pytest.fixture
def launch(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Launcher]:
    """``launch(cmd, name=..., env=..., cwd=...) -> Proc``; ``launch.python(script, *args)``."""
    launcher = Launcher(tmp_path / "proc_logs")
    yield launcher
    launcher.stop_all()
    if _failed(request.node):
        for proc in launcher.procs:
            sys.stderr.write(
                f"\n===== {proc.name}: {' '.join(proc.cmd)} -> exit {proc.returncode} "
                f"({proc.log_path}) =====\n{proc.tail(200)}\n"
            )


@pytest.fixture
def ros_context() -> Iterator[RosTestContext]:
    """A fresh rclpy context with node ``bam_test_<pid>_<n>``, spun in a background thread."""
    ctx = RosTestContext()
    try:
        yield ctx
    finally:
        ctx.close()
    if ctx.spin_error is not None:
        raise ctx.spin_error
