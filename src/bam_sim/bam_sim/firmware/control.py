"""The simulated firmware's JSON-lines control channel (no ROS import): another process asks for
the device's state or injects a fault, one JSON object per line over TCP on 127.0.0.1.

``{"op": "status"}`` answers the brake setpoints, drive state, motor torque and cycle;
``{"op": "emcy"}``, ``{"op": "saturate", "args": [5]}``, ... call the injection API of
:class:`bam_sim.firmware.device.SimulatedFirmware` (:data:`INJECTIONS`). ``sim_firmware
--control-port P`` serves it (:func:`serve_control`); :func:`control_request` is the client, and
:func:`parse_events` reads the JSON event lines ``sim_firmware`` prints.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections.abc import Mapping
from typing import Any

from bam_sim.firmware.device import SimulatedFirmware

__all__ = [
    "INJECTIONS",
    "assert_loopback",
    "control",
    "control_request",
    "parse_events",
    "serve_control",
    "status",
]


INJECTIONS = (
    "drop",
    "delay",
    "duplicate",
    "corrupt_length",
    "freeze",
    "jump",
    "saturate",
    "emcy",
    "stop_heartbeat",
    "bus_off",
    "unknown_ids",
    "babble",
    "sdo_abort",
    "sdo_no_answer",
    "sdo_value",
    "ati_wrong_row",
)
"""Methods of :class:`SimulatedFirmware` the control channel may call."""


def status(fw: SimulatedFirmware) -> dict[str, Any]:
    """The firmware's observable device state (what a test asserts on)."""
    return {
        "cycle": fw.cycle,
        "brake_setpoints_a": list(fw.setpoints_a),
        "brake_tripped": fw.brake_tripped,
        "drive_state": str(fw.state),
        "nmt_state": fw.nmt_state,
        "target_torque_nm": fw.target_torque_nm,
        "motor_torque_nm": float(fw.sim.plant.motor_torque_nm),
        "last_brake_cmd_cycle": fw.last_brake_cmd_cycle,
        "last_host_hb_cycle": fw.last_host_hb_cycle,
        "modes_of_operation": fw.od.mode,
    }


def control(fw: SimulatedFirmware, request: Mapping[str, Any]) -> dict[str, Any]:
    """One control-channel request: ``{"op": "status"}`` or ``{"op": "<injection>", "args": [..],
    "kwargs": {..}}`` (an :data:`INJECTIONS` method); the answer is ``{"ok": .., ...}``."""
    op = request.get("op")
    if op == "status":
        with fw._lock:
            return {"ok": True, **status(fw)}
    if op not in INJECTIONS:
        return {"ok": False, "error": f"unknown op {op!r} (status, {', '.join(INJECTIONS)})"}
    try:
        with fw._lock:
            getattr(fw, op)(*request.get("args", []), **request.get("kwargs", {}))
            cyc = fw.cycle
    except (TypeError, ValueError, KeyError) as exc:
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    fw._event("injected", op=op, args=list(request.get("args", [])))
    return {"ok": True, "cycle": cyc}


def serve_control(fw: SimulatedFirmware, host: str, port: int) -> Any:
    """A line-oriented JSON control channel on ``host:port`` (TCP, loopback only): one request
    object per line (:func:`control`), one answer line each. Returns the started server."""
    import socketserver

    assert_loopback(host)

    class Handler(socketserver.StreamRequestHandler):
        def handle(self) -> None:
            for line in self.rfile:
                try:
                    req = json.loads(line)
                    ans = (
                        control(fw, req)
                        if isinstance(req, dict)
                        else {"ok": False, "error": "a request is a JSON object"}
                    )
                except json.JSONDecodeError as exc:
                    ans = {"ok": False, "error": f"bad JSON: {exc}"}
                self.wfile.write((json.dumps(ans) + "\n").encode())

    class Server(socketserver.ThreadingTCPServer):
        daemon_threads = True
        allow_reuse_address = True

    srv = Server((host, port), Handler)
    threading.Thread(target=srv.serve_forever, name="sim_firmware_control", daemon=True).start()
    return srv


def parse_events(text: str) -> list[dict[str, Any]]:
    """The JSON event lines ``sim_firmware`` printed (``{"event": ...}``), in order; other
    lines and broken JSON are skipped."""
    out = []
    for line in text.splitlines():
        if line.startswith("{"):
            with contextlib.suppress(json.JSONDecodeError):
                out.append(json.loads(line))
    return out


def control_request(
    port: int, request: Mapping[str, Any], host: str = "127.0.0.1", timeout_s: float = 5.0
) -> dict[str, Any]:
    """Client side of :func:`serve_control`: send one request, return the answer."""
    import socket

    assert_loopback(host)
    with socket.create_connection((host, port), timeout=timeout_s) as sock:
        sock.sendall((json.dumps(request) + "\n").encode())
        buf = b""
        while not buf.endswith(b"\n"):
            chunk = sock.recv(65536)
            if not chunk:
                break
            buf += chunk
    return json.loads(buf)


def assert_loopback(host: str) -> None:
    """Refuse (SystemExit) any address but loopback: nothing here may listen on a network."""
    if host not in ("127.0.0.1", "localhost", "::1"):
        raise SystemExit(f"refusing to bind {host!r}: loopback only (127.0.0.1)")
