"""The driver's helper node ``<driver>_services``: ``/<driver>/tare`` and ``/<driver>/reset``
(std_srvs/Trigger) on an executor thread of its own.

A callback waits there for the driver's loop thread to serve the request between two cycles
(:class:`bam_driver.handshake.CoreRequests`), without blocking the driver's executor (its command
subscription) nor the loop. rclpy's EventsExecutor runs no coroutine callbacks, so a deferred
answer on the driver's own executor is not possible.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

from bam_msgs_py.node_process import BackgroundSpinner

__all__ = ["Answers", "DriverServices"]


class Answers(Protocol):
    """What answers the services (the driver node: :class:`~bam_driver.handshake.CoreRequests`
    while configured, the lifecycle's reset after a fault)."""

    def answer_tare(self, give_up: Callable[[], bool], **wait: Any) -> tuple[bool, str]: ...

    def answer_reset(self, give_up: Callable[[], bool], **wait: Any) -> tuple[bool, str]: ...


class DriverServices(Node):
    """The helper node of ``driver`` (module docstring); :meth:`close` joins its thread."""

    def __init__(self, driver: Node, requests: Answers) -> None:
        # Not the process's global arguments: ros2 launch names a lifecycle node with
        # ``-r __node:=bam_driver``, which would rename this helper too (two nodes of one name).
        super().__init__(
            f"{driver.get_name()}_services",
            namespace=driver.get_namespace(),
            context=driver.context,
            use_global_arguments=False,
        )
        name = driver.get_fully_qualified_name()
        for service, answer in (
            ("tare", requests.answer_tare),
            ("reset", requests.answer_reset),
        ):
            self.create_service(Trigger, f"{name}/{service}", self._server(answer))
        self._spinner = BackgroundSpinner(
            SingleThreadedExecutor(context=driver.context), "bam_driver_services"
        )
        self._spinner.executor.add_node(self)
        self._spinner.start()

    def _server(self, answer: Callable[..., tuple[bool, str]]) -> Any:
        def serve(req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
            resp.success, resp.message = answer(lambda: self._spinner.stopping)
            return resp

        return serve

    def close(self) -> None:
        if not self._spinner.stop():
            self.get_logger().error("service executor thread did not end")
