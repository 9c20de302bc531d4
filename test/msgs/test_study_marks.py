"""Trial marks (bam_msgs_py.study_marks): the key/value form a bag carries, and back."""

from __future__ import annotations

import pytest

from bam_msgs_py.names import TOPIC_TYPES, Topics
from bam_msgs_py.study_marks import STATUS_NAME, TrialMark


def _mark(**changes) -> TrialMark:
    base = dict(
        event="start",
        study="paper",
        session="P03",
        index=2,
        of=12,
        condition="viscous/pitch/on",
        repetition=1,
        axis="pitch",
        control="on",
        ve_kind="viscous",
        settle_s=3.0,
        duration_s=37.8,
        start_ns=41_000_000_000,
        ve_params={"damping_ns_per_m": [0.0, 44.0, 0.0], "frame": "joint"},
        controller={"kc": 0.6},
        trajectory={"axis": "pitch", "amplitude": 0.395},
    )
    return TrialMark(**{**base, **changes})


def test_round_trip_through_key_values() -> None:
    for mark in (_mark(), _mark(event="end", end_ns=78_800_000_000), _mark(ve_kind=None)):
        values = mark.to_values()
        assert all(isinstance(v, str) for v in values.values())
        assert TrialMark.from_values(values) == mark
    assert _mark().stamp_ns == 41_000_000_000
    assert _mark(event="end", end_ns=5).stamp_ns == 5


def test_malformed_marks_name_the_key() -> None:
    values = _mark().to_values()
    with pytest.raises(ValueError, match="no 'condition'"):
        TrialMark.from_values({k: v for k, v in values.items() if k != "condition"})
    with pytest.raises(ValueError, match="index 'two'"):
        TrialMark.from_values({**values, "index": "two"})
    with pytest.raises(ValueError, match="event must be one of start, end, abort"):
        _mark(event="pause")
    with pytest.raises(ValueError, match=r"index 12 outside 0\.\.11"):
        _mark(index=12)


def test_the_marks_topic_is_recorded_as_a_standard_message() -> None:
    assert TOPIC_TYPES[Topics.STUDY_TRIAL] == "diagnostic_msgs/msg/DiagnosticArray"
    assert STATUS_NAME == "bam_study: trial"
