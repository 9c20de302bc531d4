"""The recorder's ROS-free core (bam_session.recorder_core): what it writes, when it stops, the
progress it says, its command line."""

from __future__ import annotations

import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rosbags.rosbag2 import Reader

from bam_msgs_py.names import STREAM_TOPICS, Topics
from bam_session.recorder_core import (
    ProgressRule,
    RecordingSink,
    end_lines,
    recorder_options,
    wait_for_end,
)
from bam_session.recording import FirstProgress
from bam_session.session_bag import SessionWriter


def test_nothing_is_written_after_the_stop_and_the_bag_keeps_what_came_before(tmp_path):
    sink = RecordingSink(SessionWriter(tmp_path / "bag"), STREAM_TOPICS)
    assert sink.write(Topics.ACTUATOR_STATE, 1_000, b"a")
    assert sink.message(Topics.ACTUATOR_STATE, 2_000, b"b", {"source_timestamp": 5})
    sink.stop()
    assert sink.closed
    assert not sink.write(Topics.ACTUATOR_STATE, 3_000, b"c")
    assert not sink.message(Topics.ACTUATOR_STATE, 4_000, b"d", {})
    assert sink.message_count() == 2
    summary = sink.close({"bam_driver": {"rate_hz": 1000.0}})
    assert summary.counts[Topics.ACTUATOR_STATE] == 2
    with Reader(tmp_path / "bag") as reader:
        assert [bytes(raw) for _c, _t, raw in reader.messages()] == [b"a", b"b"]


def test_a_message_sent_after_the_cut_is_not_this_sessions(tmp_path):
    sink = RecordingSink(SessionWriter(tmp_path / "bag"), STREAM_TOPICS)
    sink.cut.cut_ns = 100
    assert sink.message(Topics.ACTUATOR_STATE, 1, b"x", {"source_timestamp": 99})
    assert not sink.message(Topics.ACTUATOR_STATE, 2, b"y", {"source_timestamp": 101})
    assert sink.message_count() == 1
    sink.close()


def test_the_first_progress_waits_for_every_expected_stream_then_settles():
    rule = ProgressRule(FirstProgress(settle_s=1.0))
    js, wr = Topics.JOINT_STATES, Topics.WRENCH
    arrival = {js: 10.0, wr: 10.0}
    assert rule.progress({js: 5, wr: None}, arrival, 10.0, [js, wr]) is None
    assert rule.awaiting_first
    assert rule.progress({js: 5, wr: 4}, arrival, 10.0, [js, wr]) is None  # not settled yet
    assert rule.progress({js: 5, wr: 4}, arrival, 11.0, [js, wr]) == 4
    assert not rule.awaiting_first
    # no stream live any more: the last progress is said again
    assert rule.progress({js: 5, wr: 4}, arrival, 30.0) == 4


@given(
    st.lists(
        st.tuples(st.integers(0, 10**9), st.integers(0, 10**9), st.floats(0.0, 2.0)),
        min_size=1,
        max_size=30,
    )
)
def test_progress_never_goes_back(steps):
    rule = ProgressRule(FirstProgress(settle_s=0.0))
    js, wr = Topics.JOINT_STATES, Topics.WRENCH
    now, said = 0.0, []
    for a, b, dt in steps:
        now += dt
        got = rule.progress({js: a, wr: b}, {js: now, wr: now}, now)
        if got is not None:
            said.append(got)
    assert said == sorted(said)
    assert all(x <= max(max(a, b) for a, b, _ in steps) for x in said)


def test_wait_for_end_returns_at_the_duration_or_the_stop():
    stop = threading.Event()
    lines: list[str] = []
    wait_for_end(stop, lambda: 5.0, 5.0, 3600.0, lambda: 7, lines.append)
    assert lines == []
    stop.set()
    wait_for_end(stop, lambda: 0.0, None, 0.0, lambda: 7, lines.append)
    assert lines == []


def test_end_lines_say_only_what_happened():
    assert end_lines(0.2, 0) == []
    assert end_lines(1.25, 3) == [
        "recorder: caught up with 1.2 s of queued samples",
        "recorder: 3 stream messages were found by the progress timer (the executor had not "
        "been woken for them)",
    ]


def test_recorder_options_keep_the_ros_arguments_apart(tmp_path):
    opts, ros = recorder_options(
        ["--out", str(tmp_path / "b"), "--duration", "2", "--ros-args", "-r", "__ns:=/left"],
        "recorder",
    )
    assert (opts.out, opts.duration, opts.compression) == (tmp_path / "b", 2.0, "zstd")
    assert ros == ["--ros-args", "-r", "__ns:=/left"]
    with pytest.raises(SystemExit):
        recorder_options(["--out", "x", "--compression", "lz4"], "recorder")
