"""A driver that cannot start says why in one ERROR line and exits 2 (issue #19): a CAN bus that
cannot be opened (``backend:=can can_interface:=socketcan`` where no SocketCAN exists: the test
session's loopback-only namespace has no CAN device), a map file that does not exist, a refused
parameter. Nothing is spun and nothing published: with no bus no frame, not even the safe one,
reaches the device, whose own watchdogs hold it; the process exit tells ``ros2 launch`` or a
supervisor. The other nodes start the same way (``bam_msgs_py.node_process.run_nodes``)."""

from __future__ import annotations

import re

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ERROR_LINE = re.compile(r"^\[ERROR\] \[[\d.]+\] \[(\w+)\]: (.*)$", re.M)


def _refused(proc) -> tuple[str, str]:
    """Wait for the exit; assert code 2, one ERROR line, no traceback, never ready; (logger,
    message) of the line."""
    assert proc.wait() == 2, proc.describe()
    out = proc.output()
    errors = ERROR_LINE.findall(out)
    assert len(errors) == 1, out
    assert "Traceback" not in out and "]: ready" not in out, out
    return errors[0]


def test_driver_without_a_can_device_exits_2_with_one_line(launch):
    proc = launch(
        [
            "driver",
            *DRIVER_ARGS,
            "-p",
            "backend:=can",
            "-p",
            "can_interface:=socketcan",
            "-p",
            "can_channel_main:=can0",
        ],
        name="driver",
    )
    logger, message = _refused(proc)
    assert logger == "bam_driver", message
    # Which channel, its interface and channel string, and why (the errno and its meaning:
    # no CAN sockets in this namespace, or no such device).
    m = re.fullmatch(
        r"cannot start: cannot open CAN channel main \(interface socketcan, channel can0\): "
        r"\[Errno (\d+)\] ([^;]+)(; .+)?",
        message,
    )
    assert m, message
    print(f"driver without CAN: {message}")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["-p", "backend:=can", "-p", "can_map:=/no/such_map.yaml"], "/no/such_map.yaml: No such"),
        (["-p", "seed:=-1"], "seed"),
        (["-p", "backend:=serial"], "backend: must be one of 'sim', 'can', got 'serial'"),
    ],
)
def test_driver_with_bad_settings_exits_2_with_one_line(launch, args, needle):
    logger, message = _refused(launch(["driver", *DRIVER_ARGS, *args], name="driver"))
    assert logger == "bam_driver" and message.startswith("cannot start: "), message
    assert needle in message, message


def test_controller_with_a_refused_gain_exits_2_with_one_line(launch):
    _, message = _refused(
        launch(["controller", *CONTROLLER_ARGS, "-p", "kc:=0.9"], name="controller")
    )
    assert message.startswith("cannot start: ") and "passivity bound" in message, message
