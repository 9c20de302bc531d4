"""sim_firmware's python-can-remote servers: a client that went away is one event, not a
traceback (the driver stopped before the firmware: the REAL_DEVICE.md rehearsal's order)."""

from __future__ import annotations

import errno
import json
import threading

import pytest

from bam_sim.firmware import cli


def test_a_vanished_client_is_recognised_through_the_exception_chain() -> None:
    try:
        try:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")
        except BrokenPipeError as first:
            raise OSError(errno.ENOTCONN, "Transport endpoint is not connected") from first
    except OSError as exc:
        assert cli._is_disconnect(exc)
    assert cli._is_disconnect(ConnectionResetError())
    assert not cli._is_disconnect(ValueError("a bug"))
    assert not cli._is_disconnect(OSError(errno.EACCES, "denied"))
    assert not cli._is_disconnect(None)


def test_a_server_thread_ending_on_a_vanished_client_emits_one_event() -> None:
    events: list[dict] = []
    default = threading.excepthook
    try:
        cli._quiet_disconnects(events.append)

        def sender() -> None:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        t = threading.Thread(target=sender, name="_send_to_client")
        t.start()
        t.join()
        assert events == [{"event": "client gone", "thread": "_send_to_client"}]
    finally:
        threading.excepthook = default


def test_the_server_reports_a_vanished_client_as_an_event() -> None:
    events: list[dict] = []
    server = cli._remote_server("127.0.0.1", 0, "test_disconnect", events.append)
    try:
        try:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")
        except BrokenPipeError:
            server.handle_error(None, ("127.0.0.1", 1))
    finally:
        server.server_close()
    assert events == [{"event": "client gone", "port": 0}]


@pytest.mark.slow
def test_every_firmware_event_line_carries_its_cycle() -> None:
    """The tests and tools that read sim_firmware's events filter them by cycle."""
    import subprocess
    import sys

    from bam_sim.firmware.loopback import free_loopback_ports

    port = str(free_loopback_ports(2))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "bam_sim.firmware.cli",
            "--port",
            port,
            "--cycles",
            "5",
            "--no-operator",
            "--host",
            "127.0.0.1",
            "--transport",
            "socketcand",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    events = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert events and all("cycle" in e for e in events), events
