"""Benchmark: what MCAP chunk compression costs the session recorder at 1 kHz.

A session's messages (the batch closed loop's viscous pitch trial, controller on, written as a
bag and read back raw: the very bytes the recorder receives) are written again through the
recorder's writer (:class:`bam_session.session_bag.SessionWriter`: stream checks + rosbags'
MCAP writer) with each compression, alternating, ``--repeats`` times. Printed per compression:
process CPU time per second of session (the recorder's write path at 1 kHz, as a share of one
core), bag size and rate (MB/s, GB per hour), and that two independent readers (rosbags and the
``mcap`` library) count every message. The baseline is ``none`` in the same run.

    .venv/bin/python bench/recorder_compression.py [--seconds 60] [--repeats 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def _size(bag: Path) -> int:
    return sum(p.stat().st_size for p in bag.iterdir())


def _count_mcap(bag: Path) -> int:
    from mcap.reader import make_reader

    n = 0
    for f in bag.glob("*.mcap"):
        with f.open("rb") as fh:
            for _ in make_reader(fh).iter_messages():
                n += 1
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="session length (s)")
    ap.add_argument("--repeats", type=int, default=3, help="writes per compression")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    args = ap.parse_args()

    from rosbags.rosbag2 import Reader

    from bam_control.interaction_controller import InteractionController
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
    from bam_experiments.sim_bag import write_trace_bag
    from bam_session.session_bag import COMPRESSIONS, SessionWriter

    tmp = Path(tempfile.mkdtemp(prefix="bam-bench-"))
    try:
        cfg = load_config()
        trace = run_closed_loop(
            _trial_sim(cfg, "viscous", "pitch"),
            args.seconds,
            0,
            ve=_trial_ve(cfg, "viscous", "pitch"),
            controller=InteractionController(cfg.controller),
        )
        source = tmp / "source"
        write_trace_bag(trace, source, mode="on")
        with Reader(source) as reader:
            msgs = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
        print(f"session: {args.seconds:.0f} s, {len(msgs)} messages")
        cpu: dict[str, list[float]] = {c: [] for c in COMPRESSIONS}
        sizes: dict[str, int] = {}
        for k in range(args.repeats):
            for comp in COMPRESSIONS:
                bag = tmp / f"{comp}-{k}"
                t0 = time.process_time()
                w = SessionWriter(bag, compression=comp)
                for topic, t, raw in msgs:
                    w.write(topic, t, raw)
                w.close()
                cpu[comp].append(time.process_time() - t0)
                sizes[comp] = _size(bag)
                if k == 0:
                    with Reader(bag) as reader:
                        n_rosbags = sum(1 for _ in reader.messages())
                    n_mcap = _count_mcap(bag)
                    ok = n_rosbags == n_mcap == len(msgs)
                    print(
                        f"  {comp:5s} read back: rosbags {n_rosbags}, mcap {n_mcap} "
                        f"({'every message' if ok else 'MISSING MESSAGES'})"
                    )
                if k < args.repeats - 1:
                    shutil.rmtree(bag)
        base = statistics.median(cpu["none"])
        results = {}
        for comp in COMPRESSIONS:
            med = statistics.median(cpu[comp])
            rate = sizes[comp] / args.seconds
            print(
                f"{comp:5s} CPU {med:.2f} s for {args.seconds:.0f} s of session "
                f"({100 * med / args.seconds:.1f} % of a core; min {min(cpu[comp]):.2f}, "
                f"max {max(cpu[comp]):.2f}; {med / base:.2f}x none), "
                f"{sizes[comp] / 1e6:.1f} MB = {rate / 1e6:.3f} MB/s, "
                f"{rate * 3600 / 1e9:.2f} GB/h ({sizes['none'] / sizes[comp]:.1f}x smaller)"
            )
            results[comp] = {"cpu_s": med, "bytes": sizes[comp]}
        if args.json is not None:
            doc = {"seconds": args.seconds, "messages": len(msgs), "compressions": results}
            args.json.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
