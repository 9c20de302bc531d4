"""The session recorder's ROS-free core: what :mod:`bam_session.recorder_node` decides and writes.

* :class:`RecordingSink`: the bag's writer behind one lock (the executor's callbacks and the
  main thread's stop share it), the session's cut (:class:`~bam_session.recording.SessionCut`:
  what was sent after the stop request is not this session's) and the end of writing;
* :class:`ProgressRule`: which sample stamp the recorder's progress says (lockstep
  backpressure: :func:`~bam_session.recording.recorded_through`, the first one held back by
  :class:`~bam_session.recording.FirstProgress`); progress never goes back;
* :func:`wait_for_end`: the main thread's loop until the duration (node clock) or a stop, with
  a progress line every ``progress_s`` (wall clock); :func:`end_lines` what the recorder says
  after draining; :func:`recorder_options` its command line (the three run by
  :mod:`bam_session.record_command`).

No ROS import: the node hands in bytes, stamps and clocks.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from bam_session.recording import (
    DriverMissed,
    FirstProgress,
    ParameterLedger,
    PublisherPresence,
    SessionCut,
    recorded_through,
)
from bam_session.session_bag import COMPRESSIONS, RecordingSummary, SessionWriter

__all__ = [
    "ProgressRule",
    "RecordingSink",
    "end_lines",
    "recorder_options",
    "wait_for_end",
]


class RecordingSink:
    """Writes the session's messages into ``writer`` until the recording stops (thread-safe),
    with the recorder's bookkeeping (:mod:`bam_session.recording`): the parameters in force
    (``ledger``), when a stream had no publisher, the driver's own missed count, the progress
    (:class:`ProgressRule`)."""

    def __init__(self, writer: SessionWriter, streams: Iterable[str]) -> None:
        self.writer = writer
        self.cut = SessionCut(tuple(streams))
        self.ledger = ParameterLedger()
        self.presence = PublisherPresence()
        self.progress = ProgressRule()
        self._missed = DriverMissed()
        self._lock = threading.Lock()
        self._closed = False

    @property
    def closed(self) -> bool:
        """No more messages are written."""
        return self._closed

    def write(self, topic: str, recv_ns: int, data: bytes, sequence: int | None = None) -> bool:
        """Write one message received at ``recv_ns`` (ns) with its publication sequence number,
        if any; False (nothing written) once the recording has stopped."""
        with self._lock:
            if self._closed:
                return False
            self.writer.write(topic, recv_ns, data, sequence)
            return True

    def message(self, topic: str, recv_ns: int, data: bytes, info: Mapping[str, Any]) -> bool:
        """A subscription's message with rclpy's message info (``source_timestamp`` ns,
        ``publication_sequence_number``): written unless sent after the stop request (the
        cut) or the recording has stopped; whether it was written."""
        if not self.cut.arrived(topic, info.get("source_timestamp", 0)):
            return False
        return self.write(topic, recv_ns, data, info.get("publication_sequence_number"))

    def driver_status(self, name: str, values: Mapping[str, str]) -> None:
        """One status of a ``/diagnostics`` message: the driver's missed-deadline count
        (:class:`~bam_session.recording.DriverMissed`) goes into the summary."""
        skipped = self._missed.status(name, values)
        if skipped is not None:
            self.writer.summary.driver_skipped = skipped

    def progress_now(self, now_s: float, expected: Sequence[str] = ()) -> int | None:
        """:meth:`ProgressRule.progress` of the streams written so far (``now_s`` steady s)."""
        last = {t: c.last_stamp_ns for t, c in self.writer.summary.streams.items()}
        return self.progress.progress(last, self.cut.last_arrival, now_s, expected)

    def stop(self) -> None:
        """Write no more messages (the bag stays open for its metadata)."""
        with self._lock:
            self._closed = True

    def drain(
        self, now_ns: int, timeout_s: float = 20.0, idle_s: float = 1.0, repair_s: float = 0.0
    ) -> float:
        """End the session at ``now_ns`` (wall clock: DDS source timestamps are system time),
        keep writing what was sent before it until every stream is drained
        (:meth:`~bam_session.recording.SessionCut.drain`, at most ``timeout_s``; ``repair_s``
        after a stall), then stop; the seconds it took."""
        took = self.cut.drain(now_ns, timeout_s, idle_s, repair_s=repair_s)
        self.stop()
        return took

    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self.writer.summary.counts.values())

    def close(
        self, parameters: Mapping[str, Mapping[str, object]] | None = None
    ) -> RecordingSummary:
        """Stop writing, note when each stream had no publisher and the parameters in force
        (``bam.parameters`` in the metadata), finish the bag."""
        with self._lock:
            self._closed = True
            self.writer.summary.absent = self.presence.absent()
            if parameters:
                self.writer.set_custom_data("bam.parameters", json.dumps(parameters, default=str))
            return self.writer.close()


class ProgressRule:
    """The stamp (ns) the recorder's progress says: the newest sample written on every live
    stream (:func:`~bam_session.recording.recorded_through`), never less than the last one said.
    Until the first progress, every stream with a publisher (``expected``) must have its first
    sample written and that must have held for :class:`~bam_session.recording.FirstProgress`'s
    settle time: a lockstep driver holds its first sample until then."""

    def __init__(self, first: FirstProgress | None = None) -> None:
        self._first = first if first is not None else FirstProgress()
        self._through: int | None = None

    @property
    def awaiting_first(self) -> bool:
        """No progress said yet (the caller then names the ``expected`` streams)."""
        return self._through is None

    def progress(
        self,
        last_stamps: Mapping[str, int | None],
        last_arrival_s: Mapping[str, float],
        now_s: float,
        expected: Sequence[str] = (),
    ) -> int | None:
        """The stamp to publish now (ns; said again while no stream is live, so a lockstep
        driver that missed the last one does not wait for a progress nobody sends), or None:
        nothing to say yet. ``now_s`` and ``last_arrival_s`` are steady seconds."""
        first = self._through is None
        through = recorded_through(
            last_stamps, last_arrival_s, now_s, expected=expected if first else ()
        )
        if first and not self._first.ready(through is not None, now_s):
            return None
        if through is not None:
            self._through = through if self._through is None else max(self._through, through)
        return self._through


def wait_for_end(
    stop: threading.Event,
    elapsed_s: Callable[[], float],
    duration_s: float | None,
    progress_s: float,
    count: Callable[[], int],
    say: Callable[[str], None],
    poll_s: float = 0.05,
) -> None:
    """Return when ``stop`` is set or ``elapsed_s()`` (the node clock's seconds since the start)
    reaches ``duration_s`` (None: only the stop); every ``progress_s`` of wall time ``say`` the
    number of messages recorded (``count()``)."""
    next_report = time.monotonic() + progress_s
    while not stop.is_set():
        if time.monotonic() >= next_report:
            say(f"recorded {count()} messages")
            next_report += progress_s
        if duration_s is not None and elapsed_s() >= duration_s:
            return
        stop.wait(poll_s)


def end_lines(drained_s: float, taken_unwoken: int) -> list[str]:
    """What the recorder says after the drain: a long catch-up (over 0.5 s) and the stream
    messages its progress timer found without a callback pending."""
    lines = []
    if drained_s > 0.5:
        lines.append(f"recorder: caught up with {drained_s:.1f} s of queued samples")
    if taken_unwoken:
        lines.append(
            f"recorder: {taken_unwoken} stream messages were found by the progress timer "
            "(the executor had not been woken for them)"
        )
    return lines


def recorder_options(argv: Sequence[str], description: str) -> tuple[argparse.Namespace, list[str]]:
    """``recorder --out DIR [--duration S] [--progress S] [--compression C] [--ros-args ...]``:
    (the recorder's options, the ROS arguments from ``--ros-args`` on)."""
    argv = list(argv)
    ros_args = argv[argv.index("--ros-args") :] if "--ros-args" in argv else []
    own = argv[: len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="recorder", description=description)
    parser.add_argument("--out", type=Path, required=True, help="bag folder (must not exist)")
    parser.add_argument("--duration", type=float, default=None, help="seconds (node clock)")
    parser.add_argument(
        "--progress", type=float, default=2.0, help="seconds between progress lines (wall clock)"
    )
    parser.add_argument(
        "--compression",
        choices=COMPRESSIONS,
        default="zstd",
        help="MCAP chunk compression (default zstd: about 4x smaller, +0.4 %% of a core)",
    )
    return parser.parse_args(own), ros_args
