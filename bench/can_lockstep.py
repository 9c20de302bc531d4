"""Benchmark: host cycles per second of DriverCore + CanBackend in lockstep against the simulated
firmware, SYNC-clocked, in four set-ups measured in the same run:

- ``sim``: DriverCore + SimBackend (no frames; the baseline),
- ``virtual``: CanBackend + SimulatedFirmware in this process on python-can ``virtual`` buses,
- ``remote``: ``sim_firmware --sync-clocked`` in its own process, frames over python-can-remote
  (a websocket on 127.0.0.1), the host here;
- ``socketcand``: ``sim_firmware --sync-clocked --transport socketcand`` in its own process
  (:mod:`bam_sim.firmware.socketcand_server`), the host here over python-can's ``socketcand``
  client, once as python-can opens it (Nagle on) and once with ``tcp_tune=True``
  (TCP_NODELAY + TCP_QUICKACK on the client).

Each cycle sends 4-5 frames and waits for 4 (encoders, TPDO1, the ATI pair), so the
cross-process set-ups are bounded by the loopback round trip. Prints cycles/s, the ratio to
``sim``, the real-time factor and, for the cross-process set-ups, the CPU seconds per 1000 cycles
of the firmware process (``/proc/PID/stat`` utime + stime) and of this (host) process.

    tools/loopback-only .venv/bin/python bench/can_lockstep.py [--cycles N] [--repeat R]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

import can

from bam_driver.can.backend import CanBackend
from bam_driver.can.frame_map import load_can_map
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.passivity_guard import GuardParams
from bam_sim.backend import SimBackend
from bam_sim.firmware.device import SimulatedFirmware
from bam_sim.firmware.loopback import free_loopback_ports
from bam_sim.params import load_sim_params

CAN_MAP = Path(__file__).resolve().parents[1] / "config" / "can_map.yaml"
PARAMS = DriverParams(guard=GuardParams(enabled=False))
CMD = [0.2, 0.1, 0.1, 0.01]


def _proc_cpu_s(pid: int) -> float:
    """utime + stime of process ``pid`` in seconds (Linux ``/proc/PID/stat`` fields 14, 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _run(core: DriverCore, cycles: int, fw_pid: int | None = None) -> dict[str, float]:
    """``rate`` (cycles/s of ``core`` over ``cycles``, after 50 warm-up cycles) and, with
    ``fw_pid``, ``fw_cpu`` / ``host_cpu``: CPU seconds per 1000 cycles of that process / this."""
    for i in range(50):
        core.cycle((i + 1) * 1_000_000, CMD)
    fw0 = _proc_cpu_s(fw_pid) if fw_pid is not None else 0.0
    host0 = time.process_time()
    t0 = time.perf_counter()
    for i in range(50, 50 + cycles):
        frame = core.cycle((i + 1) * 1_000_000, CMD)
        if frame.fault:
            raise SystemExit(f"fault at cycle {i}: {frame.fault}")
    out = {"rate": cycles / (time.perf_counter() - t0)}
    if fw_pid is not None:
        out["fw_cpu"] = (_proc_cpu_s(fw_pid) - fw0) * 1000 / cycles
        out["host_cpu"] = (time.process_time() - host0) * 1000 / cycles
    return out


def bench_sim(cycles: int) -> float:
    return _run(DriverCore(SimBackend(load_sim_params(), 0), PARAMS), cycles)["rate"]


def bench_virtual(cycles: int) -> float:
    cmap = load_can_map(CAN_MAP)
    tag = uuid.uuid4().hex[:8]
    host = {n: can.Bus(interface="virtual", channel=f"{tag}-{n}") for n in cmap.channels}
    dev = {n: can.Bus(interface="virtual", channel=f"{tag}-{n}") for n in cmap.channels}
    fw = SimulatedFirmware(cmap, dev, sim=SimBackend(load_sim_params(), 0))
    fw.sync_clocked = True
    core = DriverCore(CanBackend(cmap, host, on_advance=fw.step, lockstep=True), PARAMS)
    try:
        return _run(core, cycles)["rate"]
    finally:
        core.close()
        for b in (*host.values(), *dev.values()):
            b.shutdown()


def _remote_bus(port: int, _kw: dict) -> can.BusABC:
    return can.Bus(interface="remote", channel=f"ws://127.0.0.1:{port}/")


def _socketcand_bus(port: int, kw: dict, tcp_tune: bool = False) -> can.BusABC:
    return can.Bus(
        interface="socketcand",
        host="127.0.0.1",
        port=port,
        channel=kw["channel"],
        tcp_tune=tcp_tune,
    )


def bench_process(
    cycles: int, transport: str, tcp_tune: bool = False
) -> tuple[dict[str, float], dict[str, int]]:
    """``sim_firmware --sync-clocked --transport TRANSPORT`` in its own process, the host here:
    :func:`_run`'s numbers and the backend's counters."""
    port = free_loopback_ports(2)
    fw = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bam_sim.firmware.cli",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--sync-clocked",
            "--transport",
            transport,
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = fw.stdout.readline() if fw.stdout else ""
        if '"ready"' not in line:
            raise SystemExit(f"sim_firmware did not start: {line!r}")
        ports = {"main": port, "ft": port + 1}
        if transport == "socketcand":

            def factory(n: str, kw: dict) -> can.BusABC:
                return _socketcand_bus(ports[n], kw, tcp_tune)
        else:

            def factory(n: str, kw: dict) -> can.BusABC:
                return _remote_bus(ports[n], kw)

        backend = CanBackend.from_config(
            CAN_MAP, lockstep=True, reply_timeout_s=10.0, bus_factory=factory
        )
        core = DriverCore(backend, PARAMS)
        try:
            return _run(core, cycles, fw.pid), dict(backend.counters)
        finally:
            core.close()
    finally:
        fw.terminate()
        fw.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=3000)
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="run the cross-process set-ups this many times, interleaved, and "
        "report the median of each number (the VM is noisy)",
    )
    args = ap.parse_args()
    sim = bench_sim(args.cycles)
    virt = bench_virtual(args.cycles)
    setups = {
        "remote": ("remote", False),
        "socketcand": ("socketcand", False),
        "socketcand_tcp_tune": ("socketcand", True),
    }
    runs: dict[str, list[tuple[dict[str, float], dict[str, int]]]] = {k: [] for k in setups}
    for _ in range(max(1, args.repeat)):
        for key, (transport, tune) in setups.items():
            runs[key].append(bench_process(args.cycles, transport, tcp_tune=tune))
    procs = {
        k: (
            {m: statistics.median(r[m] for r, _ in v) for m in v[0][0]},
            {c: max(n[c] for _, n in v) for c in v[0][1]},
        )
        for k, v in runs.items()
    }
    print(
        f"lockstep cycles/s over {args.cycles} cycles (1 kHz device: 1000 = real time), "
        f"cross-process: median of {max(1, args.repeat)}"
    )
    rows = [
        ("sim (no frames, baseline)", sim, None),
        ("can, virtual bus, in-process", virt, None),
        ("can, sim_firmware process, python-can-remote", *procs["remote"]),
        ("can, sim_firmware process, socketcand", *procs["socketcand"]),
        ("can, sim_firmware process, socketcand tcp_tune", *procs["socketcand_tcp_tune"]),
    ]
    for name, res, _ in rows:
        rate = res if isinstance(res, float) else res["rate"]
        cpu = (
            ""
            if isinstance(res, float)
            else f"  CPU/1000 cycles: firmware {res['fw_cpu']:.3f} s, host {res['host_cpu']:.3f} s"
        )
        print(f"  {name:<48} {rate:9.0f} /s  {rate / sim:6.3f}x sim  {rate / 1000:6.2f}x RT{cpu}")
    for key, (_, counters) in procs.items():
        print(
            f"  {key}: sync_timeouts {counters['sync_timeouts']}, rx {counters['rx_frames']}, "
            f"tx {counters['tx_frames']} frames"
        )
    print(json.dumps({"sim": sim, "virtual": virt, **{k: r for k, (r, _) in procs.items()}}))


if __name__ == "__main__":
    main()
