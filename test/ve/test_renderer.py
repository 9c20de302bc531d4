"""The VE node's ROS-free body: bam_virtual_env.renderer.VeRenderer (stamps, VE time, counts)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from recording_log import RecordingLog
from ros_helpers import REPO

from bam_msgs_py.config import CONFIG_ENV
from bam_msgs_py.health import OK, WARN
from bam_msgs_py.names import FUTURE_STAMP_TOLERANCE_NS
from bam_virtual_env.registry import make_ve, ve_defaults
from bam_virtual_env.renderer import VeRenderer

MS = 1_000_000


# --------------------------------------------------------------------------- VeRenderer
def renderer(kind: str = "viscous") -> tuple[VeRenderer, RecordingLog]:
    log = RecordingLog()
    return VeRenderer(kind, make_ve(kind, {"damping_ns_per_m": [0.0, 0.0, 44.0]}), log), log


def test_renderer_gives_the_ve_force_at_the_ve_time():
    r, _ = renderer()
    ve = make_ve("viscous", {"damping_ns_per_m": [0.0, 0.0, 44.0]})
    q, qd = [0.0, 0.0, 0.7], [0.0, 0.0, 0.1]
    f = r.render(5 * MS, q, qd, 5 * MS)
    np.testing.assert_array_equal(f, ve.force(0.0, q, qd))  # VE time 0 at the first sample
    assert r.counts["samples"] == 1 and r.health().level == OK


def test_renderer_time_origin_is_the_first_accepted_sample():
    class Clockwork:
        def force(self, t, q, qd):
            return [t, 0.0, 0.0]

    r = VeRenderer("free", Clockwork(), RecordingLog())
    assert r.render(FUTURE_STAMP_TOLERANCE_NS + 2 * MS, [0.0] * 3, [0.0] * 3, MS) is None
    assert r.render(10 * MS, [0.0] * 3, [0.0] * 3, 10 * MS) == [0.0, 0.0, 0.0]
    assert r.render(35 * MS, [0.0] * 3, [0.0] * 3, 35 * MS)[0] == pytest.approx(0.025)


def test_renderer_time_origin_given_as_a_device_time():
    """A study sets the VE's time origin to its trial's start: VE time runs from there (negative
    before it), whatever sample came first; None goes back to the first sample."""

    class Clockwork:
        def force(self, t, q, qd):
            return [t, 0.0, 0.0]

    r = VeRenderer("free", Clockwork(), RecordingLog())
    r.render(10 * MS, [0.0] * 3, [0.0] * 3, 10 * MS)
    r.set_time_origin(50 * MS)
    assert r.render(40 * MS, [0.0] * 3, [0.0] * 3, 40 * MS)[0] == pytest.approx(-0.010)
    assert r.render(75 * MS, [0.0] * 3, [0.0] * 3, 75 * MS)[0] == pytest.approx(0.025)
    r.set_time_origin(None)
    assert r.render(80 * MS, [0.0] * 3, [0.0] * 3, 80 * MS)[0] == pytest.approx(0.070)


def test_renderer_rejects_future_and_replayed_samples():
    r, log = renderer()
    assert r.render(10 * MS + FUTURE_STAMP_TOLERANCE_NS + 1, [0.0] * 3, [0.0] * 3, 10 * MS) is None
    assert "in the future" in log.warnings[-1]
    r.render(10 * MS, [0.0] * 3, [0.0] * 3, 10 * MS)
    assert r.render(9 * MS, [0.0] * 3, [0.0] * 3, 10 * MS) is None
    assert "older than the newest" in log.warnings[-1]
    h = r.health()
    assert r.counts["rejected_stamp"] == 2 and r.counts["rejected"] == 2
    assert (h.level, h.message) == (WARN, "2 rejected samples")


def test_renderer_counts_ve_errors_malformed_samples_and_swaps():
    class Broken:
        def force(self, t, q, qd):
            raise ValueError("q must be finite")

    r, _ = renderer()
    r.malformed("joint state: need 3 names")
    assert r.counts["samples"] == 1 and r.last_error == "joint state: need 3 names"
    r.set_ve(Broken())
    assert r.render(MS, [math.nan] * 3, [0.0] * 3, MS) is None
    assert r.last_error == "VE viscous: q must be finite" and r.counts["param_changes"] == 1
    r.published(0)
    assert r.counts["published"] == 1


def test_ve_defaults_come_from_the_config_and_unknown_kinds_are_refused(tmp_path, monkeypatch):
    # the shipped config equals the dataclass defaults: a config folder whose ve.yaml differs
    # shows which one ve_defaults read
    shipped = (REPO / "config" / "ve.yaml").read_text(encoding="utf-8")
    changed = shipped.replace("damping_ns_per_m: [44.0, 44.0, 44.0]", "damping_ns_per_m: [1, 2, 3]")
    assert changed != shipped
    for f in (REPO / "config").glob("*.yaml"):
        (tmp_path / f.name).write_text(f.read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "ve.yaml").write_text(changed, encoding="utf-8")
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path))
    assert tuple(ve_defaults("viscous").damping_ns_per_m) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="unknown virtual environment kind"):
        ve_defaults("jelly")
