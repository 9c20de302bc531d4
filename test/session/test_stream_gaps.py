"""Stream gaps and their causes (bam_session.stream_gaps): counting robust to wake-up delays and
clock drift, publishers told apart by their sequence numbers, each gap's cause."""

from __future__ import annotations

import numpy as np
import pytest

from bam_msgs_py.names import Topics
from bam_session.session_bag import RecordingSummary, StreamCheck
from bam_session.stream_gaps import (
    Gap,
    GapCounter,
    SequenceLanes,
    StreamGaps,
    classify,
    find_gaps,
    lost_from_twin,
)

MS = 1_000_000


def _realtime_stamps(n: int, seed: int, skip_rate: float = 0.01, drift_ppm: float = 0.0):
    """Stamps as the real-time driver makes them: its clock's now at each wake-up, a delay
    after the deadline (mostly tens of µs, sometimes most of a period), deadlines skipped where
    a cycle overran. Returns (stamps, deadline indices kept)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    keep = rng.random(n) >= skip_rate
    keep[0] = keep[-1] = True
    delay = rng.exponential(0.03, n)
    late = rng.random(n) < 0.02
    delay[late] = rng.uniform(0.5, 0.95, int(np.count_nonzero(late)))
    delay = np.minimum(delay, 0.97)
    t = (k + delay) * (1.0 + drift_ppm * 1e-6)
    stamps = (1_700_000_000 * 10**9 + np.round(t * MS)).astype(np.int64)
    return stamps[keep], k[keep]


def test_a_grid_gives_exact_gaps():
    stamps = [0, 1, 2, 5, 6, 7, 20]
    gaps = find_gaps(np.array(stamps) * MS, MS)
    assert [(g.after_ns // MS, g.before_ns // MS, g.missing) for g in gaps] == [
        (2, 5, 2),
        (7, 20, 12),
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wake_up_delays_are_not_gaps(seed):
    """Late wake-ups (up to 0.95 periods) make 1.6-period intervals without a missing sample:
    only the skipped deadlines are counted (a gap next to a late sample may be placed one sample
    off: a late sample after a skipped deadline and an on-time one before it read alike), and
    the incremental counter finds the same gaps as the vectorized one."""
    stamps, kept = _realtime_stamps(60_000, seed)
    truth = int(kept[-1] - kept[0] + 1 - kept.size)
    naive = int(np.sum(np.clip(np.round(np.diff(stamps) / MS) - 1, 0, None)))
    gaps = find_gaps(stamps, MS)
    assert sum(g.missing for g in gaps) == truth
    assert naive > truth  # what rounding each interval alone counted
    live = GapCounter(MS)
    for s in stamps.tolist():
        live.add(s)
    assert live.missing == truth
    assert [(g.after_ns, g.before_ns, g.missing) for g in live.gaps()] == [
        (g.after_ns, g.before_ns, g.missing) for g in gaps
    ]


def test_a_drifting_clock_makes_no_gaps():
    """The stamping clock 200 ppm fast against the loop's (system time slewed): 300 s of samples,
    none missing, none counted."""
    stamps, _ = _realtime_stamps(300_000, 3, skip_rate=0.0, drift_ppm=200.0)
    assert find_gaps(stamps, MS) == []


def test_a_reordered_sample_fills_its_gap():
    c = GapCounter(MS)
    for k in (0, 1, 2, 5):
        c.add(k * MS)
    assert c.missing == 2
    assert c.fill(3 * MS) and c.missing == 1 and not c.fill(9 * MS)


def test_sequence_lanes_tell_writers_and_losses_apart():
    lanes = SequenceLanes()
    for seq, stamp in ((100, 1), (101, 2), (105, 6), (106, 7)):
        lanes.add(seq, stamp)
    assert (lanes.lost, lanes.lost_at, lanes.writers) == (3, [(6, 3)], 1)
    # a second publisher starts (its numbers from 1) and both go on interleaved: no loss
    for seq, stamp in ((1, 8), (107, 9), (2, 10), (108, 11), (3, 12)):
        lanes.add(seq, stamp)
    assert (lanes.lost, lanes.writers, lanes.starts) == (3, 2, [8])


def _gap(a: int, b: int) -> Gap:
    return Gap(a * MS, b * MS, b - a - 1)


def test_each_gap_gets_its_cause():
    """The driver skipped cycle 5 (no stream has it); the wrench sample of cycle 9 was lost
    (the joint state has it); the VE was swapped between 20 and 40 (a new writer at 40); the
    controller did not answer 30."""
    streams = {
        Topics.JOINT_STATES: StreamGaps([_gap(4, 6)]),
        Topics.WRENCH: StreamGaps([_gap(4, 6), _gap(8, 10)]),
        Topics.VE_WRENCH: StreamGaps([_gap(4, 6), _gap(20, 40)], starts=[40 * MS]),
        Topics.COMMAND: StreamGaps([_gap(4, 6), _gap(29, 31)]),
    }
    js_stamps = np.array([k for k in range(50) if k != 5], dtype=np.int64) * MS
    streams[Topics.WRENCH].lost_at = lost_from_twin(streams[Topics.WRENCH].gaps, js_stamps)
    classify(streams)
    t = {k: v.totals() for k, v in streams.items()}
    assert t[Topics.JOINT_STATES] == {
        "missing": 1,
        "lost": 0,
        "driver_skipped": 1,
        "planned": 0,
        "not_answered": 0,
    }
    assert t[Topics.WRENCH]["lost"] == 1 and t[Topics.WRENCH]["driver_skipped"] == 1
    assert t[Topics.VE_WRENCH]["planned"] == 19 and t[Topics.VE_WRENCH]["driver_skipped"] == 1
    assert t[Topics.COMMAND]["not_answered"] == 1 and t[Topics.COMMAND]["driver_skipped"] == 1
    # with no VE publisher seen (the recorder's graph view) instead of a new writer: planned too
    ve = StreamGaps([_gap(20, 40)], absent=[(25 * MS, 35 * MS)])
    classify({Topics.VE_WRENCH: ve})
    assert ve.gaps[0].causes == {"planned": 19}


def test_only_lost_samples_make_a_recording_incomplete():
    """Skipped cycles and a planned VE gap: complete (said, not failed); a publisher's sequence
    jump: INCOMPLETE, naming the stream."""
    summary = RecordingSummary("bag", streams={t: StreamCheck() for t in (Topics.JOINT_STATES,)})
    summary.streams[Topics.VE_WRENCH] = StreamCheck()
    js, ve = summary.streams[Topics.JOINT_STATES], summary.streams[Topics.VE_WRENCH]
    for seq, k in enumerate([0, 1, 2, 4, 5, 6, 7], start=1):  # cycle 3 skipped
        js.add(k * MS, MS, seq=seq)
    for seq, k in enumerate([0, 1, 2], start=1):
        ve.add(k * MS, MS, seq=seq)
    for seq, k in enumerate([6, 7], start=1):  # a new VE node
        ve.add(k * MS, MS, seq=seq)
    assert summary.complete
    text = summary.describe()
    assert "complete (nothing published is missing)" in text
    assert "1 skipped by the driver (never published)" in text
    assert "2 planned (no publisher)" in text
    js.add(9 * MS, MS, seq=9)  # message 8 (cycle 8) published, never arrived
    assert not summary.complete and summary.lost == 1
    assert "INCOMPLETE (1 published samples are not in the bag)" in summary.describe()
    assert "    lost at 0.009 s (1) (after the first sample)" in summary.describe()
    doc = summary.as_dict()
    assert doc["streams"][Topics.JOINT_STATES]["lost_at"] == [[9 * MS, 1]]  # type: ignore[index]


def test_a_second_publisher_at_the_same_time_is_kept_out_of_the_count():
    """A foreign commander stamping far in the future, beside the controller: its messages are
    counted apart (``others``), the controller's stream has no gap and nothing is lost. One
    publisher after the other (a VE swap) is one stream: its gap is counted, and planned."""
    summary = RecordingSummary("bag", streams={Topics.COMMAND: StreamCheck()})
    cmd = summary.streams[Topics.COMMAND]
    foreign = 0
    for k in range(2000):
        cmd.add(k * MS, MS, seq=k + 1, recv_ns=k * MS + 100)
        if k % 50 == 0:
            foreign += 1
            cmd.add((10_000 + k) * MS, MS, seq=foreign, recv_ns=k * MS + 200)
    assert (cmd.missing, cmd.others, cmd.reordered, cmd.writers.writers) == (0, 40, 0, 2)
    assert summary.complete and "40 from a second one at the same time" in summary.describe()
    summary = RecordingSummary("bag", streams={Topics.VE_WRENCH: StreamCheck()})
    ve = summary.streams[Topics.VE_WRENCH]
    for k in range(100):
        ve.add(k * MS, MS, seq=k + 1, recv_ns=k * MS)
    for k in range(1600, 1700):  # the next VE node, 1.5 s later
        ve.add(k * MS, MS, seq=k - 1599, recv_ns=k * MS)
    assert (ve.missing, ve.others) == (1500, 0)
    assert summary.totals()[Topics.VE_WRENCH]["planned"] == 1500
