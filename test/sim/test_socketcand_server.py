"""The socketcand-protocol server (github.com/linux-can/socketcand doc/protocol.md) against
python-can's own ``socketcand`` client, on 127.0.0.1 only."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import can
import pytest

from bam_sim.firmware.socketcand_server import SocketcandServerBus


@pytest.fixture
def server() -> Iterator[SocketcandServerBus]:
    srv = SocketcandServerBus("can0", "127.0.0.1", 0)
    yield srv
    srv.shutdown()


def _client(srv: SocketcandServerBus, **kw: object) -> can.BusABC:
    return can.Bus(interface="socketcand", host="127.0.0.1", port=srv.port, channel="can0", **kw)


def _raw(srv: SocketcandServerBus) -> socket.socket:
    """A hand-driven protocol client, in RAW mode."""
    s = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
    assert s.recv(64) == b"< hi >"
    s.sendall(b"< open can0 >")
    assert s.recv(64) == b"< ok >"
    s.sendall(b"< rawmode >")
    assert s.recv(64) == b"< ok >"
    return s


def _wait(cond: object, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():  # type: ignore[operator]
        assert time.monotonic() < deadline, "condition not met"
        time.sleep(0.01)


def test_handshake_and_frames_both_ways(server: SocketcandServerBus) -> None:
    bus = _client(server, bitrate=1_000_000)  # the map's kwargs: bitrate is ignored
    try:
        t0 = time.time()
        bus.send(can.Message(arbitration_id=0x123, data=b"\x01\xff\x00", is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x1ABCDEF0, data=bytes(range(8)), is_extended_id=True))
        got = [server.recv(2.0) for _ in range(3)]
        assert [(m.arbitration_id, m.is_extended_id, bytes(m.data), m.dlc) for m in got] == [
            (0x123, False, b"\x01\xff\x00", 3),
            (0x080, False, b"", 0),
            (0x1ABCDEF0, True, bytes(range(8)), 8),
        ]
        assert all(abs(m.timestamp - t0) < 5 for m in got)

        server.send(can.Message(arbitration_id=0x181, data=b"\xde\xad", is_extended_id=False))
        server.send(can.Message(arbitration_id=0x701, data=b"", is_extended_id=False))
        server.send(can.Message(arbitration_id=0x18FF0001, data=b"\x05", is_extended_id=True))
        server.send(can.Message(arbitration_id=0x040, is_error_frame=True, data=bytes(8)))
        rx = [bus.recv(2.0) for _ in range(4)]
        assert [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in rx[:3]] == [
            (0x181, False, b"\xde\xad"),
            (0x701, False, b""),
            (0x18FF0001, True, b"\x05"),
        ]
        assert rx[3].is_error_frame and rx[3].arbitration_id == 0x040  # bus-off class bit
        assert all(abs(m.timestamp - t0) < 5 for m in rx)  # server's wall-clock time
        assert server.recv(0.05) is None  # nothing echoed back to the device
        assert bus.recv(0.05) is None
    finally:
        bus.shutdown()


def test_two_clients_see_each_others_frames_not_their_own(server: SocketcandServerBus) -> None:
    a, b = _client(server), _client(server, tcp_tune=True)
    try:
        a.send(can.Message(arbitration_id=0x201, data=b"\x01", is_extended_id=False))
        m = b.recv(2.0)
        assert m is not None and (m.arbitration_id, bytes(m.data)) == (0x201, b"\x01")
        assert server.recv(2.0).arbitration_id == 0x201
        b.send(can.Message(arbitration_id=0x202, data=b"\x02", is_extended_id=False))
        m = a.recv(2.0)
        assert m is not None and (m.arbitration_id, bytes(m.data)) == (0x202, b"\x02")
        assert server.recv(2.0).arbitration_id == 0x202
        assert a.recv(0.1) is None and b.recv(0.1) is None
    finally:
        a.shutdown()
        b.shutdown()


@pytest.mark.parametrize("host", ["0.0.0.0", "", "192.0.2.1", "::"])
def test_bind_to_non_loopback_is_refused(host: str) -> None:
    with pytest.raises(ValueError, match="loopback only"):
        SocketcandServerBus("can0", host, 0)


def test_sim_firmware_refuses_non_loopback_host() -> None:
    from bam_sim.firmware.cli import main

    with pytest.raises(SystemExit, match="loopback only"):
        main(["--host", "0.0.0.0", "--transport", "socketcand"])  # refused before binding


def test_disconnecting_clients_do_not_break_the_server(server: SocketcandServerBus) -> None:
    keep = _client(server)
    gone = _client(server)
    gone.shutdown()  # orderly close
    reset = _raw(server)
    reset.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
    reset.close()  # RST
    half = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    half.sendall(b"< open can0 ")  # leaves mid-command
    half.close()
    try:
        _wait(lambda: server.clients == 1)
        for i in range(20):
            server.send(can.Message(arbitration_id=0x180 + i, data=b"\x00", is_extended_id=False))
        ids = [m.arbitration_id for m in (keep.recv(2.0) for _ in range(20)) if m is not None]
        assert ids == [0x180 + i for i in range(20)]
        keep.send(can.Message(arbitration_id=0x301, data=b"", is_extended_id=False))
        assert server.recv(2.0).arbitration_id == 0x301
        assert server.counters["dropped_clients"] == 3
        late = _client(server)  # still accepting
        late.shutdown()
    finally:
        keep.shutdown()


def test_slow_client_does_not_block_the_device(server: SocketcandServerBus) -> None:
    server.max_pending_bytes = 4096
    server.sndbuf_bytes = 8192
    stuck = socket.socket()
    stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # small window, never read
    stuck.connect(("127.0.0.1", server.port))
    stuck.recv(64)
    stuck.sendall(b"< open can0 >")
    stuck.recv(64)
    stuck.sendall(b"< rawmode >")
    stuck.recv(64)
    stuck.sendall(b"< echo >")  # ends the post-rawmode hold
    live = _client(server)
    live.send(can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False))  # ends its hold
    try:
        n = 20_000
        t0 = time.monotonic()
        for i in range(n):  # far more than the stuck client's window and pending buffer
            server.send(
                can.Message(arbitration_id=0x100 + (i & 0xFF), data=bytes(8), is_extended_id=False)
            )
        assert time.monotonic() - t0 < 10.0
        assert server.counters["drops"] > 0
        while live.recv(0.3) is not None:  # what the live one could take of the flood
            pass
        for i in range(10):  # and afterwards it gets every frame
            server.send(can.Message(arbitration_id=0x010 + i, data=b"\x01", is_extended_id=False))
            m = live.recv(2.0)
            assert m is not None and m.arbitration_id == 0x010 + i
        assert server.clients == 2  # the stuck one is still connected, just losing frames
    finally:
        stuck.close()
        live.shutdown()


def test_protocol_details_with_a_hand_driven_client(server: SocketcandServerBus) -> None:
    s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    try:
        assert s.recv(64) == b"< hi >"
        s.sendall(b"< open can0 >")
        assert s.recv(64) == b"< ok >"
        s.sendall(b"< echo >")
        assert s.recv(64) == b"< echo >"
        s.sendall(b"< rawmode >")
        assert s.recv(64) == b"< ok >"
        # malformed sends are dropped (dlc disagrees, dlc > 8, byte > 0xFF), the connection lives
        s.sendall(
            b"< send 123 3 1 2 >< send 123 9 0 0 0 0 0 0 0 0 0 >< send 123 1 100 >"
            b"< send 7E5 2 AB c >"
        )
        m = server.recv(2.0)
        assert (m.arbitration_id, bytes(m.data)) == (0x7E5, b"\xab\x0c")
        assert server.counters["bad_commands"] == 3
        server.send(can.Message(arbitration_id=0x18A, data=b"\x0a\xb0", is_extended_id=False))
        line = s.recv(128).decode()
        parts = line.split(" ")
        assert parts[:3] == ["<", "frame", "18A"] and parts[4:] == ["0AB0", ">"], line
        assert abs(float(parts[3]) - time.time()) < 5 and len(parts[3].split(".")[1]) == 6
    finally:
        s.close()


def test_unknown_bus_is_refused(server: SocketcandServerBus) -> None:
    s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    try:
        assert s.recv(64) == b"< hi >"
        s.sendall(b"< open can7 >")
        assert s.recv(64) == b"< error could not open bus >"
        assert s.recv(64) == b""  # closed
    finally:
        s.close()
    with pytest.raises(can.CanError):
        can.Bus(interface="socketcand", host="127.0.0.1", port=server.port, channel="vcan9")


@pytest.mark.slow
def test_clients_can_join_while_the_device_streams(server: SocketcandServerBus) -> None:
    """python-can's client compares one recv with ``< ok >`` after ``< rawmode >``: frames
    streamed meanwhile must not be glued to it (the server holds them for a new client)."""
    stop = threading.Event()

    def stream() -> None:
        while not stop.is_set():
            server.send(can.Message(arbitration_id=0x181, data=bytes(8), is_extended_id=False))
            time.sleep(0.0002)

    t = threading.Thread(target=stream, daemon=True)
    t.start()
    try:
        for _ in range(15):
            bus = _client(server)
            assert bus.recv(2.0) is not None
            bus.shutdown()
    finally:
        stop.set()
        t.join(2.0)


@pytest.mark.slow
def test_sim_firmware_serves_socketcand() -> None:
    """``sim_firmware --transport socketcand``: a python-can client opens the map's channel."""
    from bam_sim.firmware.loopback import free_loopback_ports

    port = free_loopback_ports(2)
    fw = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bam_sim.firmware.cli",
            "--port",
            str(port),
            "--transport",
            "socketcand",
            "--no-operator",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = fw.stdout.readline() if fw.stdout else ""
        assert '"ready"' in line and '"transport": "socketcand"' in line, line
        bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="bam_main")
        try:
            msg = bus.recv(5.0)  # wall-clocked: the device's periodic frames
            assert msg is not None
        finally:
            bus.shutdown()
    finally:
        fw.terminate()
        fw.wait(10)
