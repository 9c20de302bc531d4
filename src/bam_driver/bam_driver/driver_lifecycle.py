"""The driver's lifecycle (``rclpy.lifecycle``): the transitions of the managed BAM driver.

:class:`ManagedDriver` is the base of :class:`bam_driver.driver_node.DriverNode`: the node
builds its publishers, subscriptions, loop and diagnostics; this class opens and closes the
backend and switches commanding on and off at the transitions (``ros2 lifecycle get/set
/bam_driver``).

**A managed (lifecycle) node** (``rclpy.lifecycle``; ``ros2 lifecycle get/set /bam_driver``):

- *unconfigured*: parameters declared and validated (a refused value: the process says why and
  exits 2, before any state), no backend;
- *configure*: the backend opened and its devices checked (CAN: the start-up configuration);
  the loop starts: samples are published, the safe command applied every cycle;
- *activate*: commands accepted (a command held from before is dropped);
- *deactivate*: **the software stop**: the safe command (motor 0, brakes at their safe torque)
  from the next cycle on, commands refused (counted: ``commands_refused_inactive``); the samples
  keep coming, so a recording shows the stop;
- *cleanup* / *shutdown*: the loop stopped, the safe command applied, the backend closed.

A latched fault (a backend exception, a non-finite sample, a failed device start-up) is the
lifecycle's error path: the driver runs its own transition out of active (or inactive), which
ends in ErrorProcessing and then *unconfigured*, the fault named in ``<driver>: state``
(ERROR). There the backend stays open and the loop sends the safe command every cycle (a
closed bus would leave a CAN device to its own watchdogs); ``configure`` is the reset (the
backend's start-up runs again; ``~/reset`` does configure and activate in one call). With
``autostart`` (default true: ``ros2 run``) the node configures and activates itself at start;
the launch files set it false and drive the transitions with launch_ros lifecycle events. In
lockstep the first step also waits for the first activate, so the device time starts with the
first command that is applied, whenever the activate came (a run stays reproducible).
"""

from __future__ import annotations

import threading
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from bam_driver.backends import make_backend
from bam_driver.driver_core import DriverCore
from bam_driver.handshake import CoreRequests
from bam_driver.lockstep import LockstepScheduler
from bam_msgs_py.names import StartupError
from bam_msgs_py.node_process import STARTUP_ERRORS
from bam_msgs_py.rt_loop import RtLoop

__all__ = ["ManagedDriver"]


class ManagedDriver(LifecycleNode):
    """The lifecycle of the BAM driver (module docstring). The subclass provides the loop's
    parts (``_settings``, ``_params``, ``slot``, ``gate``, ``_stop``, ``_diag``, ``_helper``,
    ``_rt_cycle``, ``_lockstep_run``, ``_recorder_has``, ``_on_end``, ``streams``) and sets the
    state below in its ``__init__`` before anything can transition."""

    backend: Any
    core: DriverCore | None
    requests: CoreRequests | None

    # ------------------------------------------------------------------ lifecycle
    @property
    def lifecycle_state(self) -> str:
        """The lifecycle's current state label (``unconfigured``, ``configuring``, ...)."""
        return str(self._state_machine.current_state[1])

    @property
    def commanding_state(self) -> str:
        """The primary state as far as the device is concerned (what ``<driver>: state`` says,
        also while a transition runs): ``active`` (commands applied), ``inactive`` (loop
        running, safe command), ``unconfigured`` (no backend, or the fault hold), ``finalized``."""
        if self._active:
            return "active"
        if self.core is None or self._hold:
            return "finalized" if self.lifecycle_state == "finalized" else "unconfigured"
        return "inactive"

    def start(self) -> None:
        """Called by run_nodes once the executor has the node: with ``autostart`` configure and
        activate (a configure that fails says why and leaves the node unconfigured, as any
        lifecycle manager's would)."""
        if not self._autostart:
            self.get_logger().info(
                "unconfigured; waiting for a lifecycle manager "
                "(ros2 lifecycle set <driver> configure, then activate)"
            )
            return
        self.trigger_configure()
        if self._open_exc is not None:  # asked to come up and cannot: one line, exit 2
            raise self._open_exc
        if self.lifecycle_state == "inactive":
            self.trigger_activate()

    def _make_loops(self) -> tuple[RtLoop, LockstepScheduler]:
        """A fresh real-time loop and lockstep scheduler (each configure: a stopped RtLoop is
        not restarted)."""
        s, p = self._settings.value, self._params.value
        period_ns = round(1e9 / p.rate_hz)
        loop = RtLoop(
            period_ns,
            self._rt_cycle,
            name=self.get_name(),
            realtime_priority=s.realtime_priority or None,
        )
        scheduler = LockstepScheduler(
            period_ns,
            timeout_s=s.lockstep_timeout_s,
            startup_timeout_s=s.lockstep_startup_timeout_s,
            wait_subscribers=s.lockstep_wait_subscribers,
            max_speed=s.lockstep_max_speed,
            wait_answer=self.slot.wait_for,
            subscribers=self.streams.joint_states.get_subscription_count,
            stop=self._stop,
            gate=self.gate,
            ready=self._recorder_has,
            end_ns=round(s.lockstep_end_s * 1e9),
            on_end=self._on_end,
        )
        return loop, scheduler

    def _transition(self, what: str, body: Any) -> TransitionCallbackReturn:
        """Run a transition's body; an exception is logged with its reason (rclpy would turn
        it into a silent ERROR) and returned as ERROR."""
        try:
            result = body()
        except Exception as exc:
            self.last_error = f"{what} failed: {exc}"
            self.get_logger().error(self.last_error)
            return TransitionCallbackReturn.ERROR
        self._diag.publish_now()  # every state change is on /diagnostics at once
        return result

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the backend, check its devices, start the loop (safe command every cycle); after
        a fault (the backend still open) reset it: the backend's start-up runs again."""
        return self._transition("configure", self._configure)

    def _configure(self) -> TransitionCallbackReturn:
        if self._hold:
            ok, why = self._reset_in_place()
            if not ok:
                self.get_logger().error(f"configure: the fault is not cleared: {why}")
                return TransitionCallbackReturn.FAILURE
            self._hold = False
            self.get_logger().info(f"configured: fault reset ({why})")
            return TransitionCallbackReturn.SUCCESS
        self._open_error = ""
        self._open_exc = None
        try:
            self.backend = make_backend(self._settings.value, log=self.get_logger().info)
        except Exception as exc:  # a bus or file that cannot be opened
            self._open_exc = exc if isinstance(exc, STARTUP_ERRORS) else StartupError(str(exc))
            self._open_error = " ".join(str(exc).split()) or type(exc).__name__
            self.last_error = f"configure failed: {self._open_error}"
            if not self._autostart:  # a lifecycle manager's configure: stay, say how to retry
                self.get_logger().error(
                    f"{self.last_error}; unconfigured (retry: ros2 lifecycle set "
                    f"{self.get_fully_qualified_name()} configure)"
                )
            return TransitionCallbackReturn.FAILURE
        self.core = DriverCore(self.backend, self._params.value)
        self.requests = CoreRequests(self.core)
        self._stop.clear()
        self._closed = False
        self._loop, self.scheduler = self._make_loops()
        failed, text = self.core.start_backend()
        self._start_loop()
        if failed:  # latched in the backend: the loop sends only the safe frames
            self.last_error = text
            self.get_logger().error(f"configure: device start-up failed: {text}")
            self._hold = True
            return TransitionCallbackReturn.FAILURE
        if text:
            self.get_logger().info(text)
        self.get_logger().info(
            "configured: backend open, safe command applied; activate to command"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Accept commands (none held from before); refused while a fault is latched."""

        def body() -> TransitionCallbackReturn:
            assert self.core is not None
            if self.core.fault:
                self.get_logger().error(
                    f"activate refused: fault latched ({self.core.fault}); configure resets it"
                )
                return TransitionCallbackReturn.FAILURE
            self.slot.put(None)
            self._mark(True)
            self.get_logger().info("active: accepting commands")
            return TransitionCallbackReturn.SUCCESS

        return self._transition("activate", body)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The software stop: the safe command from the next cycle on, commands refused. With a
        fault latched this ends in the error path (ErrorProcessing, then unconfigured)."""

        def body() -> TransitionCallbackReturn:
            self._mark(False)
            self.slot.put(None)
            if self.core is not None and self.core.fault:
                return TransitionCallbackReturn.ERROR
            self.get_logger().warning(
                "inactive (software stop): safe command applied (motor 0), commands refused; "
                "activate resumes"
            )
            return TransitionCallbackReturn.SUCCESS

        return self._transition("deactivate", body)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the loop, apply the safe command, close the backend (a latched fault: the error
        path instead, the backend kept open)."""

        def body() -> TransitionCallbackReturn:
            if self.core is not None and self.core.fault:
                return TransitionCallbackReturn.ERROR
            self._teardown()
            return TransitionCallbackReturn.SUCCESS

        return self._transition("cleanup", body)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the loop, apply the safe command, close the backend."""

        def body() -> TransitionCallbackReturn:
            self._active = False
            self._hold = False
            if self.core is None:
                self.get_logger().info("stopped: unconfigured, no backend was open")
            self._teardown()
            return TransitionCallbackReturn.SUCCESS

        return self._transition("shutdown", body)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The error path (a latched fault): the safe command every cycle, the backend kept open,
        then unconfigured; configure resets the fault."""
        self._active = False
        self.slot.put(None)
        if self.core is not None:
            self._hold = True
            self.get_logger().error(
                f"fault latched ({self.core.fault or self.last_error}): unconfigured, safe "
                "command applied every cycle; configure (or ~/reset) resets it"
            )
        else:
            self.get_logger().error(f"error: unconfigured ({self.last_error})")
        self._diag.publish_now()
        return TransitionCallbackReturn.SUCCESS

    def _mark(self, active: bool) -> None:
        """Commands on or off from the next cycle on; that cycle's stamp becomes
        ``lifecycle_since_ns`` (the bag's evidence of the stop: segmentation cuts there)."""
        self._mark_cycles = 0 if self.core is None else self.core.counters["cycles"]
        self.lifecycle_since_ns = 0  # not known until that cycle (the status says so meanwhile)
        self._mark_pending = active
        self._active = active
        self._ever_active = self._ever_active or active

    def _start_loop(self) -> None:
        if self.lockstep:
            self._lock_thread = threading.Thread(
                target=self._lockstep_run, name="bam_driver_lockstep", daemon=True
            )
            self._lock_thread.start()
        else:
            self._loop.start()

    def _teardown(self) -> None:
        """Stop the loop, apply the safe command (motor 0), close the backend (if open)."""
        self._active = False
        self._stop.set()
        self.slot.wake()
        self.gate.wake()
        if self._lock_thread is not None:
            self._lock_thread.join(5.0)
            self._lock_thread = None
        self._loop.stop()
        if self.core is not None:
            self.core.close()  # DriverCore: safe command to the backend, then close it
            what = "stopped" if self._closed else "cleaned up"
            self.get_logger().info(f"{what}: safe command applied (motor 0), backend closed")
        self.core = None
        self.requests = None
        self.backend = None
        self._frame = None

    def _watch_fault(self) -> None:
        """A fault latched by the loop takes the lifecycle's error path (module doc)."""
        core = self.core
        if core is None or not core.fault or self._hold:
            return
        state = self.lifecycle_state
        if state == "active":
            self.trigger_deactivate()
        elif state == "inactive":
            self.trigger_cleanup()

    # ------------------------------------------------------------------ services
    def answer_tare(self, give_up: Any, **wait: Any) -> tuple[bool, str]:
        """``~/tare`` (the loop serves it between two cycles; refused without a loop)."""
        requests = self.requests
        if requests is None:
            return False, f"refused: the driver is {self.lifecycle_state} (configure it first)"
        return requests.answer_tare(give_up, **wait)

    def answer_reset(self, give_up: Any, **wait: Any) -> tuple[bool, str]:
        """``~/reset``: after a fault, configure (the fault reset) and activate; else clear what
        the core latched in place."""
        if self._hold:
            self.trigger_configure()
            if self.lifecycle_state != "inactive":
                return False, f"fault not cleared: {self.last_error or self.lifecycle_state}"
            self.trigger_activate()
            return self.lifecycle_state == "active", f"fault reset; {self.lifecycle_state}"
        if self.requests is None:
            return False, f"nothing to reset: the driver is {self.lifecycle_state}"
        return self.requests.answer_reset(give_up, **wait)

    def _reset_in_place(self) -> tuple[bool, str]:
        assert self.requests is not None
        return self.requests.answer_reset(lambda: self._closed)

    def close(self) -> None:
        """The shutdown transition (if not finalized yet), then the service helper. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self.lifecycle_state != "finalized":
            self.trigger_shutdown()
        if self.core is not None:  # a shutdown that did not run its callback
            self._teardown()
        self._helper.close()
        self._helper.destroy_node()
