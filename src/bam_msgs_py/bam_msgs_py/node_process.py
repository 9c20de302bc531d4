"""Process entry points for bam nodes: init, one EventsExecutor, signals, gc.freeze, clean exit.

Every node executable (``ve``, ``controller``, ``driver``, ``task``, ``container``) runs through
:func:`run_nodes`::

    def main(argv=None) -> int:
        return run_nodes(lambda args: [ControllerNode()], argv)

Why not ``rclpy.spin``: rclpy's EventsExecutor (``rclpy.experimental``; ~5 % CPU for a 1 kHz
timer here, against ~50 % for the SingleThreadedExecutor) does not react to rclpy's SIGINT
handling, and waking it from another thread while it spins deadlocks (measured on rclpy 7.1).
So rclpy is initialised without signal handlers, Python's SIGINT/SIGTERM handlers set a flag,
and the main thread spins in slices of ``spin_until_future_complete(never, timeout_sec=0.2)``
(the hot path stays in C++; the flag is seen within 0.2 s). On exit every node's ``close()``
(if it has one; e.g. the driver stops its loop and sends the safe command) runs before the node
is destroyed, and the process exits 0.

A node that cannot start (:data:`STARTUP_ERRORS`: a refused setting or parameter, a config file
or device that cannot be opened, :class:`~bam_msgs_py.names.StartupError`) logs one ERROR line,
``cannot start: <why>``, and the process exits 2, before anything is spun: no traceback, no
output. Any other exception is a bug and keeps its traceback.

Started by ``ros2 launch`` (bam's launch files set :data:`LAUNCHER_ENV` to the launch process's
pid): :func:`stop_with_launcher` makes the kernel send this process SIGTERM when its parent
ends, so the nodes stop cleanly (the driver applies its safe command) even when ``ros2 launch``
itself was ended with SIGTERM or SIGKILL; launch on SIGTERM only cancels itself and leaves its
processes running (ros2/launch#666). Their screen output has gone with the launch process; the
ROS log files (``$ROS_LOG_DIR``, ``~/.ros/log``) keep it.

DDS profile: :func:`use_bam_dds_profile` (called before ``rclpy.init()``) points Fast DDS at
``config/fastdds_profile.xml`` (a 5 s participant lease instead of 20 s, so a killed node's
endpoints leave the graph quickly) unless the environment names a profile file already or another
RMW is chosen.

Real-time scheduling (opt-in): with ``BAM_RT_PRIORITY=P`` (1..99) in the environment the main
thread is put under SCHED_FIFO at ``P`` *before* ``rclpy.init()``, so every thread created after it
(the executor, the DDS receive threads, the driver's loop thread unless it sets its own priority)
inherits it: competing normal processes then no longer delay a sample or its command. Where it is
not permitted it is skipped with a warning; unset or 0 leaves the scheduling as it was.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.experimental import EventsExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from bam_msgs_py.names import ContractError, StartupError
from bam_msgs_py.param_spec import SpecError

SPIN_SLICE_S = 0.2
"""Longest time the main thread stays in the executor before it looks at the stop flag (s)."""
RT_PRIORITY_ENV = "BAM_RT_PRIORITY"
LAUNCHER_ENV = "BAM_STOP_WITH_PID"
"""The environment variable bam's launch files set to the ``ros2 launch`` process's pid (module
doc, :func:`stop_with_launcher`)."""
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
STARTUP_EXIT_CODE = 2
"""Exit code of a node process that could not start (module doc)."""
STARTUP_ERRORS: tuple[type[BaseException], ...] = (
    StartupError,
    ContractError,  # settings, parameters, CAN map: SettingsError, ParameterSettingsError, ...
    SpecError,
    ParameterException,  # rclpy refused a value (out of its descriptor's range)
    OSError,  # a file or device that cannot be opened
)
"""What makes :func:`run_nodes` report "cannot start" in one line and exit 2 (module doc)."""


def startup_failure(exc: BaseException, program: str) -> str:
    """The one line a node that cannot start logs (``cannot start: <why>``), through the rclpy
    logger of the node (``exc.node``) or else of ``program``; the line."""
    why = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, OSError) and not isinstance(exc, StartupError) and exc.filename:
        why = f"{exc.filename}: {exc.strerror or why}"
    line = f"cannot start: {why}"
    get_logger(getattr(exc, "node", None) or program).error(line)
    return line


@contextlib.contextmanager
def startup_of(node: Node) -> Iterator[None]:
    """Name ``node`` as the one that cannot start in a :data:`STARTUP_ERRORS` raised inside
    (its ``node`` attribute: :func:`startup_failure` logs with that node's logger)."""
    try:
        yield
    except STARTUP_ERRORS as exc:
        if getattr(exc, "node", None) is None:
            with contextlib.suppress(AttributeError):
                exc.node = node.get_name()  # type: ignore[union-attr]
        raise


def apply_rt_priority_from_env() -> bool:
    """SCHED_FIFO for the calling thread at ``$BAM_RT_PRIORITY`` (module doc); True if set."""
    raw = os.environ.get(RT_PRIORITY_ENV, "").strip()
    if not raw or raw == "0":
        return False
    from bam_msgs_py.rt_loop import try_realtime

    try:
        prio = int(raw)
    except ValueError:
        print(f"{RT_PRIORITY_ENV}={raw!r} is not an integer: ignored", file=sys.stderr)
        return False
    if not 1 <= prio <= 99 or not try_realtime(prio):
        print(
            f"{RT_PRIORITY_ENV}={prio}: SCHED_FIFO not permitted here, normal scheduling",
            file=sys.stderr,
        )
        return False
    return True


DDS_PROFILE_ENVS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
DDS_PROFILE_FILE = "fastdds_profile.xml"


def use_bam_dds_profile() -> str | None:
    """Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to the project's Fast DDS profile (module doc) for
    this process, unless a profile file is set already or ``RMW_IMPLEMENTATION`` is not Fast
    DDS; the path set, or None. Call before ``rclpy.init()``."""
    if any(os.environ.get(k) for k in DDS_PROFILE_ENVS):
        return None
    if os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("", "rmw_fastrtps_cpp"):
        return None
    from bam_msgs_py.config import config_dir

    try:
        path = config_dir() / DDS_PROFILE_FILE
    except FileNotFoundError:
        return None
    if not path.is_file():
        return None
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return str(path)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stop_with_launcher(stop: Callable[[], None]) -> int | None:
    """If :data:`LAUNCHER_ENV` names the launcher's pid (taken out of the environment: this
    process's children do not inherit it), ask the kernel for SIGTERM when the parent ends
    (``PR_SET_PDEATHSIG``; the signal handlers must be installed already) and call ``stop``
    now if the launcher has ended before that; the launcher's pid, or None (no launcher, not
    Linux)."""
    raw = os.environ.pop(LAUNCHER_ENV, "")
    if not raw.strip().isdigit():
        return None
    pid = int(raw)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            return None
    except (OSError, AttributeError):
        return None
    if not _pid_alive(pid):  # ended between our fork and the prctl: nobody will signal us
        stop()
    return pid


def quiet_if_orphaned(launcher: int | None) -> bool:
    """When the launcher ``launcher`` has ended, point stdout and stderr at /dev/null: they were
    pipes to it, and a write to them would fail (the ROS log file still gets every log line);
    True if it did."""
    if launcher is None or _pid_alive(launcher):
        return False
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        for fd in (1, 2):
            os.dup2(devnull, fd)
        os.close(devnull)
    return True


class StopFlag:
    """Set by SIGINT/SIGTERM (or by code: ``flag.set()``); the spin loop ends when set."""

    def __init__(self) -> None:
        self.is_set = False
        self.signal: int | None = None

    def set(self, signum: int | None = None) -> None:
        self.is_set = True
        self.signal = signum

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, _frame: self.set(signum))


def spin_until_stopped(executor: object, stop: StopFlag, never: Future | None = None) -> None:
    """Spin ``executor`` in slices until ``stop`` is set or the context shuts down."""
    future = never if never is not None else Future()
    while not stop.is_set and rclpy.ok():
        executor.spin_until_future_complete(future, timeout_sec=SPIN_SLICE_S)  # type: ignore[attr-defined]
        if future.done():
            break


def run_nodes(
    build: Callable[[list[str]], Sequence[Node]],
    argv: Sequence[str] | None = None,
) -> int:
    """Init rclpy with ``argv`` (default ``sys.argv``), build the nodes, spin, clean up; exit code.

    ``build`` receives the arguments left after removing the ROS ones (``argv[1:]``) and returns
    the nodes to add to the one executor. A ``SystemExit`` from ``build`` shuts rclpy down and
    propagates (argparse errors exit 2); one of :data:`STARTUP_ERRORS` is logged in one line and
    the exit code is 2 (module doc); any other exception propagates.
    """
    args = list(sys.argv if argv is None else argv)
    stop = StopFlag()
    stop.install()
    launcher = stop_with_launcher(lambda: stop.set(signal.SIGTERM))
    apply_rt_priority_from_env()
    use_bam_dds_profile()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    executor = None
    try:
        user_args = rclpy.utilities.remove_ros_args(args)[1:]
        try:
            nodes = list(build(user_args))
        except STARTUP_ERRORS as exc:
            startup_failure(exc, os.path.basename(args[0]) if args else "bam")
            return STARTUP_EXIT_CODE
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        try:
            for node in nodes:
                start = getattr(node, "start", None)
                if callable(start):
                    with startup_of(node):
                        start()
        except STARTUP_ERRORS as exc:  # e.g. the driver's autostart: its backend cannot open
            startup_failure(exc, os.path.basename(args[0]) if args else "bam")
            return STARTUP_EXIT_CODE
        gc.collect()
        gc.freeze()  # start-up garbage is never scanned again: shorter gen-2 collections
        for node in nodes:
            node.get_logger().info("ready")
        spin_until_stopped(executor, stop)
    finally:
        quiet_if_orphaned(launcher)
        for node in reversed(nodes):
            close = getattr(node, "close", None)
            if callable(close):
                try:
                    close()
                except Exception as exc:
                    print(f"{node.get_name()}: close failed: {exc!r}", file=sys.stderr)
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
        # Cleaned up: a late second SIGINT/SIGTERM (ros2 launch forwards Ctrl-C after the
        # terminal's own reached us) must not kill the exiting interpreter ("process has died
        # ... exit code -2" where it had finished cleanly).
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    return 0


class BackgroundSpinner:
    """An executor spun in slices on its own thread, stopped by :meth:`stop`, which *joins* it.

    A spinning thread still inside rclpy when the interpreter exits aborts the process
    ("terminate called without an active exception", ros2/rclpy#1484), and rclpy 7.1's
    ``Executor.shutdown`` does not wait for a spin in another thread to end. So the thread spins
    ``spin_once(timeout_sec=slice_s)`` while no stop is asked for and the context is valid, and
    :meth:`stop` waits for it to leave before the executor is shut down (the caller then
    destroys its nodes)."""

    def __init__(self, executor: object, name: str, slice_s: float = 0.1) -> None:
        self.executor = executor
        self._slice_s = float(slice_s)
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> BackgroundSpinner:
        self._thread.start()
        return self

    @property
    def stopping(self) -> bool:
        """True once :meth:`stop` was called (callbacks that wait should give up)."""
        return self._stop.is_set()

    def _run(self) -> None:
        context = self.executor.context  # type: ignore[attr-defined]
        while not self._stop.is_set() and context.ok():
            try:
                self.executor.spin_once(timeout_sec=self._slice_s)  # type: ignore[attr-defined]
            except Exception as exc:  # the context shut down under us: end, keep the reason
                if context.ok() and not self._stop.is_set():
                    self.error = exc
                return

    def stop(self, timeout_s: float = 30.0) -> bool:
        """Ask the thread to end, join it (at most ``timeout_s``), shut the executor down;
        True if the thread ended."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        ended = not self._thread.is_alive()
        self.executor.shutdown(timeout_sec=1.0)  # type: ignore[attr-defined]
        return ended


def clock_ns(clock: Any) -> Callable[[], int]:
    """A function returning ``clock.now().nanoseconds`` (same clock, same value: ROS time with
    its sim-time override, or steady) without building an rclpy ``Time`` per call: about 1.7 µs
    instead of 4.5 µs, which the 1 kHz paths pay several times per sample."""
    handle = clock.handle

    def now_ns() -> int:
        with handle:
            return handle.get_now().nanoseconds

    return now_ns
