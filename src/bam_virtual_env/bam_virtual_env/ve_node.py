"""ROS 2 node rendering one virtual environment: /bam/joint_states → f_ve on /bam/ve/wrench.

``VeNode(kind)`` (node name ``bam_ve_<kind>``) declares the parameters of the VE's dataclass
(:mod:`bam_virtual_env.params`) through :class:`bam_msgs_py.parameters.ParameterBinding`, with the
``bam_ve_<kind>`` section of ``config/ve.yaml`` as defaults (``--params-file`` overrides). A runtime
``ros2 param set`` is validated by the dataclass; a rejected value keeps the old one, an accepted
one rebuilds the VE between two samples.

Event-driven: each valid joint-state sample gives one f_ve (N, ``bam_base``) stamped with the
sample's stamp (one reused message), so the controller can match it by stamp. The VE time is the
sample stamp minus the first sample's stamp (s), deterministic under sim time. A bad sample
(names, lengths, non-finite) or a VE error is counted, logged at most once per second, and gives
no output. Diagnostics at 1 Hz: kind, counts, execution time.

Executables: ``viscous``, ``coulomb``, ``wall``, ``free`` (one per kind), or ``ve --kind KIND``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from bam_msgs_py.convert import fill_wrench, joint_state_from_msg
from bam_msgs_py.diagnostics import OK, WARN, DiagnosticsPublisher, dict_status
from bam_msgs_py.health import ExecStats
from bam_msgs_py.names import BASE_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
from bam_msgs_py.run_node import clock_ns, run_nodes
from bam_msgs_py.settings import SettingsError, to_dict
from bam_virtual_env.registry import KINDS, PARAMS, load_ve_params, make_params, make_ve

_FUTURE_TOL_NS = 250_000_000
"""A joint state stamped more than this after the node clock's now is rejected (counted)."""


def _defaults(kind: str) -> Any:
    """The VE's params from config/ve.yaml (its dataclass defaults if the file has no section)."""
    try:
        return make_params(kind, load_ve_params(kind))
    except (FileNotFoundError, SettingsError):
        return PARAMS[kind]()


class VeNode(Node):
    """Renders the VE ``kind`` ("viscous", "coulomb", "wall", "free") on every joint state."""

    def __init__(self, kind: str, *, node_name: str | None = None, **node_kwargs: Any) -> None:
        if kind not in KINDS:
            raise ValueError(
                f"unknown virtual environment kind {kind!r}; known: {', '.join(KINDS)}"
            )
        super().__init__(node_name or NodeNames.virtual_env(kind), **node_kwargs)
        self.kind = kind
        self._params = ParameterBinding(
            self,
            _defaults(kind),
            validate=lambda m: make_params(kind, m),
            on_change=self._on_params,
        )
        self._ve = make_ve(kind, to_dict(self._params.value))
        self._msg = WrenchStamped()
        self._t0_ns: int | None = None
        self.counts = {
            "samples": 0,
            "published": 0,
            "rejected": 0,
            "rejected_stamp": 0,
            "param_changes": 0,
        }
        self._newest_ns = -1
        self.last_error = ""
        self._exec = ExecStats()
        self._now_ns = clock_ns(self.get_clock())
        self._pub = self.create_publisher(WrenchStamped, Topics.VE_WRENCH, STREAM_PUB_QOS)
        self._sub = self.create_subscription(
            JointState, Topics.JOINT_STATES, self._on_joint_state, SENSOR_QOS
        )
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(self._status, "state")

    @property
    def params(self) -> Any:
        return self._params.value

    def _on_params(self, params: Any) -> None:
        self._ve = make_ve(self.kind, to_dict(params))  # validated already; swap atomically
        self.counts["param_changes"] += 1
        self.get_logger().info(f"parameters changed: {to_dict(params)}")

    def _reject(self, why: str) -> None:
        self.counts["rejected"] += 1
        self.last_error = why
        self.get_logger().warning(f"rejected input: {why}", throttle_duration_sec=1.0)

    def _on_joint_state(self, msg: JointState) -> None:
        t_start = time.perf_counter_ns()
        self.counts["samples"] += 1
        try:
            sample = joint_state_from_msg(msg)
        except ContractError as exc:
            self._reject(str(exc))
            return
        now = self._now_ns()
        if sample.stamp_ns > now + _FUTURE_TOL_NS or sample.stamp_ns < self._newest_ns:
            # from the future (would also set a wrong VE time origin) or older than the newest
            # sample (replayed / reordered): no f_ve for it
            self.counts["rejected_stamp"] += 1
            self._reject(
                f"joint state stamp {sample.stamp_ns} ns: "
                + ("in the future" if sample.stamp_ns > now else "older than the newest")
            )
            return
        self._newest_ns = sample.stamp_ns
        if self._t0_ns is None:
            self._t0_ns = sample.stamp_ns
        t = (sample.stamp_ns - self._t0_ns) * 1e-9
        try:
            f = self._ve.force(t, sample.position, sample.velocity)
            fill_wrench(self._msg, sample.stamp_ns, BASE_FRAME, f)
        except (ValueError, ContractError) as exc:
            self._reject(f"VE {self.kind}: {exc}")
            return
        self._pub.publish(self._msg)
        self.counts["published"] += 1
        self._exec.record(time.perf_counter_ns() - t_start)

    def _status(self) -> Any:
        values: dict[str, Any] = {"kind": self.kind, **self.counts, "last_error": self.last_error}
        values.update(self._exec.snapshot())
        level = WARN if self.counts["rejected"] else OK
        msg = f"{self.counts['rejected']} rejected samples" if self.counts["rejected"] else ""
        return dict_status(f"{self.get_name()}: state", values, level, msg)


def main(argv: Sequence[str] | None = None, kind: str | None = None) -> int:
    """``ve --kind KIND [--ros-args ...]`` (or a per-kind executable that fixes ``kind``)."""

    def build(args: list[str]) -> list[Node]:
        parser = argparse.ArgumentParser(prog=kind or "ve", description="bam virtual environment")
        if kind is None:
            parser.add_argument("--kind", choices=KINDS, required=True)
        opts = parser.parse_args(args)
        return [VeNode(kind or opts.kind)]

    return run_nodes(build, argv)


def main_viscous() -> int:
    return main(kind="viscous")


def main_coulomb() -> int:
    return main(kind="coulomb")


def main_wall() -> int:
    return main(kind="wall")


def main_free() -> int:
    return main(kind="free")
