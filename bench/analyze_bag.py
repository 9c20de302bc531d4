"""Benchmark: ``bam analyze`` on a 60 s, 1 kHz session bag (goal: ≤ 5 s).

Generates the bag from the batch closed loop (viscous field on pitch, controller on: ~240 k
messages serialized by rclpy, written with SessionWriter), then measures in the same run:

* baseline: iterating the bag's raw messages with rosbags (no decoding),
* load: reading + vectorized decoding of the streams (bag_arrays.load_bag),
* analyze: the whole ``bam analyze BAG --out DIR`` (load, metrics, report, figures),
* reference: the message-by-message reader (session_bag.read_session).

    tools/loopback-only .venv/bin/python bench/analyze_bag.py [--seconds 60] [--keep DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="session length (s)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the bag in this new folder")
    ap.add_argument("--no-reference", action="store_true", help="skip read_session")
    args = ap.parse_args()

    from rosbags.rosbag2 import Reader

    from bam_control.interaction_controller import InteractionController
    from bam_experiments.cli import main as bam
    from bam_experiments.closed_loop import run_closed_loop
    from bam_experiments.protocols import _trial_sim, _trial_ve, load_config
    from bam_experiments.sim_bag import write_trace_bag
    from bam_session.bag_arrays import load_bag
    from bam_session.session_bag import read_session

    tmp = Path(tempfile.mkdtemp(prefix="bam-bench-"))
    bag = args.keep if args.keep is not None else tmp / "session"
    try:
        cfg = load_config()
        t0 = time.perf_counter()
        trace = run_closed_loop(
            _trial_sim(cfg, "viscous", "pitch"),
            args.seconds,
            0,
            ve=_trial_ve(cfg, "viscous", "pitch"),
            controller=InteractionController(cfg.controller),
        )
        t1 = time.perf_counter()
        summary = write_trace_bag(
            trace,
            bag,
            mode="on",
            parameters={"bam_ve_viscous": {"damping_ns_per_m": [0.0, 44.0, 0.0], "frame": "joint"}},
        )
        t2 = time.perf_counter()
        n_msgs = sum(summary.counts.values())
        size = sum(p.stat().st_size for p in bag.iterdir())
        print(
            f"bag: {args.seconds:.0f} s, {n_msgs} messages, {size / 1e6:.1f} MB "
            f"(simulated in {t1 - t0:.1f} s, written in {t2 - t1:.1f} s)"
        )

        t0 = time.perf_counter()
        n = 0
        with Reader(bag) as reader:
            for _c, _t, _raw in reader.messages():
                n += 1
        base = time.perf_counter() - t0
        print(f"baseline  iterate raw messages (rosbags): {base:6.2f} s  ({n} messages)")

        t0 = time.perf_counter()
        load_bag(bag)
        load = time.perf_counter() - t0
        print(
            f"load      read + decode the streams     : {load:6.2f} s  "
            f"({load / base:.1f}x baseline)"
        )

        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = bam(["analyze", str(bag), "--out", str(tmp / "report"), "--json"])
        full = time.perf_counter() - t0
        print(
            f"analyze   bam analyze (report, figures) : {full:6.2f} s  "
            f"({full / base:.1f}x baseline) exit {rc}  -> "
            f"{'OK' if full <= 5.0 else 'SLOWER THAN'} the 5 s goal"
        )
        if not args.no_reference:
            t0 = time.perf_counter()
            read_session(bag)
            ref = time.perf_counter() - t0
            print(
                f"reference read_session (per message)    : {ref:6.2f} s  "
                f"({ref / base:.1f}x baseline)"
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
