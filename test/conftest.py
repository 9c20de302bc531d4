"""Fixtures for every bam test (see ``test/ros_helpers.py`` for the helpers behind them).

- ``launch``: start real processes (node executables, ``python script.py``); each one gets
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the session's ROS_DOMAIN_ID, its own process group
  and a log file; all are stopped (SIGINT → SIGTERM → SIGKILL) at teardown, and their logs are
  printed when the test failed.
- ``ros_context``: a test-side rclpy context + node + executor spinning in a background thread.
- ``ros_domain_id``: the session's domain id (1..100, from the pytest pid).
- ``colcon_ws``: the repository built with ``colcon build`` in a workspace outside it, once per
  session, and the lab PC's shell around it (``test/colcon_ws.py``).

Tests using ``ros_context`` need rclpy (a missing rclpy fails them); mark them ``@pytest.mark.ros``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ros_helpers import Launcher, RosTestContext, session_domain_id

_REPORTS = pytest.StashKey[dict]()


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros: starts real rclpy processes (loopback only)")
    config.addinivalue_line("markers", "slow: takes more than a few seconds")
    # rosidl's type-description code imports lark, which imports deprecated sre_* modules.
    config.addinivalue_line(
        "filterwarnings", "ignore:module 'sre_.*' is deprecated:DeprecationWarning"
    )
    # The session's own rclpy contexts and every child inherit these.
    os.environ["ROS_DOMAIN_ID"] = str(session_domain_id())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)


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
def colcon_ws(tmp_path_factory: pytest.TempPathFactory):
    """The lab PC's workspace (``colcon_ws.Workspace``), built once for the whole session."""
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
