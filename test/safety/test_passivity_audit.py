"""bam analyze's passivity audit on synthetic sessions (no ROS): verdicts and the energy sums."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from bam_experiments.analysis import passivity_audit
from bam_experiments.bag_analysis import guard_figures, passivity_markdown

KM, M, G = 0.002125, 3.56, 9.81


def _session(phi: float = 0.0, n: int = 4001):
    t = np.arange(1, n + 1) * 1e-3
    rdot = 0.2 * np.sin(2 * np.pi * t)  # starts and ends (almost) at rest
    r = 0.5 + np.cumsum(rdot) * 1e-3
    q = np.stack([np.zeros(n), np.full(n, phi), r], axis=1)
    qd = np.stack([np.zeros(n), np.zeros(n), rdot], axis=1)
    return t, q, qd, rdot


def test_motor_pushing_along_the_motion_is_flagged() -> None:
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    tau = 10.0 * np.sign(rdot) * KM  # 10 N along the motion
    a = passivity_audit(t, q, qd, f_u, tau, KM, M, G)
    expect = float(trapezoid(10.0 * np.abs(rdot), t))
    assert a["net_J"] == pytest.approx(expect, rel=1e-9)
    assert a["motor_passive"] is False and a["passive"] is False
    assert any("motor put" in f for f in a["flags"])
    text = "\n".join(passivity_markdown({"passivity": a, "guard": None}))
    assert "FLAGGED" in text


def test_braking_motor_and_hand_pushing_through_friction_is_passive() -> None:
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = 5.0 * np.sign(rdot)  # hand pushes along e_r, with the motion: work in
    tau = -3.0 * np.sign(rdot) * KM
    a = passivity_audit(t, q, qd, f_u, tau, KM, M, G)
    assert a["hand_work_J"] == pytest.approx(float(trapezoid(5.0 * np.abs(rdot), t)), rel=1e-6)
    assert a["energy_to_user_J"] < 0 and a["net_J"] < 0
    assert a["passive"] is True and a["flags"] == []
    text = "\n".join(passivity_markdown({"passivity": a, "guard": None}))
    assert "net ≤ 0 J: PASSIVE" in text


def test_gravity_hold_is_not_counted_as_injected() -> None:
    phi = 0.5
    t, q, qd, _rdot = _session(phi)
    tau = np.full(t.size, M * G * np.sin(phi) * KM)  # exactly the gravity hold
    a = passivity_audit(t, q, qd, np.zeros((t.size, 3)), tau, KM, M, G)
    assert abs(a["net_J"]) < 1e-9
    assert a["motor"]["gravity_hold_J"] == pytest.approx(a["motor"]["net_J"])
    assert a["motor_passive"] is True


def test_guard_figures_from_diagnostics() -> None:
    vals = {"guard_clamped": "3", "tank_limited": "1", "tank_level_j": "0.4",
            "tank_max_j": "2.0", "injected_j": "0.01", "credited_j": "1.5",
            "net_motor_j": "-0.2", "guard_cycles": "100", "enabled": "True"}
    diags = [(1, {"bam_driver: guard": dict(vals, tank_level_j="0.3")}),
             (2, {"bam_driver: guard": vals, "bam_driver: state": {"cycles": "9"}})]
    g = guard_figures(diags)
    assert g is not None
    assert g["guard_clamped"] == 3 and g["tank_level_j"] == 0.4 and g["tank_min_level_j"] == 0.3
    assert g["reports"] == 2 and g["enabled"] is True
    assert guard_figures([(1, {"x: state": {}})]) is None
