"""bam analyze's passivity audit on synthetic sessions (no ROS): verdicts and the energy sums.

The sessions are built so that their energy balance is known exactly: the carriage moves along a
prescribed path, and the hand force and motor torque are what that path needs against a stated
friction. Ground truth from the simulated plant's ledger is in
test/experiments/test_bag_analysis.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.friction import compensator, friction_model
from bam_driver.passivity_guard import GuardParams
from bam_experiments.analysis import FrictionBound, ft_noise_n, passivity_audit
from bam_experiments.session_report import passivity_lines, passivity_markdown
from bam_session.node_statuses import guard_figures

GP = GuardParams()  # the driver's friction estimates (Table I) and the carriage's constants
KM, M, G = GP.km_m, GP.mass_kg, GP.gravity_mps2
BOUND = FrictionBound.from_guard(GP)
KC = GP.kc_max  # 0.704, the bound (6) rounded down
NOISE = ft_noise_n(0.1, 0.0625)


def _session(phi: float = 0.0, n: int = 4001, amp: float = 0.2):
    """A back-and-forth stroke on r, at rest at both ends (ṙ = amp sin(2π t), t in (0, 4] s)."""
    t = np.arange(1, n + 1) * 1e-3
    rdot = amp * np.sin(2 * np.pi * t)
    r = 0.5 + np.cumsum(rdot) * 1e-3
    q = np.stack([np.zeros(n), np.full(n, phi), r], axis=1)
    qd = np.stack([np.zeros(n), np.zeros(n), rdot], axis=1)
    return t, q, qd, rdot


def _audit(t, q, qd, f_u, tau, guard=None, noise=NOISE):
    return passivity_audit(t, q, qd, f_u, tau, KM, M, G, BOUND, noise, guard)


def _model_friction(rdot):
    """The friction the hand (plus motor) must overcome: model (1) at the Table I estimates."""
    return friction_model(rdot, GP.fc_hat_n, GP.b_hat_nspm, GP.alpha_spm)


def _lines(a) -> str:
    return "\n".join(passivity_lines({"passivity": a}))


def test_compensator_at_the_passivity_bound_is_passive() -> None:
    """Issue #11 item 5: the motor doing the compensator (2) at the bound (6) (+ the gravity
    hold) does positive net work, and that is passive: it stays below the friction it cancels.
    The old audit flagged any net motor work above 0.05 J."""
    phi = 0.3
    t, q, qd, rdot = _session(phi)
    f_comp = compensator(rdot, GP.fc_hat_n, GP.b_hat_nspm, GP.alpha_spm, KC)
    tau = (f_comp + M * G * math.sin(phi)) * KM
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = _model_friction(rdot) - f_comp  # the hand overcomes the rest of the friction
    a = _audit(t, q, qd, f_u, tau)
    m = a["motor"]
    assert m["nonconservative_net_J"] > 1.0  # the motor did work...
    assert m["nonconservative_net_J"] <= m["friction_dissipated_low_J"]  # ...below the friction
    assert m["passive"] and a["port"]["passive"]
    assert a["passive"] is True and a["verdict"] == "PASSIVE" and a["flags"] == []
    assert a["port"]["energy_to_user_J"] < 0  # the user put energy in
    text = _lines(a)
    assert "Passivity at the user's port: PASSIVE (" in text
    assert m["judged_net_J"] == m["nonconservative_net_J"]
    assert (
        f"Motor: within the friction it cancels: net work {m['judged_net_J']:.3f} J beyond the "
        f"gravity hold against {m['friction_dissipated_low_J']:.3f} J of friction dissipated"
        in text
    )


@pytest.mark.parametrize("case", ["kc_1", "push_25N"])
def test_motor_beyond_the_certain_friction_is_flagged_even_when_the_port_balances(case) -> None:
    """The motor cancelling all of the model's friction (Kc = 1, beyond (6)), or pushing 25 N
    along the motion (more than the friction the model has at ≤ 0.2 m/s): the hand does no work,
    the port balance is even (its verdict PASSIVE: it belongs to the port), and the motor line
    says EXCEEDED; the session as a whole is not passive."""
    t, q, qd, rdot = _session()
    force = _model_friction(rdot) if case == "kc_1" else 25.0 * np.sign(rdot)
    a = _audit(t, q, qd, np.zeros((t.size, 3)), force * KM)
    m = a["motor"]
    dr = np.diff(q[:, 2])
    assert m["nonconservative_net_J"] == pytest.approx(float(np.sum(force[:-1] * dr)), rel=1e-12)
    lower = float(np.sum(friction_model(rdot[:-1], GP.f_low_n, GP.b_hat_nspm, GP.alpha_spm) * dr))
    assert m["friction_dissipated_low_J"] == pytest.approx(lower, rel=1e-12)
    assert a["port"]["passive"] is True and a["verdict"] == "PASSIVE" and a["flags"] == []
    assert m["passive"] is False and a["session_passive"] is False
    assert "exceeded the" in m["flag"] and "friction dissipated" in m["flag"]
    text = _lines(a)
    assert "Passivity at the user's port: PASSIVE (" in text
    assert "Motor: EXCEEDED: net work " in text


def test_user_absorbing_the_motor_energy_is_flagged_at_the_port() -> None:
    """The motor pushes along the motion and the hand holds back: energy flows to the user."""
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = -5.0 * np.sign(rdot)  # the hand brakes the carriage: it receives energy
    a = _audit(t, q, qd, f_u, (_model_friction(rdot) + 5.0 * np.sign(rdot)) * KM)
    port = a["port"]
    path = float(np.sum(np.abs(np.diff(q[:, 2]))))
    assert port["energy_to_user_J"] == pytest.approx(5.0 * path, rel=1e-3)
    assert port["passive"] is False and a["verdict"] == "FLAGGED"
    assert any(f.startswith("the user got") for f in a["flags"])
    assert "Passivity at the user's port: FLAGGED: the user got" in _lines(a)


def test_carriage_lowered_by_gravity_into_the_hand_is_passive() -> None:
    """φ = 0.5 rad, the carriage goes down 0.5 m with the motor off; the hand holds it back
    (gravity less friction): the user receives energy, all of it from the fall of the potential
    energy. The old audit subtracted ΔE with the wrong sign and flagged twice the drop."""
    phi, n = 0.5, 4001
    t = np.arange(1, n + 1) * 1e-3
    rdot = -0.125 * (1.0 - np.cos(2 * np.pi * t / 4.0))  # at rest at both ends, Δr = −0.5 m
    r = 1.0 + np.cumsum(rdot) * 1e-3
    q = np.stack([np.zeros(n), np.full(n, phi), r], axis=1)
    qd = np.stack([np.zeros(n), np.zeros(n), rdot], axis=1)
    f_u = np.zeros((n, 3))
    f_u[:, 0] = M * G * math.sin(phi) - 3.0  # 3 N of friction holds the rest
    a = _audit(t, q, qd, f_u, np.zeros(n))
    port = a["port"]
    drop = M * G * math.sin(phi) * (r[0] - r[-1])
    assert port["potential_change_J"] == pytest.approx(-drop, rel=1e-9)
    assert port["energy_to_user_J"] == pytest.approx(drop - 3.0 * (r[0] - r[-1]), rel=1e-9)
    assert port["energy_to_user_J"] > 5.0
    assert port["excess_J"] == pytest.approx(-3.0 * (r[0] - r[-1]), abs=1e-6)
    assert a["verdict"] == "PASSIVE"
    # the motor holding gravity through the same descent does no non-conservative work
    hold = _audit(t, q, qd, np.zeros((n, 3)), np.full(n, M * G * math.sin(phi) * KM))
    assert abs(hold["motor"]["nonconservative_net_J"]) < 1e-9
    assert hold["motor"]["gravity_hold_J"] == pytest.approx(hold["motor"]["net_J"])
    assert hold["motor"]["passive"] is True


@pytest.mark.parametrize("share", [0.0, 0.5])
def test_gravity_work_with_the_motor_off_or_short_of_the_hold_is_not_the_motors(share) -> None:
    """Issue #19: the carriage slides back and forth at φ = 0.4 rad while the brake (not the
    motor) shares its hold. The motor off, or holding half the weight, does no work beyond the
    hold it provides, whichever way the carriage goes; the old ``τ/Km − m g sin φ`` charged the
    motor with gravity's work on every descent."""
    phi = 0.4
    t, q, qd, _ = _session(phi)
    tau = np.full(t.size, share * M * G * math.sin(phi) * KM)
    a = _audit(t, q, qd, np.zeros((t.size, 3)), tau)
    m = a["motor"]
    assert m["nonconservative_net_J"] == 0.0 and m["nonconservative_injected_J"] == 0.0
    assert m["gravity_hold_J"] == pytest.approx(m["net_J"], abs=1e-12)
    assert m["passive"] is True


def test_a_motor_force_outside_the_hold_band_is_the_motors_own() -> None:
    """φ = 0.4 rad, the motor pushes 2 N along the motion: outward (ṙ > 0) that lies inside the
    band [0, m g sin φ] of the hold and counts as holding; inward it is beyond the band, and all
    of its work there is the motor's."""
    t, q, qd, rdot = _session(0.4)
    m = _audit(t, q, qd, np.zeros((t.size, 3)), 2.0 * np.sign(rdot) * KM)["motor"]
    dr, inward = np.diff(q[:, 2]), rdot[:-1] < 0
    assert m["nonconservative_net_J"] == pytest.approx(float(np.sum(-2.0 * dr[inward])), rel=1e-9)
    assert m["gravity_hold_J"] == pytest.approx(float(np.sum(2.0 * dr[~inward])), rel=1e-9)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([2001, 20001, 100001]))
def test_port_tolerance_covers_ft_noise_and_quantization(seed: int, n: int) -> None:
    """A session whose exact balance is even (the hand lowers the carriage against gravity, no
    friction) read through an F/T with 0.1 N noise and 1/16 N steps: never flagged, whatever its
    length; 0.5 J delivered to the user beyond that is."""
    rng = np.random.default_rng(seed)
    phi = 0.5
    t = np.arange(1, n + 1) * 1e-3
    dur = t[-1]
    rdot = -0.1 * (1.0 - np.cos(2 * np.pi * t / dur))
    r = 1.0 + np.cumsum(rdot) * 1e-3
    q = np.stack([np.zeros(n), np.full(n, phi), r], axis=1)
    qd = np.stack([np.zeros(n), np.zeros(n), rdot], axis=1)
    f_true = np.zeros((n, 3))
    f_true[:, 0] = M * G * math.sin(phi)

    def read(f):
        return np.round((f + 0.1 * rng.standard_normal(f.shape)) / 0.0625) * 0.0625

    a = _audit(t, q, qd, read(f_true), np.zeros(n))
    assert a["port"]["passive"], a["port"]
    extra = 0.5 / float(r[0] - r[-1])  # N: the hand takes 0.5 J more over the descent
    f_more = f_true.copy()
    f_more[:, 0] += extra
    b = _audit(t, q, qd, read(f_more), np.zeros(n))
    assert b["port"]["excess_J"] == pytest.approx(0.5, abs=b["port"]["tolerance_J"])
    assert not b["port"]["passive"] and b["verdict"] == "FLAGGED"


def test_port_tolerance_grows_with_session_length() -> None:
    """The F/T noise term grows as √(Σ|Δp|²), the integration term with the force's variation:
    ten strokes instead of one give √10 times the noise term."""
    f_one = np.zeros((4001, 3))
    one = _audit(*_session()[:3], f_one, None)
    t, q, qd, _ = _session(n=40001)
    ten = _audit(t, q, qd, np.zeros((t.size, 3)), None)
    r1 = one["port"]["tolerance_terms"]["ft_noise_J"]
    r10 = ten["port"]["tolerance_terms"]["ft_noise_J"]
    assert r10 == pytest.approx(math.sqrt(10) * r1, rel=0.01)
    assert one["port"]["tolerance_terms"]["floor_J"] == ten["port"]["tolerance_terms"]["floor_J"]
    assert ten["motor"] is None and any("no motor command" in n for n in ten["notes"])


def test_velocity_lag_is_aligned_in_the_kinetic_energy() -> None:
    """A session that ends moving, with the velocity estimate late by 7 samples: ΔE uses the
    estimates that describe the interval's ends, so the balance of a frictionless push is even."""
    n, lag = 3001, 7
    t = np.arange(1, n + 1) * 1e-3
    force = 10.0  # N along +r from the hand, from rest: r̈ = F/m
    r = 0.5 + 0.5 * force / M * t**2
    v_true = force / M * t
    v_late = np.concatenate([np.zeros(lag), v_true[:-lag]])
    q = np.stack([np.zeros(n), np.zeros(n), r], axis=1)
    qd = np.stack([np.zeros(n), np.zeros(n), v_late], axis=1)
    f_u = np.zeros((n, 3))
    f_u[:, 0] = force
    aligned = passivity_audit(
        t, q, qd, f_u, None, KM, M, G, BOUND, NOISE, None, velocity_lag_samples=lag
    )
    assert abs(aligned["port"]["excess_J"]) < 0.01
    unaligned = passivity_audit(t, q, qd, f_u, None, KM, M, G, BOUND, NOISE, None)
    assert unaligned["port"]["excess_J"] < -0.1  # the late estimate misses kinetic energy


def test_guard_tank_figures_on_their_own_line() -> None:
    """Issue #19: the driver's tank (applied command) has its own line, not a say in the port's
    verdict: its lowest level, what its clamps cost, and a finding when its net motor work
    exceeds the credited dissipation plus the initial level, or the guard was off."""
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = _model_friction(rdot)
    base = {
        "net_motor_j": 15.0,
        "credited_j": 169.0,
        "tank_max_j": 2.0,
        "tank_initial_j": 0.5,
        "tank_level_j": 1.2,
        "tank_min_j": 0.31,
        "guard_clamped": 4,
        "tank_limited": 3,
        "withheld_j": 0.012,
    }
    ok = _audit(t, q, qd, f_u, np.zeros(t.size), guard=base)
    assert ok["verdict"] == "PASSIVE" and ok["tank"]["ok"] is True
    text = _lines(ok)
    assert (
        "Driver tank (applied command, whole driver run): lowest 0.310 J, end 1.200 J of "
        "2.000 J; 4 commands clamped, 3 of them by the tank, 0.012 J of compensation withheld; "
        "net 15.000 J beyond the hold against 169.000 J credited." in text
    )
    bad = _audit(t, q, qd, f_u, np.zeros(t.size), guard={**base, "net_motor_j": 171.5})
    assert bad["verdict"] == "PASSIVE" and bad["flags"] == []  # the port's verdict is the port's
    assert bad["tank"]["ok"] is False and "exceeded" in bad["tank"]["findings"][0]
    assert "Driver tank (applied command, whole driver run): FINDING: " in _lines(bad)
    off = _audit(t, q, qd, f_u, np.zeros(t.size), guard={**base, "enabled": False})
    assert off["tank"]["ok"] is False and "DISABLED" in off["tank"]["findings"][0]
    none = _audit(t, q, qd, f_u, np.zeros(t.size))
    assert none["verdict"] == "PASSIVE" and none["tank"] is None
    assert any("no driver guard" in n for n in none["notes"])


def test_report_section() -> None:
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = _model_friction(rdot)
    a = _audit(t, q, qd, f_u, np.zeros(t.size))
    text = "\n".join(passivity_markdown({"passivity": a, "guard": None}))
    assert "**Passivity at the user's port: PASSIVE (" in text
    assert "Motor: within the friction it cancels: net work 0.000 J beyond the gravity hold" in text
    assert "friction dissipated, lower bound (4)-(6)" in text


def test_guard_figures_from_diagnostics() -> None:
    vals = {
        "guard_clamped": "3",
        "tank_limited": "1",
        "tank_level_j": "0.4",
        "tank_max_j": "2.0",
        "injected_j": "0.01",
        "credited_j": "1.5",
        "net_motor_j": "-0.2",
        "withheld_j": "0.001",
        "guard_cycles": "100",
        "enabled": "True",
    }
    diags = [
        (1, {"bam_driver: guard": dict(vals, tank_level_j="0.3")}),
        (2, {"bam_driver: guard": vals, "bam_driver: state": {"cycles": "9"}}),
    ]
    g = guard_figures(diags)
    assert g is not None
    assert g["guard_clamped"] == 3 and g["tank_level_j"] == 0.4 and g["tank_min_level_j"] == 0.3
    assert g["reports"] == 2 and g["enabled"] is True
    assert g["withheld_j"] == 0.001
    # a guard disabled in any report is reported disabled
    later = [*diags, (3, {"bam_driver: guard": dict(vals, enabled="False")}), (4, diags[1][1])]
    assert guard_figures(later)["enabled"] is False
    assert guard_figures([(1, {"x: state": {}})]) is None
    # a guard that tracks its own minimum over every cycle: that one, not the statuses' lowest
    diags[1][1]["bam_driver: guard"] = dict(vals, tank_min_j="0.125")
    own = guard_figures(diags)
    assert own["tank_min_j"] == 0.125 and own["tank_min_level_j"] == 0.125  # type: ignore[index]


def test_missing_samples_are_noted_and_widen_the_tolerance() -> None:
    """A recording that lost samples: the sums bridge the gaps, a note says so, and the
    integration term of the port tolerance grows (the force across a gap is less known)."""
    t, q, qd, rdot = _session()
    f_u = np.zeros((t.size, 3))
    f_u[:, 0] = _model_friction(rdot)
    full = _audit(t, q, qd, f_u, np.zeros(t.size))
    keep = np.ones(t.size, dtype=bool)
    keep[1000:1400] = False  # 0.4 s lost
    holed = _audit(t[keep], q[keep], qd[keep], f_u[keep], np.zeros(int(keep.sum())))
    assert not any("gap(s)" in n for n in full["notes"])
    assert any(
        n.startswith("1 gap(s) in the samples (about 400 periods missing)") for n in holed["notes"]
    )
    terms = "integration_J"
    assert holed["port"]["tolerance_terms"][terms] > full["port"]["tolerance_terms"][terms]
    assert holed["verdict"] == "PASSIVE"


def test_weakened_protections_from_the_sessions_diagnostics() -> None:
    """Issue #19: the bag's ``<node>: protections`` statuses say which protection was weakened,
    by whom and for how many of its reports; the audit's lines carry them."""
    from bam_session.node_statuses import protection_events

    ok = {"weakened": "0"}
    kc = {"weakened": "1", "weakened_0": "passivity bound (6) on kc weakened (...): ..."}
    guard = {"weakened": "1", "weakened_0": "passivity guard weakened (guard.enabled = false)"}
    diags = [
        (1, {"bam_controller: protections": ok, "bam_driver: protections": guard}),
        (2, {"bam_controller: protections": kc, "bam_driver: protections": guard}),
        (3, {"bam_controller: protections": kc}),
        (4, {"bam_controller: protections": ok, "bam_driver: state": {}}),
    ]
    events = protection_events(diags)
    assert [(e["node"], e["reports"], e["of"]) for e in events] == [
        ("bam_driver", 2, 2),
        ("bam_controller", 2, 4),
    ]
    assert events[1]["first_ns"] == 2 and events[1]["last_ns"] == 3
    assert protection_events([(1, {"bam_controller: protections": ok})]) == []
    assert protection_events([(1, {"bam_driver: state": {}})]) is None
    t, q, qd, _ = _session()
    a = _audit(t, q, qd, np.zeros((t.size, 3)), None)
    text = "\n".join(passivity_lines({"passivity": a, "protections": events}))
    assert "Protections WEAKENED during the session" in text
    assert "bam_driver: passivity guard weakened (guard.enabled = false) (in 2 of its 2" in text
    clean = "\n".join(passivity_lines({"passivity": a, "protections": []}))
    assert "Protections: all in force" in clean
