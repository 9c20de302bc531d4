"""Bad or foreign bags: one clear line on stderr, exit code 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bam_experiments.cli import main
from bam_msgs_py.names import TOPIC_TYPES, Topics
from bam_session.session_bag import SessionWriter

# The bags are written like the recorder writes them: rclpy serializes the messages.
pytestmark = pytest.mark.ros


def _joint_states_only(path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from bam_msgs_py.convert import fill_joint_state

    w = SessionWriter(path, topics={Topics.JOINT_STATES: TOPIC_TYPES[Topics.JOINT_STATES]})
    msg = JointState()
    for k in range(200):
        w.write(
            Topics.JOINT_STATES,
            k * 1_000_000,
            serialize_message(fill_joint_state(msg, k * 1_000_000, (0, 0, 0.5), (0, 0, 0))),
        )
    w.close()
    return path


def _wrong_type(path):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message

    w = SessionWriter(
        path,
        topics={
            Topics.JOINT_STATES: "geometry_msgs/msg/WrenchStamped",
            Topics.WRENCH: TOPIC_TYPES[Topics.WRENCH],
        },
    )
    w.write(Topics.JOINT_STATES, 1, serialize_message(WrenchStamped()))
    w.close()
    return path


def _empty(path):
    SessionWriter(path).close()
    return path


def _truncated(path, viscous_bag):
    path.mkdir()
    (path / "metadata.yaml").write_text(
        (viscous_bag / "metadata.yaml").read_text().replace("viscous.mcap", "truncated.mcap")
    )
    data = (viscous_bag / "viscous.mcap").read_bytes()
    (path / "truncated.mcap").write_bytes(data[: len(data) // 3])
    return path


def _not_a_bag_folder(path):
    path.mkdir()
    (path / "notes.txt").write_text("hello\n")
    return path


def _junk_metadata(path):
    path.mkdir()
    (path / "metadata.yaml").write_text("not: a bag\n")
    return path


def _text_as_mcap(path):
    p = path.with_suffix(".mcap")
    p.write_text("this is not an mcap file\n")
    return p


def _foreign_joint_state(path):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    w = SessionWriter(path)
    msg, wr = JointState(), WrenchStamped()
    for k in range(50):
        msg.header.stamp.nanosec = wr.header.stamp.nanosec = k * 1_000_000
        msg.name = ["a", "b"]
        msg.position = [0.0, 1.0]
        msg.velocity = [0.0, 0.0]
        w.write(Topics.JOINT_STATES, k, serialize_message(msg))
        w.write(Topics.WRENCH, k, serialize_message(wr))
    w.close()
    return path


CASES = {
    "missing path": (lambda p, b: p, "no such bag"),
    "missing topic": (lambda p, b: _joint_states_only(p), "/bam/wrench is missing"),
    "wrong type": (lambda p, b: _wrong_type(p), "has type geometry_msgs/msg/WrenchStamped"),
    "empty": (lambda p, b: _empty(p), "has no messages"),
    "truncated": (_truncated, "truncated or corrupt"),
    "not a bag folder": (lambda p, b: _not_a_bag_folder(p), "no metadata.yaml"),
    "junk metadata": (lambda p, b: _junk_metadata(p), "not a readable rosbag2 bag"),
    "text file named .mcap": (lambda p, b: _text_as_mcap(p), "no metadata.yaml beside it"),
    "foreign joint names": (lambda p, b: _foreign_joint_state(p), "not a bam joint state"),
}


@pytest.mark.parametrize("command", ["analyze", "identify"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_bag_one_line_exit_2(case, command, tmp_path, viscous_bag, capsys):
    make, expected = CASES[case]
    bag = make(tmp_path / "bag", viscous_bag)
    args = [command, str(bag)] + (["--out", str(tmp_path / "out")] if command == "analyze" else [])
    assert main(args) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1, err
    assert err.startswith(f"bam {command}: error: ") and expected in err, err
    assert "Traceback" not in err + captured.out


def test_truncated_bag_in_a_fresh_process(tmp_path, viscous_bag):
    bag = _truncated(tmp_path / "bag", viscous_bag)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "bam_experiments.cli",
            "analyze",
            str(bag),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not ln.startswith("\r")]
    assert len(lines) == 1 and "truncated or corrupt" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_not_a_csv_nor_a_bag_keeps_the_csv_error(tmp_path, capsys):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    assert main(["identify", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing column" in err
