"""DriverCore: watchdog, validation, faults, tare, velocity estimator, sim fast path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bam_driver.backends import RawSample
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams, load_driver_params
from bam_driver.passivity_guard import GuardParams
from bam_driver.velocity import VelocityEstimator
from bam_msgs_py.settings import SettingsError
from bam_sim.backend import SimBackend
from bam_sim.params import load_sim_params

MS = 1_000_000


class Stub:
    def __init__(self) -> None:
        self.applied: list[np.ndarray] = []
        self.pos = [0.0, 0.0, 0.76]
        self.force = [1.0, 2.0, 3.0]
        self.fail = False

    def apply(self, c):
        self.applied.append(np.array(c))

    def advance(self, dt):
        if self.fail:
            raise RuntimeError("bus off")

    def read(self):
        return RawSample(list(self.pos), list(self.force), [0.0, 0.0, 0.0], False, [0.0] * 4)

    def close(self):
        pass


def test_defaults_match_config():
    assert load_driver_params() == DriverParams()
    with pytest.raises(SettingsError):
        load_driver_params({"nope": 1})


def test_stale_command_safe_within_one_cycle():
    b = Stub()
    # The passivity guard would clamp a motor torque at rest (test/safety covers it); off here.
    core = DriverCore(b, DriverParams(guard=GuardParams(enabled=False)))
    cmd = [0.1, 0.2, 0.3, 0.05]
    for k in range(21):  # stamp 0; ages 0..20 ms are fresh
        f = core.cycle(k * MS, cmd, 0)
        assert not f.safe and np.allclose(f.applied_command, cmd)
    f = core.cycle(21 * MS, cmd, 0)  # 21 ms > 20 ms: safe in this very cycle
    assert f.safe and np.allclose(f.applied_command, [0, 0, 0, 0])
    assert np.allclose(b.applied[-1], [0, 0, 0, 0])
    assert core.counters["stale"] == 1 and core.counters["watchdog_trips"] == 1
    assert core.cycle(22 * MS, None, None).safe


@pytest.mark.parametrize(
    "bad", [[-0.1, 0, 0, 0], [0, 0, 0, 0.2], [math.nan, 0, 0, 0], [0, 0, 0], [0, 0, 5.0, 0], "abcd"]
)
def test_rejection_counted_and_safe(bad):
    core = DriverCore(Stub())
    f = core.cycle(0, bad, 0)
    assert f.safe and core.counters["rejected"] == 1
    assert not core.cycle(MS, [0.1, 0, 0, 0.1], MS).safe


def test_fault_latches_until_reset():
    b = Stub()
    core = DriverCore(b)
    core.cycle(0, [0.1, 0, 0, 0], 0)
    b.fail = True
    f = core.cycle(MS, [0.1, 0, 0, 0], MS)
    assert f.safe and "bus off" in f.fault and core.counters["faults"] == 1
    b.fail = False
    b.pos = [math.nan, 0, 0.76]
    assert core.cycle(2 * MS, [0.1, 0, 0, 0], 2 * MS).safe
    b.pos = [0.0, 0.0, 0.76]
    f = core.cycle(3 * MS, [0.1, 0, 0, 0], 3 * MS)
    assert f.safe and f.fault  # still latched
    assert np.allclose(b.applied[-1], 0.0)
    core.reset_faults()
    f = core.cycle(4 * MS, [0.1, 0, 0, 0], 4 * MS)
    assert not f.safe and f.fault == ""


def test_tare_success_at_rest_and_refused_while_moving():
    sim = load_sim_params()
    core = DriverCore(SimBackend(sim, 3, operator_enabled=False), DriverParams(tare_samples=100))
    for k in range(20):
        core.cycle(k * MS, [0, 0, 0, 0], k * MS)
    core.backend.hand_force_override = np.array([0.0, 0.0, 0.0])
    core.request_tare()
    for k in range(20, 130):
        f = core.cycle(k * MS, [0, 0, 0, 0], k * MS)
    assert core.tare_result.success
    assert np.all(np.abs(core.tare_result.bias_force) < 0.1)
    assert np.all(np.abs(f.force) < 0.5)
    moving = DriverCore(SimBackend(sim, 3), DriverParams(tare_samples=100))
    for k in range(400):
        moving.cycle(k * MS, [0, 0, 0, 0], k * MS)
    moving.request_tare()
    assert moving.tare_result.status == "refused"
    # starts at rest, then starts moving during the collection -> refused
    core2 = DriverCore(SimBackend(sim, 3, operator_enabled=False), DriverParams(tare_samples=400))
    core2.cycle(0, [0, 0, 0, 0], 0)
    core2.request_tare()
    core2.backend.hand_force_override = np.array([0.0, 0.0, 40.0])
    for k in range(1, 400):
        core2.cycle(k * MS, [0, 0, 0, 0], k * MS)
    assert core2.tare_result.status == "refused"


def test_velocity_estimator_list_path_is_the_array_path_and_the_window_slope():
    """The 1 kHz path (a list of three floats: scalar stores, prebuilt views) gives the bits of
    the array path, and the full-window estimate is np.dot of the slope weights with the last
    ``window`` samples in time order (to rounding: another buffer may take another kernel
    path)."""
    rng = np.random.default_rng(5)
    a, b = VelocityEstimator(15, 0.001), VelocityEstimator(15, 0.001)
    w = a._slope_weights(15)
    hist: list[list[float]] = []
    for _ in range(60):
        pos = (np.round(rng.normal(0.0, 1.0, 3) / 1e-4) * 1e-4).tolist()
        hist.append(pos)
        va, vb = a.update(pos), b.update(np.array(pos))
        assert va.tobytes() == vb.tobytes()
        if len(hist) >= 15:
            np.testing.assert_allclose(va, np.dot(w, np.array(hist[-15:])), rtol=1e-12, atol=1e-9)
    a.reset()
    assert a.update([1.0, 2.0, 3.0]).tolist() == [0.0, 0.0, 0.0]


def test_velocity_estimator_ramp_and_sine():
    dt, q = 0.001, 5e-6
    est = VelocityEstimator(15, dt, n=1)
    for k in range(200):
        v = est.update([round(0.3 * k * dt / q) * q])
    assert abs(v[0] - 0.3) < 1e-3
    est = VelocityEstimator(15, dt, n=1)
    errs = []
    for k in range(3000):
        t = k * dt
        v = est.update([round(0.3 * math.sin(2 * math.pi * t) / q) * q])
        if k > 100:  # compare with the velocity at the window centre (documented delay)
            errs.append(v[0] - 0.3 * 2 * math.pi * math.cos(2 * math.pi * (t - est.delay_s)))
    assert np.max(np.abs(errs)) < 2e-3


def test_guard_lends_the_static_assist_only_to_a_tared_push():
    """The push the guard lends the static assist to is the driver's own F/T x: the simulated
    sensor has no bias (``ft_tared``); another backend's reading counts only after a tare."""
    cmd = [0.0, 0.0, 0.0, 0.13]  # the motor's limit outward, at rest
    sim = DriverCore(SimBackend(load_sim_params(), 3, operator_enabled=False))
    sim.backend.hand_force_override = np.array([6.0, 0.0, 0.0])  # the hand pushes out along r
    first = sim.cycle(0, cmd, 0)  # the guard has not read a push yet: the gravity hold only (0)
    f = sim.cycle(MS, cmd, MS)  # lent from the push read in the cycle before
    g = GuardParams()
    assert first.applied_command[3] == 0.0
    assert f.force[0] > g.static_band_n
    assert f.applied_command[3] == pytest.approx(g.km_m * g.static_gain_max * g.fs_hat_n)
    stub = Stub()
    stub.force = [6.0, 0.0, 0.0]
    core = DriverCore(stub, DriverParams(tare_samples=10))
    for k in range(3):
        f = core.cycle(k * MS, cmd, k * MS)
    assert f.applied_command[3] == 0.0  # untared: a bias would read as a push
    from bam_driver.can.backend import CanBackend
    from bam_driver.node_settings import DriverNodeSettings

    assert CanBackend.ft_tared is False and DriverNodeSettings().can_ft_bias_free is False
    core.request_tare()
    for k in range(3, 15):
        core.cycle(k * MS, cmd, k * MS)
    assert core.tare_result.success
    stub.force = [6.0 + 6.0, 0.0, 0.0]  # after the tare the hand pushes 6 N
    for k in range(15, 18):
        f = core.cycle(k * MS, cmd, k * MS)
    assert f.applied_command[3] == pytest.approx(g.km_m * g.static_gain_max * g.fs_hat_n)
