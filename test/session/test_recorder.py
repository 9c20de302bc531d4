"""The recorder: a real talker process, a real recorder process, the bag read back two ways."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ros_helpers import VENV_BIN, wait_for

from bam_msgs_py.names import Topics, resolve
from bam_session.session_bag import BagError, read_session


@pytest.mark.ros
def test_record_and_read_back(launch, tmp_path):
    bag = tmp_path / "bag"
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.2"], name="recorder"
    )
    rec.wait_for_output("recording")
    talker = launch.talker("joint_states", "--rate", "200", name="talker")
    talker.wait_for_output("READY")

    def recorded() -> int:
        lines = [ln for ln in rec.output().splitlines() if ln.startswith("recorded ")]
        return int(lines[-1].split()[1]) if lines else 0

    wait_for(lambda: recorded() >= 300, what="a few hundred samples in the bag")
    talker.stop()
    published = int(talker.output().split("published")[-1].split()[0])
    rec.stop()
    out = rec.output()
    summary = json.loads(next(ln for ln in out.splitlines() if ln.startswith('{"recording"')))
    counts = summary["recording"]["counts"]
    received = counts[Topics.JOINT_STATES]
    assert 100 <= received <= published
    # The talker numbers its samples consecutively (1 ms stamps): whatever a loaded machine made
    # the best-effort subscription lose must be counted as missing, and the bag must say so.
    # It publishes every stamp, so whatever is missing was published and lost (its sequence
    # numbers say so), and only that makes the bag incomplete and the recorder exit 1.
    stream = summary["recording"]["streams"][Topics.JOINT_STATES]
    session_span = None  # filled below from the bag itself
    complete = summary["recording"]["complete"]
    assert summary["recording"]["sequence_numbers"] is True
    assert stream["lost"] == stream["missing"] and stream["duplicates"] == 0
    assert complete == (stream["lost"] == 0)
    assert rec.wait() == (0 if complete else 1)

    session = read_session(bag)
    assert len(session.joint_t) == received
    session_span = round(session.joint_t[-1] / 1e-3) + 1
    assert received + stream["missing"] == session_span
    np.testing.assert_allclose(session.q[:, 2], 0.3)
    assert np.all(np.diff(session.joint_t) > 0)
    assert "bam.recording" in session.custom_data

    # An independent reader (the mcap library with its ROS 2 decoder) sees the same messages.
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag / "bag.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        positions = [
            m.position[2]
            for _s, _c, _m, m in reader.iter_decoded_messages(topics=[resolve(Topics.JOINT_STATES)])
        ]
    assert len(positions) == received
    # The recorder's default: zstd chunk compression, which the MCAP summary names per chunk.
    with open(bag / "bag.mcap", "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert chunks and {c.compression for c in chunks} == {"zstd"}


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_session_writer_compressions_keep_every_message(tmp_path, compression):
    """Both compressions: every message back through rosbags and through the mcap library,
    byte for byte; the chunks say which compression they carry. An unknown one is refused."""
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    from bam_session.session_bag import SessionWriter

    bag = tmp_path / "bag"
    w = SessionWriter(bag, compression=compression)
    payloads = [bytes([i % 251]) * (64 + i % 7) for i in range(5000)]
    for i, data in enumerate(payloads):
        w.write(Topics.ACTUATOR_STATE, 1_000_000 * (i + 1), data)
    w.close()
    with Reader(bag) as reader:
        assert [bytes(raw) for _c, _t, raw in reader.messages()] == payloads
    with open(bag / "bag.mcap", "rb") as fh:
        got = [m.data for _s, _c, m in make_reader(fh).iter_messages()]
        fh.seek(0)
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert got == payloads
    assert {c.compression for c in chunks} == {"zstd" if compression == "zstd" else ""}
    with pytest.raises(BagError, match="compression must be one of zstd, none"):
        SessionWriter(tmp_path / "other", compression="lz4")


def test_bad_bags_fail_with_one_clear_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        read_session(tmp_path / "missing")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metadata.yaml").write_text("not: a bag\n")
    with pytest.raises(BagError, match="not a readable rosbag2 bag"):
        read_session(tmp_path / "junk")


@pytest.mark.ros  # rclpy serializes the messages
def test_stream_check_counts_gaps_duplicates_and_reordering(tmp_path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state
    from bam_session.session_bag import SessionWriter

    writer = SessionWriter(tmp_path / "bag")
    msg = JointState()
    # sample 0 sent twice as it is (the lockstep start-up hold), 5 twice with other contents
    for k, r in ((0, 0.5), (0, 0.5), (1, 0.5), (2, 0.5), (5, 0.5), (5, 0.6), (4, 0.5), (6, 0.5)):
        fill_joint_state(msg, k * 1_000_000, (0.0, 0.0, r), (0.0, 0.0, 0.0))
        writer.write(Topics.JOINT_STATES, k * 1_000_000, serialize_message(msg))
    summary = writer.close()
    check = summary.streams[Topics.JOINT_STATES]
    # 3 and 4 missing at 5; 4 came late (reordered) and fills its place: 1 missing
    assert (check.received, check.missing, check.duplicates, check.reordered) == (7, 1, 1, 1)
    assert check.resent == 1 and summary.counts[Topics.JOINT_STATES] == 7  # stored once
    # no sequence numbers and no wrench stream to compare with: nothing is known lost, so the
    # gap reads as a cycle the driver skipped and the bag as complete; said, not failed
    assert summary.complete
    text = summary.describe()
    assert "1 missing (1 skipped by the driver (never published)), 1 duplicate, 1 reordered" in text
    assert "1 exact re-sends" in text
    # a re-send alone leaves a bag complete
    writer = SessionWriter(tmp_path / "bag2")
    for k in (0, 0, 1):
        fill_joint_state(msg, k * 1_000_000, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0))
        writer.write(Topics.JOINT_STATES, k * 1_000_000, serialize_message(msg))
    assert writer.close().complete
    with pytest.raises(BagError, match="never overwritten"):
        SessionWriter(tmp_path / "bag")


@pytest.mark.ros
def test_stop_records_the_backlog_sent_before_it(launch, ros_context, tmp_path):
    """A recorder that lags (here: SIGSTOP for ~0.8 s while a reliable 500 Hz stream goes on)
    and is then stopped still records every sample sent before the stop: the reliable queues
    hold the backlog and the stop drains it (DDS source timestamps before the cut), waiting
    longer after its own stall (the writers' repair of what the transport dropped meanwhile).
    What was sent is what a test-side subscriber had received when the stop was sent, not a
    nominal rate: a loaded host slows the talker's timer down. (Stalls of 2 s lost the whole
    backlog in about 1 run of 6, with nothing delivered for more than 4 s after it: README,
    "Recording".)"""
    import signal
    import time

    from sensor_msgs.msg import JointState

    from bam_msgs_py.qos import RECORDER_QOS

    seen = ros_context.subscribe(JointState, Topics.JOINT_STATES, RECORDER_QOS, keep=1)

    def last_seen() -> int:  # the talker's sample i is stamped i ms + 1 ns
        msg = seen.latest
        return (
            -1 if msg is None else msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec // 10**6
        )

    bag = tmp_path / "bag"
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(bag), "--progress", "0.2"], name="recorder"
    )
    rec.wait_for_output("recording")
    talker = launch.talker("joint_states", "--rate", "500", "--reliable", name="talker")
    talker.wait_for_output("READY")

    def recorded() -> int:
        lines = [ln for ln in rec.output().splitlines() if ln.startswith("recorded ")]
        return int(lines[-1].split()[1]) if lines else 0

    wait_for(lambda: recorded() >= 300, what="a few hundred samples in the bag")
    wait_for(lambda: last_seen() >= 0, what="the test's own subscription matched")
    rec.signal(signal.SIGSTOP)
    sent_at_lag = last_seen()
    # the recorder lags until 400 samples (0.8 s at 500 Hz) went by, for at most 2 s
    lag_until = time.monotonic() + 2.0
    while last_seen() - sent_at_lag < 400 and time.monotonic() < lag_until:
        time.sleep(0.05)
    sent_at_stop = last_seen()  # every sample up to this one was sent before the stop below
    rec.signal(signal.SIGCONT)
    rec.signal(signal.SIGINT)  # the stop, with up to ~400 samples still queued
    assert rec.wait(60) == 0, rec.output()[-2000:]
    talker.stop()
    # the stream went on behind the stopped recorder (a reliable KEEP_LAST writer never waits
    # for a reader): at least 100 samples were queued for it
    assert sent_at_stop - sent_at_lag >= 100, (sent_at_lag, sent_at_stop)
    summary = json.loads(
        next(ln for ln in rec.output().splitlines() if ln.startswith('{"recording"'))
    )["recording"]
    stream = summary["streams"][Topics.JOINT_STATES]
    assert summary["complete"] and stream["missing"] == 0, summary
    session = read_session(bag)
    # the bag holds one unbroken run of samples from its first to one at least as late as the
    # last the test had seen when it sent the stop: the backlog of the lag is in it
    first = session.t0_ns // 10**6
    last = first + round(session.joint_t[-1] / 1e-3)
    assert last - first + 1 == stream["received"]
    assert last >= sent_at_stop, (first, last, sent_at_lag, sent_at_stop, stream)


@pytest.mark.ros
def test_progress_is_said_again_after_the_streams_stop(launch, ros_context, tmp_path):
    """The recorder's /bam/recorder/progress (what a lockstep driver paces itself on) goes on
    after the last stream message, at its last stamp: a driver that missed one progress message
    while it waited must not wait for one nobody would send (the stream counts as not live 1 s
    after its last message)."""
    import time

    from builtin_interfaces.msg import Time

    from bam_msgs_py.qos import STATE_QOS

    progress = ros_context.subscribe(Time, Topics.RECORDER_PROGRESS, STATE_QOS)
    rec = launch(
        [str(VENV_BIN / "recorder"), "--out", str(tmp_path / "bag"), "--progress", "0.2"],
        name="recorder",
    )
    rec.wait_for_output("recording")
    talker = launch.talker("joint_states", "--rate", "200", "--reliable", name="talker")
    talker.wait_for_output("READY")
    progress.wait_for_count(5)
    talker.stop()
    published = int(talker.output().split("published")[-1].split()[0])
    # the talker's stamp of its last sample (SIGINT may land between its publish and its count)
    last_ns = {(published - 1) * 1_000_000 + 1, published * 1_000_000 + 1}
    time.sleep(1.2)  # past the 1 s a stream counts as live
    progress.clear()
    time.sleep(2.0)
    said = [m.sec * 1_000_000_000 + m.nanosec for m in progress.messages]
    assert len(said) >= 10, said  # every 50 ms, about 40 in 2 s on a quiet machine
    assert len(set(said)) == 1 and said[0] in last_ns, (said[:5], last_ns)
    rec.stop()
