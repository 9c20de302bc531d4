"""The parameters in force of the bam nodes, asked over their parameter services (ROS shell).

Used by the recorder at the end of a session. The service clients live on a helper node with its
own executor thread and are kept (never destroyed while spinning), so the executor of the
recording subscriptions is never disturbed.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import rclpy
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python

from bam_msgs_py.names import resolve
from bam_msgs_py.node_process import BackgroundSpinner

__all__ = ["ParameterCollector"]


class ParameterCollector:
    """Ask nodes for their parameters (``list_parameters`` then ``get_parameters``)."""

    def __init__(self, name: str, context: Context) -> None:
        self._name = name
        self._context = context
        self._helper: Node | None = None
        self._spin: BackgroundSpinner | None = None
        self._clients: dict[str, object] = {}

    def collect(
        self, nodes: Iterable[str], timeout_s: float, namespace: str = "/"
    ) -> dict[str, dict[str, object]]:
        """Node name (no leading slash) → {parameter: value} of the nodes of ``namespace`` that
        answer in time."""
        found: dict[str, dict[str, object]] = {}
        for node in sorted(nodes):
            base = resolve(node, namespace)
            listed = self._call(
                ListParameters, f"{base}/list_parameters", ListParameters.Request(), timeout_s
            )
            if listed is None:
                continue
            req = GetParameters.Request(names=list(listed.result.names))  # type: ignore[attr-defined]
            got = self._call(GetParameters, f"{base}/get_parameters", req, timeout_s)
            if got is None:
                continue
            values = got.values  # type: ignore[attr-defined]
            found[node] = {
                n: parameter_value_to_python(v) for n, v in zip(req.names, values, strict=True)
            }
        return found

    def _call(self, srv_type: type, name: str, request: object, timeout_s: float) -> object:
        helper = self._node()
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = helper.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout_s):  # type: ignore[attr-defined]
            return None
        future = client.call_async(request)  # type: ignore[attr-defined]
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        return future.result() if future.done() else None

    def _node(self) -> Node:
        if self._helper is None:
            self._helper = rclpy.create_node(self._name, context=self._context)
            self._spin = BackgroundSpinner(
                rclpy.executors.SingleThreadedExecutor(context=self._context), self._name
            )
            self._spin.executor.add_node(self._helper)
            self._spin.start()
        return self._helper

    def close(self) -> None:
        """Stop the helper (its thread joined first). Idempotent."""
        if self._helper is not None and self._spin is not None:
            self._spin.stop()
            self._helper.destroy_node()
            self._helper = None
