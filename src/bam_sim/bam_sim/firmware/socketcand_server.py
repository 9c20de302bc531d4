"""A socketcand-protocol server for one simulated CAN channel on loopback (no kernel CAN needed).

:class:`SocketcandServerBus` is a python-can :class:`can.BusABC` (the device side, what
:class:`bam_sim.firmware.device.SimulatedFirmware` sends on and receives from) that also serves
the channel on ``127.0.0.1:PORT`` to any number of TCP clients speaking the socketcand protocol
(github.com/linux-can/socketcand, ``doc/protocol.md``; the RAW mode as implemented in
``src/state_raw.c``), e.g. python-can's own client::

    can.Bus(interface="socketcand", host="127.0.0.1", port=PORT, channel="can0")

It behaves like a bus: a frame sent by one client reaches every other client in RAW mode and
the device endpoint; a frame the device sends reaches every client in RAW mode (nobody gets
their own frames back, as on a SocketCAN RAW socket without ``CAN_RAW_RECV_OWN_MSGS``).

Protocol subset (what python-can's ``SocketCanDaemonBus`` uses, plus ``echo``/``bcmmode``):

- NO_BUS: the server greets with ``< hi >``; ``< open CHANNEL >`` → ``< ok >`` (BCM mode) for the
  served channel name, else ``< error could not open bus >`` and the connection is closed;
- BCM: ``< rawmode >`` → ``< ok >``; ``< send ID DLC B0 .. >`` (sends; no subscriptions);
- RAW: ``< send can_id can_dlc [data]* >`` (id hex, 8 digits = extended, as socketcand's
  ``element_length == 8``; dlc 0..8; one hex token per byte: python-can sends them unpadded and
  lower-case, e.g. ``< send 123 2 1 ff >``); frames go out as
  ``< frame can_id seconds.useconds data >`` with the id as ``%03X`` / ``%08X``, the data as one
  upper-case hex string without spaces (``< frame 123 1700000000.123456 01FF >``; no data:
  ``< frame 123 1700000000.123456  >``) and the wall-clock time the frame entered the bus
  (socketcand's ``SO_TIMESTAMP``, CLOCK_REALTIME; python-can's client uses it as
  ``Message.timestamp``); error frames as ``< error CLASS seconds.useconds >`` (class = id &
  ``CAN_EFF_MASK``, ``%03X``; python-can turns it into an error frame with that id and one
  zero data byte); ``< bcmmode >`` → ``< ok >`` (frames stop); ``< echo >`` is echoed;
- a malformed ``send`` is dropped (counted in ``bad_commands``) like socketcand's "Syntax error
  in send command"; an unknown command gets ``< error unknown command >``. RTR frames are not
  forwarded (socketcand's RAW mode has them as TODO and python-can's client cannot parse them).

Robustness: one selector thread (``selectors``, non-blocking sockets) accepts and reads every
client; frames are written to the clients directly from the sending thread (non-blocking
``send``; the kernel's send buffer is fixed at ``sndbuf_bytes`` (no autotuning to MBs, so a
slow client's frames do not age for seconds), what it does not take waits in a bounded
per-client buffer of ``max_pending_bytes`` that the selector thread flushes; a frame that does
not fit is dropped and counted in ``drops``), so a slow or stopped client never blocks the
device. A client that
disconnects, resets or sends garbage is dropped; the others carry on. TCP_NODELAY is set on every
accepted socket and TCP_QUICKACK after each read (as socketcand's ``tcp_quickack``): python-can's
client leaves Nagle on unless ``tcp_tune=True``.

Handshake race (python-can client): ``_expect_msg`` compares one ``recv(256)`` with ``< ok >``
exactly, so a frame that follows the ``rawmode`` answer into the same read makes the client's
constructor fail. Frames for a client that just entered RAW mode are therefore held (buffered,
not lost) until it sends its first command or ``hold_s`` has passed.

Loopback only: binding anything but 127.0.0.1 / localhost / ::1 raises :class:`ValueError`.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import selectors
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import can

__all__ = ["LOOPBACK_HOSTS", "SocketcandServerBus"]

log = logging.getLogger("bam_driver.can.socketcand")

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
_NO_BUS, _BCM, _RAW = "no_bus", "bcm", "raw"
_MAX_COMMAND = 4096
"""A client whose unterminated command grows beyond this is sending garbage: dropped."""
_EFF_MASK = 0x1FFFFFFF


@dataclass(eq=False)
class _Client:
    sock: socket.socket
    addr: Any
    mode: str = _NO_BUS
    rbuf: bytearray = field(default_factory=bytearray)
    pending: bytearray = field(default_factory=bytearray)
    hold_until: float | None = None
    """RAW mode entered, first command not seen yet: frames wait in ``pending`` until then."""
    writing: bool = False
    """Registered for EVENT_WRITE (``pending`` is being flushed by the selector thread)."""
    drops: int = 0
    closed: bool = False


class SocketcandServerBus(can.BusABC):
    """Device endpoint of one CAN channel served over the socketcand protocol (module docstring).

    ``channel``: the bus name clients ``open``; ``host``/``port``: the listening address
    (loopback only; ``port=0`` picks a free one, see :attr:`port`); ``max_pending_bytes``,
    ``sndbuf_bytes``: per-client buffering (module docstring); ``hold_s``: longest hold of a
    client's frames after it entered RAW mode. :attr:`counters`: clients, dropped_clients,
    rx_frames (from clients), tx_frames (from the device), drops, bad_commands, unsupported."""

    def __init__(
        self,
        channel: str = "can0",
        host: str = "127.0.0.1",
        port: int = 29536,
        max_pending_bytes: int = 256 * 1024,
        sndbuf_bytes: int = 64 * 1024,
        hold_s: float = 0.2,
        can_filters: can.typechecking.CanFilters | None = None,
        **kwargs: Any,
    ) -> None:
        if host not in LOOPBACK_HOSTS:
            raise ValueError(f"refusing to bind {host!r}: loopback only (127.0.0.1)")
        self.channel = str(channel)
        self.max_pending_bytes = int(max_pending_bytes)
        self.sndbuf_bytes = int(sndbuf_bytes)
        self.hold_s = float(hold_s)
        self.counters = {
            "clients": 0,
            "dropped_clients": 0,
            "rx_frames": 0,
            "tx_frames": 0,
            "drops": 0,
            "bad_commands": 0,
            "unsupported": 0,
        }
        family = socket.AF_INET6 if host == "::1" else socket.AF_INET
        self._listener = socket.socket(family, socket.SOCK_STREAM)
        try:
            self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listener.bind((host, port))
            self._listener.listen(16)
            self._listener.setblocking(False)
        except OSError:
            self._listener.close()
            raise
        self.host = host
        self.port = int(self._listener.getsockname()[1])
        self.channel_info = f"socketcand server {self.channel}@{host}:{self.port}"
        self._rx: queue.SimpleQueue[can.Message] = queue.SimpleQueue()
        self._clients: list[_Client] = []
        self._lock = threading.Lock()
        self._sel = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._sel.register(self._wake_r, selectors.EVENT_READ, None)
        self._stop = False
        super().__init__(channel=self.channel, can_filters=can_filters, **kwargs)
        self._thread = threading.Thread(
            target=self._serve, name=f"socketcand_{self.channel}", daemon=True
        )
        self._thread.start()

    # ------------------------------------------------------------------ BusABC
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Put ``msg`` on the bus: to every client in RAW mode (never blocks; ``timeout`` is
        unused, a client that cannot take it has it counted in ``drops``)."""
        line = _format(msg, time.time())
        if line is None:
            self.counters["unsupported"] += 1
            return
        self.counters["tx_frames"] += 1
        self._broadcast(line, None)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            if timeout is not None and timeout <= 0:
                return self._rx.get_nowait(), False
            return self._rx.get(timeout=timeout), False
        except queue.Empty:
            return None, False

    def shutdown(self) -> None:
        """Stop serving: close every client and the listening socket."""
        if self._is_shutdown:
            return
        super().shutdown()
        self._stop = True
        with contextlib.suppress(OSError):
            self._wake_w.send(b"x")
        if self._thread is not threading.current_thread():
            self._thread.join(2.0)
        with self._lock:
            for c in list(self._clients):
                self._drop(c, "shutdown")
        for s in (self._listener, self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                s.close()
        with contextlib.suppress(Exception):
            self._sel.close()

    @property
    def clients(self) -> int:
        """Connected clients (any mode)."""
        return len(self._clients)

    # ------------------------------------------------------------------ writing
    def _broadcast(self, line: bytes, sender: _Client | None) -> None:
        with self._lock:
            for c in tuple(self._clients):
                if c is not sender and c.mode == _RAW:
                    self._write(c, line)

    def _write(self, c: _Client, data: bytes) -> None:
        """With the lock held: send now, or buffer (bounded) behind what is pending."""
        if c.closed:
            return
        if c.pending or c.hold_until is not None:
            if len(c.pending) + len(data) > self.max_pending_bytes:
                c.drops += 1
                self.counters["drops"] += 1
                return
            c.pending += data
            return
        try:
            n = c.sock.send(data)
        except BlockingIOError:
            n = 0
        except OSError as exc:
            self._drop(c, f"send: {exc}")
            return
        if n < len(data):
            c.pending += data[n:]
            self._want_write(c, True)

    def _want_write(self, c: _Client, on: bool) -> None:
        if c.writing != on and not c.closed:
            c.writing = on
            events = selectors.EVENT_READ | (selectors.EVENT_WRITE if on else 0)
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._sel.modify(c.sock, events, c)

    def _flush(self, c: _Client) -> None:
        """With the lock held: push ``pending`` to the kernel as far as it goes."""
        while c.pending and not c.closed:
            try:
                n = c.sock.send(c.pending)
            except BlockingIOError:
                break
            except OSError as exc:
                self._drop(c, f"send: {exc}")
                return
            del c.pending[:n]
        self._want_write(c, bool(c.pending))

    def _reply(self, c: _Client, text: str) -> None:
        with self._lock:
            self._write(c, text.encode("ascii"))

    def _drop(self, c: _Client, why: str) -> None:
        """With the lock held: forget and close ``c``."""
        if c.closed:
            return
        c.closed = True
        with contextlib.suppress(ValueError):
            self._clients.remove(c)
        with contextlib.suppress(KeyError, ValueError, OSError):
            self._sel.unregister(c.sock)
        with contextlib.suppress(OSError):
            c.sock.close()
        self.counters["dropped_clients"] += 1
        log.info(
            "socketcand %s: client %s dropped (%s; %d frames dropped for it)",
            self.channel,
            c.addr,
            why,
            c.drops,
        )

    # ------------------------------------------------------------------ selector thread
    def _serve(self) -> None:
        while not self._stop:
            held = [c.hold_until for c in tuple(self._clients) if c.hold_until is not None]
            timeout = max(0.0, min(held) - time.monotonic()) if held else None
            try:
                events = self._sel.select(timeout)
            except (OSError, ValueError):
                if self._stop:
                    return
                raise
            for key, mask in events:
                if self._stop:
                    return
                c = key.data
                if key.fileobj is self._listener:
                    self._accept()
                elif key.fileobj is self._wake_r:
                    with contextlib.suppress(OSError):
                        self._wake_r.recv(4096)
                elif isinstance(c, _Client) and not c.closed:
                    if mask & selectors.EVENT_WRITE:
                        with self._lock:
                            self._flush(c)
                    if mask & selectors.EVENT_READ and not c.closed:
                        self._read(c)
            if held:
                now = time.monotonic()
                with self._lock:
                    for c in list(self._clients):
                        if c.hold_until is not None and c.hold_until <= now:
                            self._release(c)

    def _accept(self) -> None:
        try:
            sock, addr = self._listener.accept()
        except (BlockingIOError, OSError):
            return
        sock.setblocking(False)
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.sndbuf_bytes)
        c = _Client(sock, addr)
        with self._lock:
            self._clients.append(c)
            self._sel.register(sock, selectors.EVENT_READ, c)
            self.counters["clients"] += 1
            self._write(c, b"< hi >")

    def _release(self, c: _Client) -> None:
        """With the lock held: end the hold of a client that entered RAW mode."""
        c.hold_until = None
        self._flush(c)

    def _read(self, c: _Client) -> None:
        try:
            data = c.sock.recv(65536)
        except BlockingIOError:
            return
        except OSError as exc:
            with self._lock:
                self._drop(c, f"recv: {exc}")
            return
        if not data:
            with self._lock:
                self._drop(c, "closed by peer")
            return
        with contextlib.suppress(OSError, AttributeError):  # Linux: answer ACKs at once
            c.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_QUICKACK, 1)
        buf = c.rbuf
        buf += data
        while not c.closed:
            end = buf.find(b">")
            if end < 0:
                if len(buf) > _MAX_COMMAND:
                    with self._lock:
                        self._drop(c, "unterminated command")
                break
            start = buf.rfind(b"<", 0, end)
            tokens = bytes(buf[start + 1 : end]).split() if start >= 0 else None
            del buf[: end + 1]
            if not tokens:
                self.counters["bad_commands"] += 1
                continue
            self._command(c, tokens)

    def _command(self, c: _Client, tok: list[bytes]) -> None:
        cmd = tok[0]
        arg = tok[1].decode("ascii", "replace") if len(tok) == 2 else None
        if c.hold_until is not None:  # its constructor has returned: it has read "< ok >"
            with self._lock:
                self._release(c)
        if c.mode == _NO_BUS:
            if cmd == b"open" and arg == self.channel:
                c.mode = _BCM
                self._reply(c, "< ok >")
            elif cmd == b"open":
                self._reply(c, "< error could not open bus >")
                with self._lock:
                    self._flush(c)
                    self._drop(c, f"open of unknown bus {tok[1:]!r}")
            else:
                self._reply(c, "< error unknown command >")
            return
        if cmd == b"send":
            self._client_frame(c, tok)
        elif cmd == b"echo":
            self._reply(c, "< echo >")
        elif cmd == b"rawmode":
            with self._lock:
                self._write(c, b"< ok >")
                if c.mode != _RAW:
                    c.mode = _RAW
                    c.hold_until = time.monotonic() + self.hold_s
        elif cmd == b"bcmmode":
            c.mode = _BCM
            self._reply(c, "< ok >")
        else:
            self._reply(c, "< error unknown command >")

    def _client_frame(self, c: _Client, tok: list[bytes]) -> None:
        """``< send can_id can_dlc [data]* >`` from a client: onto the bus."""
        try:
            ext = len(tok[1]) == 8
            can_id = int(tok[1], 16)
            dlc = int(tok[2])
            data = bytes([int(t, 16) for t in tok[3:]])
            if dlc > 8 or len(data) != dlc or can_id > (_EFF_MASK if ext else 0x7FF):
                raise ValueError("bad frame")
        except (IndexError, ValueError):
            self.counters["bad_commands"] += 1
            log.debug("socketcand %s: syntax error in send command %r", self.channel, tok)
            return
        ts = time.time()
        msg = can.Message(
            timestamp=ts,
            arbitration_id=can_id,
            is_extended_id=ext,
            dlc=dlc,
            data=data,
            is_rx=True,
            channel=self.channel,
        )
        self.counters["rx_frames"] += 1
        self._rx.put(msg)
        if len(self._clients) > 1:
            line = _format(msg, ts)
            if line is not None:
                self._broadcast(line, c)


def _format(msg: can.Message, ts: float) -> bytes | None:
    """A frame as socketcand's RAW mode sends it (``state_raw.c``), or None if unsupported."""
    if msg.is_error_frame:
        return f"< error {msg.arbitration_id & _EFF_MASK:03X} {ts:.6f} >".encode("ascii")
    if msg.is_remote_frame or msg.is_fd:
        return None
    cid = (
        f"{msg.arbitration_id & _EFF_MASK:08X}"
        if msg.is_extended_id
        else f"{msg.arbitration_id & 0x7FF:03X}"
    )
    return f"< frame {cid} {ts:.6f} {bytes(msg.data[:8]).hex().upper()} >".encode("ascii")
