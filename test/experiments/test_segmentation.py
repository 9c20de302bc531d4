"""The segmentation core on plain evidence (bam_experiments.segmentation; no ROS, no bags)."""

from __future__ import annotations

import numpy as np

from bam_experiments.segmentation import Evidence, segment_session
from bam_msgs_py.study_marks import TrialMark
from bam_session.bag_arrays import ParameterChange

MS = 1_000_000
T0 = 1_000 * 1_000 * MS


def _stamps(n: int) -> np.ndarray:
    return T0 + MS * np.arange(1, n + 1, dtype=np.int64)


def _statuses(stamps, every_ms, name, values, start=0, stop=None):
    stop = stamps.size if stop is None else stop
    return [(int(stamps[k]), {name: dict(values)}) for k in range(start, stop, every_ms)]


def test_a_swap_without_a_gap_is_cut_between_the_two_nodes():
    """The Coulomb node started before the viscous one stopped answering, the stream never
    absent for a second: the cut is at the largest absence between the last viscous status and
    the first Coulomb one."""
    s = _stamps(10_000)
    present = np.ones(s.size, dtype=bool)
    present[5200:5400] = False  # 0.2 s: not a segment of its own
    diags = _statuses(s, 1000, "bam_ve_viscous: state", {"kind": "viscous"}, 0, 5000)
    diags += _statuses(s, 1000, "bam_ve_coulomb: state", {"kind": "coulomb"}, 5500)
    segs, _how, notes = segment_session(Evidence(s, MS, sorted(diags), present))
    assert [(g.start, g.stop, g.ve_kind) for g in segs] == [
        (0, 5400, "viscous"),
        (5400, 10_000, "coulomb"),
    ]
    assert segs[1].origin_ns == int(s[5400]) - MS and notes == []


def test_two_ve_nodes_at_once_are_said_not_split():
    s = _stamps(4000)
    diags = _statuses(s, 1000, "bam_ve_viscous: state", {"kind": "viscous"})
    diags += _statuses(s, 1000, "bam_ve_wall: state", {"kind": "wall"}, 500)
    segs, _how, notes = segment_session(Evidence(s, MS, sorted(diags), np.ones(4000, bool)))
    assert len(segs) == 1 and segs[0].ve_kind is None
    assert "published at the same time" in notes[0]


def test_parameter_changes_cut_at_the_first_sample_after_them():
    s = _stamps(6000)
    diags = _statuses(s, 1000, "bam_ve_viscous: state", {"kind": "viscous"})
    events = [
        ParameterChange(T0, T0, "bam_ve_viscous", {"damping_ns_per_m": [0.0, 44.0, 0.0]}, {}),
        ParameterChange(int(s[1999]) + 10, 0, "bam_ve_viscous", {}, {"damping_ns_per_m": [1.0]}),
        ParameterChange(int(s[3999]) + 10, 0, "bam_controller", {}, {"mode": "on"}),
        ParameterChange(int(s[4499]) + 10, 0, "bam_controller", {}, {"kc": 0.5, "mode": "on"}),
    ]
    segs, _how, _n = segment_session(
        Evidence(s, MS, diags, np.ones(6000, bool), events, bag_parameters={})
    )
    assert [g.start for g in segs] == [0, 2000, 4500]  # a mode change alone cuts nothing
    assert [g.ve_params["damping_ns_per_m"] for g in segs] == [[0.0, 44.0, 0.0], [1.0], [1.0]]
    assert segs[2].controller_changes == {"kc": 0.5}


def test_an_abort_without_an_end_stamp_ends_at_its_own_stamp():
    s = _stamps(5000)
    base = dict(
        study="s", session="p", index=0, of=2, condition="viscous/pitch/on", repetition=0,
        axis="pitch", control="on", ve_kind="viscous", settle_s=1.0, duration_s=4.0,
        start_ns=int(s[100]),
    )  # fmt: skip
    marks = [
        (int(s[100]), TrialMark(event="start", **base).to_values()),
        (int(s[2999]), TrialMark(event="abort", **base).to_values()),
    ]
    segs, how, notes = segment_session(Evidence(s, MS, marks=marks))
    (seg,) = segs
    assert (seg.start, seg.stop, seg.settle_s) == (100, 3000, 1.0)
    assert seg.trial is not None and seg.trial["aborted"] and seg.trial["end"] == "abort"
    assert how == "study trials from the trial marks (1 trials)"
    assert any("in no segment" in n for n in notes)


def test_a_software_stop_of_the_driver_is_a_segment_of_its_own():
    """``ros2 lifecycle set /bam_driver deactivate`` then ``activate``: the driver's status says
    its commanding state and the first sample of it; the stop is a ``stopped`` segment whatever
    the controller's mode, cut at those samples exactly."""
    s = _stamps(9000)
    ctl = _statuses(s, 1000, "bam_controller: state", {"mode": "on", "enabled": "true"})

    def driver(state, since, start, stop=None):
        values = {"lifecycle": state, "lifecycle_since_ns": str(int(s[since]))}
        return _statuses(s, 1000, "bam_driver: state", values, start, stop)

    diags = ctl + driver("active", 0, 0, 3000) + driver("inactive", 3210, 3500, 6000)
    diags += driver("active", 6432, 6500)
    segs, _how, _notes = segment_session(Evidence(s, MS, sorted(diags, key=lambda d: d[0])))
    assert [(g.start, g.stop, g.control, g.driver) for g in segs] == [
        (0, 3210, "on", "active"),
        (3210, 6432, "stopped", "inactive"),
        (6432, 9000, "on", "active"),
    ]
    assert segs[1].starts == ["driver inactive (software stop: safe command)"]
    assert segs[2].starts == ["driver active (commands resumed)"]


def test_the_driver_start_up_is_not_a_stop():
    """The samples between configure and the first activate (the safe command, a few ms) are
    said in a note, not cut into a segment of their own."""
    s = _stamps(3000)
    ctl = _statuses(s, 1000, "bam_controller: state", {"mode": "on", "enabled": "true"})
    start = [(int(s[0]), {"bam_driver: state": {"lifecycle": "inactive"}})]
    active = {"lifecycle": "active", "lifecycle_since_ns": str(int(s[12]))}
    diags = ctl + start + _statuses(s, 1000, "bam_driver: state", active, 20)
    segs, _how, notes = segment_session(Evidence(s, MS, sorted(diags, key=lambda d: d[0])))
    assert [(g.start, g.stop, g.control) for g in segs] == [(0, 3000, "on")]
    assert notes == [
        "the first 12 samples precede the driver's activation (start-up: the safe command); "
        "counted in the first segment"
    ]


def test_a_start_up_status_stamped_after_the_first_active_sample_is_no_stop():
    """Measured under load: the configure-time status (no since stamp: its node-clock stamp)
    came 0.9 ms after the first sample, which the activate's since stamp names. Statuses are
    taken in the order published, not sorted against the samples' stamps."""
    s = _stamps(3000)
    ctl = _statuses(s, 1000, "bam_controller: state", {"mode": "on", "enabled": "true"})
    start = [(int(s[0]) + 900_000, {"bam_driver: state": {"lifecycle": "inactive"}})]
    active = {"lifecycle": "active", "lifecycle_since_ns": str(int(s[0]))}
    diags = ctl + start + _statuses(s, 1000, "bam_driver: state", active, 7)
    segs, _how, notes = segment_session(Evidence(s, MS, sorted(diags, key=lambda d: d[0])))
    assert [(g.start, g.stop, g.control, g.driver) for g in segs] == [(0, 3000, "on", "active")]
    assert notes == []


def test_the_status_at_a_transition_is_placed_by_the_next_ones_since_stamp():
    """The driver publishes its status at the transition, before the cycle that first applies the
    new state (its since stamp still unknown: 0); the next status names that sample."""
    s = _stamps(9000)
    ctl = _statuses(s, 1000, "bam_controller: state", {"mode": "on", "enabled": "true"})

    def st(k, state, since):
        values = {"lifecycle": state, "lifecycle_since_ns": str(int(s[since]) if since else 0)}
        return (int(s[k]), {"bam_driver: state": values})

    diags = [*ctl, st(0, "active", 1), st(1000, "active", 1), st(3000, "inactive", 0)]
    diags += [st(3500, "inactive", 3001), st(6000, "active", 0), st(6400, "active", 6002)]
    segs, _how, _notes = segment_session(Evidence(s, MS, sorted(diags, key=lambda d: d[0])))
    assert [(g.start, g.stop, g.control) for g in segs] == [
        (0, 3001, "on"),
        (3001, 6002, "stopped"),
        (6002, 9000, "on"),
    ]
