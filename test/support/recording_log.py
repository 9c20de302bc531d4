"""A stand-in for the node logger the ROS-free cores take (:class:`bam_msgs_py.health.Log`):
it keeps what was said, for the tests to read."""

from __future__ import annotations


class RecordingLog:
    """``lines``: every (level, message) in order; ``warnings``: the warning messages. Keyword
    arguments of the rclpy logger (e.g. ``throttle_duration_sec``) are accepted and ignored."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    @property
    def warnings(self) -> list[str]:
        return [message for level, message in self.lines if level == "warning"]

    def info(self, message: str, **kwargs: object) -> None:
        self.lines.append(("info", message))

    def warning(self, message: str, **kwargs: object) -> None:
        self.lines.append(("warning", message))

    def error(self, message: str, **kwargs: object) -> None:
        self.lines.append(("error", message))
