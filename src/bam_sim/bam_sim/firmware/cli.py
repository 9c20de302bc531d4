"""``sim_firmware`` (``python -m bam_sim.firmware.cli``): the simulated firmware in its own
process, one server per channel bound to 127.0.0.1.

- ``--transport remote`` (default): python-can-remote over ``virtual`` buses; clients use
  ``interface=remote, channel=ws://127.0.0.1:PORT/``;
- ``--transport socketcand``: :mod:`bam_sim.firmware.socketcand_server`; clients use
  ``interface=socketcand, host=127.0.0.1, port=PORT, channel=<the map's channel>`` (about 1.5x
  the lockstep cycles/s at 37 % less firmware CPU: bench/can_lockstep.py).

Wall-clocked at the map's rate (no catch-up after a stall) or SYNC-clocked; its drive starts
unconfigured, as after power-up, so the host's SDO start-up must set it up. With
``--control-port P`` it also serves the JSON-lines control channel on 127.0.0.1:P
(:mod:`bam_sim.firmware.control`: status and the injection API from another process).
"""

from __future__ import annotations

import argparse
import errno
import json
import sys
import threading
from typing import Any

import can

from bam_driver.can.buses import default_bus_factory
from bam_driver.can.frame_map import load_can_map
from bam_sim.firmware.control import assert_loopback, serve_control
from bam_sim.firmware.device import SimulatedFirmware
from bam_sim.firmware.loopback import add_transport_argument, first_port

__all__ = ["main"]


_DISCONNECTED = (BrokenPipeError, ConnectionResetError, ConnectionAbortedError)
"""What a python-can-remote client that went away (the driver stopped) raises in the server."""


def _is_disconnect(exc: BaseException | None) -> bool:
    """``exc`` (or what it was raised from) says the client's connection is gone."""
    while exc is not None:
        if isinstance(exc, _DISCONNECTED) or (
            isinstance(exc, OSError) and exc.errno == errno.ENOTCONN
        ):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _remote_server(host: str, port: int, channel: str, emit: Any) -> Any:
    """A python-can-remote server of one channel on ``host:port`` whose client going away (the
    driver stopped first) is one ``emit``-ted event, not a traceback from its request thread."""
    from can_remote.server import RemoteServer

    class Server(RemoteServer):
        def handle_error(self, request: Any, client_address: Any) -> None:
            if _is_disconnect(sys.exc_info()[1]):
                emit({"event": "client gone", "port": port})
                return
            super().handle_error(request, client_address)

    return Server(host, port, bustype="virtual", channel=channel)


def _quiet_disconnects(emit: Any) -> None:
    """A server thread that ends on a vanished client (python-can-remote's sender thread) emits
    one event; any other thread exception keeps Python's report."""
    default = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        if _is_disconnect(args.exc_value):
            emit({"event": "client gone", "thread": getattr(args.thread, "name", "")})
            return
        default(args)

    threading.excepthook = hook


def main(argv: list[str] | None = None) -> int:
    """``sim_firmware [--can-map PATH] [--port 54701] [--seed 0] [--cycles N] [--sim-config
    PATH] [--control-port PORT]``: the simulated device in its own process; channel i of the
    map is served on 127.0.0.1:(port + i) by ``--transport remote`` (default): a python-can-remote
    server, clients use ``interface=remote, channel=ws://127.0.0.1:PORT/``; ``--transport
    socketcand``: a socketcand-protocol server (:mod:`bam_sim.firmware.socketcand_server`), clients
    use ``interface=socketcand, host=127.0.0.1, port=PORT, channel=<the map's channel name,
    e.g. bam_main>``.
    Prints one JSON line per firmware event and ``{"event": "ready", ...}`` when serving."""
    ap = argparse.ArgumentParser(prog="sim_firmware", description=main.__doc__)
    ap.add_argument("--can-map", default=None, help="frame map (default config/can_map.yaml)")
    ap.add_argument("--host", default="127.0.0.1", help="bind address (loopback only)")
    ap.add_argument(
        "--port", type=first_port, default=54701, help="first port (the F/T bus: the next one)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cycles", type=int, default=None, help="stop after this many cycles")
    ap.add_argument("--no-operator", action="store_true", help="the simulated hand rests")
    ap.add_argument(
        "--sim-config", default=None, help="sim.yaml of the plant (default config/sim.yaml)"
    )
    ap.add_argument(
        "--hold-until-host",
        action="store_true",
        help="the plant's time (operator, trajectory) starts with the host's first "
        "brake command (like a driver-side sim backend)",
    )
    ap.add_argument(
        "--sync-clocked",
        action="store_true",
        help="one firmware cycle per SYNC received (for the driver's lockstep mode; "
        "module docstring)",
    )
    ap.add_argument(
        "--control-port",
        type=int,
        default=None,
        help="serve the JSON-lines control channel (status, fault injection) on 127.0.0.1:PORT",
    )
    add_transport_argument(
        ap,
        "how each channel is served: python-can-remote (websocket) or the "
        "socketcand protocol (python-can's socketcand client)",
    )
    a = ap.parse_args(argv)
    assert_loopback(a.host)

    from bam_sim.backend import SimBackend
    from bam_sim.params import load_sim_params

    fw: SimulatedFirmware | None = None

    def emit(ev: dict[str, Any]) -> None:
        """One JSON line on stdout, stamped with the firmware's cycle (0 before it runs)."""
        print(json.dumps({"event": ev["event"], "cycle": fw.cycle if fw else 0, **ev}), flush=True)

    _quiet_disconnects(emit)
    cmap = load_can_map(a.can_map)
    servers = []
    buses: dict[str, can.BusABC] = {}
    ports: dict[str, int] = {}
    for i, (name, spec) in enumerate(cmap.channels.items()):
        kw = {"interface": "virtual", "channel": f"{spec.kwargs.get('channel', name)}"}
        ports[name] = a.port + i
        if a.transport == "socketcand":
            from bam_sim.firmware.socketcand_server import SocketcandServerBus

            buses[name] = SocketcandServerBus(kw["channel"], a.host, ports[name])
            continue
        buses[name] = default_bus_factory(name, kw)
        srv = _remote_server(a.host, a.port + i, kw["channel"], emit)
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        servers.append(srv)

    sim = SimBackend(load_sim_params(a.sim_config), a.seed, operator_enabled=not a.no_operator)
    fw = SimulatedFirmware(cmap, buses, sim=sim, on_event=emit, assume_configured=False)
    fw.hold_until_host = a.hold_until_host
    fw.sync_clocked = a.sync_clocked
    if a.control_port is not None:
        servers.append(serve_control(fw, a.host, a.control_port))
        ports["control"] = a.control_port
    emit(
        {
            "event": "ready",
            "cycle": 0,
            "ports": ports,
            "host": a.host,
            "clock": "sync" if a.sync_clocked else "wall",
            "transport": a.transport,
        }
    )
    stop = threading.Event()
    import signal

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        fw.run(stop, a.cycles)
    except KeyboardInterrupt:
        pass
    finally:
        for srv in servers:
            srv.shutdown()
            srv.server_close()
        for b in buses.values():
            b.shutdown()
    emit({"event": "stopped", "cycle": fw.cycle})
    return 0


if __name__ == "__main__":
    sys.exit(main())
