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


def test_the_fallback_enters_a_wall_on_the_loops_command() -> None:
    """The default controller's open-loop fallback starts at the open loop's command (w = 1);
    its entry window gives the wall's entry to the force loop, so the light contact (seed 3,
    docs/CONTROLLER.md "Open-loop fallback") goes no deeper and releases as soon as without the
    fallback; without the window the hand goes deeper and the release comes later."""
    from bam_control.params import ControllerParams

    sc = WallScenario(seed=3, amplitude_rad=0.115, duration_s=4.0)
    default = ControllerParams()
    assert default.fallback_entry_s > 0.0 and default.fallback_tau_s[1] > 0.0
    runs = {
        name: run_wall_trial("paper", sc, controller_params=default.with_changes(**changes))[0]
        for name, changes in (
            ("default", {}),
            ("no fallback", {"fallback_tau_s": (0.0, 0.0, 0.0)}),
            ("no window", {"fallback_entry_s": 0.0}),
        )
    }
    d, off, late = runs["default"], runs["no fallback"], runs["no window"]
    assert d["penetration_m"] <= off["penetration_m"] + 1e-4, runs
    assert d["release_time_s"] <= off["release_time_s"] + 1e-9, runs
    assert late["penetration_m"] > d["penetration_m"] + 5e-4, runs
    assert late["release_time_s"] > d["release_time_s"] + 0.01, runs
