"""Push into a brake-rendered wall and pull away: both release rules release; the filtered one
chatters less on a light, noisy contact (short simulated runs)."""

from __future__ import annotations

import pytest

from bam_experiments.wall_release import WallScenario, run_wall_trial

pytestmark = pytest.mark.slow


def test_firm_push_releases_with_both_rules() -> None:
    sc = WallScenario(duration_s=4.0)
    for rule in ("paper", "filtered"):
        m, _ = run_wall_trial(rule, sc)
        assert m["releases"] >= 1 and m["stuck_episodes"] == 0, (rule, m)
        assert 0.0 < m["penetration_m"] < 0.05 and m["peak_force_n"] > 30.0
        assert m["release_time_s"] < 0.3


def test_light_contact_chatters_less_with_the_filtered_rule() -> None:
    sc = WallScenario(amplitude_rad=0.115, duration_s=4.0)
    paper, _ = run_wall_trial("paper", sc)
    filt, _ = run_wall_trial("filtered", sc)
    assert filt["switches_per_s"] < 0.5 * paper["switches_per_s"], (paper, filt)
