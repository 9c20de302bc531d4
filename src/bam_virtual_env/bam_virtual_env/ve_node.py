"""ROS 2 node rendering one virtual environment: /bam/joint_states → f_ve on /bam/ve/wrench.

``VeNode(kind)`` (node name ``bam_ve_<kind>``) declares the parameters of the VE's dataclass
(:mod:`bam_virtual_env.params`) through :class:`bam_msgs_py.parameters.ParameterBinding`, with the
``bam_ve_<kind>`` section of ``config/ve.yaml`` as defaults (``--params-file`` overrides). A runtime
``ros2 param set`` is validated by the dataclass; a rejected value keeps the old one, an accepted
one rebuilds the VE between two samples.

Event-driven: each valid joint-state sample gives one f_ve (N, ``bam_base``) stamped with the
sample's stamp, so the controller can match it by stamp (received raw and published as bytes,
through the CDR converters of :mod:`bam_msgs_py.convert`: no message objects per sample). The
decisions are :class:`bam_virtual_env.renderer.VeRenderer`'s: the VE time is the sample stamp
minus the first sample's stamp (s), deterministic under sim time; a bad sample (names, lengths,
non-finite, a stamp from the future or older than the newest) or a VE error is counted, logged at
most once per second, and gives no output. Diagnostics at 1 Hz: kind, counts, execution time.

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

from bam_msgs_py.convert import joint_state_from_cdr, wrench_cdr
from bam_msgs_py.diagnostics import DiagnosticsPublisher, health_status, status_label
from bam_msgs_py.names import BASE_FRAME, ContractError, NodeNames, Topics
from bam_msgs_py.node_process import clock_ns, run_nodes
from bam_msgs_py.parameters import ParameterBinding
from bam_msgs_py.qos import SENSOR_QOS, STREAM_PUB_QOS
from bam_msgs_py.settings import merge, to_dict
from bam_virtual_env.params import VeNodeSettings
from bam_virtual_env.registry import KINDS, make_params, make_ve, ve_defaults
from bam_virtual_env.renderer import VeRenderer


class VeNode(Node):
    """Renders the VE ``kind`` ("viscous", "coulomb", "wall", "free") on every joint state."""

    def __init__(self, kind: str, *, node_name: str | None = None, **node_kwargs: Any) -> None:
        defaults = ve_defaults(kind)  # ValueError for an unknown kind, before any node exists
        super().__init__(node_name or NodeNames.virtual_env(kind), **node_kwargs)
        self.kind = kind
        self._settings = ParameterBinding(
            self,
            VeNodeSettings(),
            validate=lambda m: merge(VeNodeSettings(), m),
            on_change=self._on_settings,
        )
        self._params = ParameterBinding(
            self, defaults, validate=lambda m: make_params(kind, m), on_change=self._on_params
        )
        self.renderer = VeRenderer(
            kind, make_ve(kind, to_dict(self._params.value)), self.get_logger()
        )
        self._on_settings(self._settings.value)
        self._now_ns = clock_ns(self.get_clock())
        self._pub = self.create_publisher(WrenchStamped, Topics.VE_WRENCH, STREAM_PUB_QOS)
        self._sub = self.create_subscription(
            JointState, Topics.JOINT_STATES, self._on_joint_state, SENSOR_QOS, raw=True
        )
        self._diag = DiagnosticsPublisher(self)
        self._diag.add(
            lambda: health_status(f"{status_label(self)}: state", self.renderer.health()), "state"
        )

    @property
    def params(self) -> Any:
        return self._params.value

    def _on_settings(self, settings: VeNodeSettings) -> None:
        origin = settings.time_origin_s
        self.renderer.set_time_origin(None if origin < 0.0 else round(origin * 1e9))

    def _on_params(self, params: Any) -> None:
        self.renderer.set_ve(make_ve(self.kind, to_dict(params)))  # validated: swap atomically
        self.get_logger().info(f"parameters changed: {to_dict(params)}")

    def _on_joint_state(self, data: bytes) -> None:
        t_start = time.perf_counter_ns()
        try:
            stamp, q, qd = joint_state_from_cdr(data)
        except ContractError as exc:
            self.renderer.malformed(str(exc))
            return
        f = self.renderer.render(stamp, q, qd, self._now_ns())
        if f is None:
            return
        try:
            out = wrench_cdr(stamp, BASE_FRAME, f)
        except ContractError as exc:
            self.renderer.reject(f"VE {self.kind}: {exc}")
            return
        self._pub.publish(out)
        self.renderer.published(t_start)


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
