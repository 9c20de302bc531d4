"""Handshake and CoreRequests: ~/tare and ~/reset served by the loop between two cycles,
answered to the service thread; deterministic (the fake sleep runs the loop's side)."""

from __future__ import annotations

import numpy as np

from bam_driver.backends import RawSample
from bam_driver.driver_core import DriverCore
from bam_driver.driver_params import DriverParams
from bam_driver.handshake import CoreRequests, Handshake
from bam_driver.passivity_guard import GuardParams

MS = 1_000_000


class Device:
    def __init__(self) -> None:
        self.force = [1.0, 2.0, 3.0]
        self.fail = 0  # cycles left that raise
        self.resets = 0

    def apply(self, c):
        pass

    def advance(self, dt):
        if self.fail:
            self.fail -= 1
            raise RuntimeError("bus off")

    def read(self):
        return RawSample([0.0, 0.0, 0.76], list(self.force), [0.0] * 3, False, [0.0] * 4)

    def close(self):
        pass

    def reset_faults(self):
        self.resets += 1


class Loop:
    """The driver's loop as a fake sleep: every poll of the service side runs one cycle."""

    def __init__(self, requests: CoreRequests) -> None:
        self.requests = requests
        self.k = 0
        self.t = 0.0

    def sleep(self, s: float) -> None:
        self.t += s
        self.requests.between_cycles()
        self.requests.core.cycle_lists(self.k * MS, None, None)
        self.k += 1

    def clock(self) -> float:
        return self.t


def requests(tare_samples: int = 20) -> tuple[CoreRequests, Device, Loop]:
    dev = Device()
    core = DriverCore(
        dev, DriverParams(tare_samples=tare_samples, guard=GuardParams(enabled=False))
    )
    r = CoreRequests(core)
    return r, dev, Loop(r)


def test_handshake_generations():
    h = Handshake()
    assert h.take() == 0 and h.outcome(1) is None
    g1 = h.request()
    g2 = h.request()  # both before the loop took one: served together
    assert h.take() == g2 and h.take() == 0 and h.taken == g2
    h.finish(g2, "done")
    assert h.outcome(g1) == h.outcome(g2) == "done"
    assert h.outcome(h.request()) is None


def test_handshake_wait_gives_up_and_times_out():
    h = Handshake()
    t = [0.0]

    def sleep(s: float) -> None:
        t[0] += s

    g = h.request()
    assert h.wait(g, 1.0, lambda o: True, lambda: False, clock=lambda: t[0], sleep=sleep) is None
    assert t[0] >= 1.0
    assert h.wait(g, 1.0, lambda o: True, lambda: True, clock=lambda: t[0], sleep=sleep) is None
    h.finish(g, "x")
    assert h.wait(g, 1.0, lambda o: True, lambda: False, clock=lambda: t[0], sleep=sleep) == "x"


def test_tare_answers_after_the_averaging_with_the_bias():
    r, _, loop = requests(tare_samples=20)
    ok, msg = r.answer_tare(lambda: False, clock=loop.clock, sleep=loop.sleep)
    assert ok and msg == "tare done: force bias [1.000, 2.000, 3.000] N"
    assert loop.k >= 20
    np.testing.assert_allclose(r.core.bias[0], [1.0, 2.0, 3.0])


def test_tare_refused_while_faulted():
    r, dev, loop = requests()
    dev.fail = 1
    loop.sleep(0.0)  # a cycle that latches the fault
    ok, msg = r.answer_tare(lambda: False, clock=loop.clock, sleep=loop.sleep)
    assert not ok and msg.startswith("tare refused: fault latched: RuntimeError: bus off")


def test_tare_without_a_running_loop_times_out():
    r, _, _ = requests()
    t = [0.0]

    def idle(s: float) -> None:
        t[0] += s

    ok, msg = r.answer_tare(lambda: False, clock=lambda: t[0], sleep=idle)
    assert (ok, msg) == (False, "tare did not complete (driver loop not running?)")
    assert t[0] >= r.tare_timeout_s


def test_reset_reports_the_fault_one_cycle_after_clearing_it():
    r, dev, loop = requests()
    dev.fail = 1
    loop.sleep(0.0)
    assert r.core.fault
    ok, msg = r.answer_reset(lambda: False, clock=loop.clock, sleep=loop.sleep)
    assert (ok, msg) == (True, "faults cleared") and dev.resets == 1 and not r.core.fault


def test_reset_says_when_the_fault_latches_again():
    r, dev, loop = requests()
    dev.fail = 10**6  # a persisting condition
    loop.sleep(0.0)
    ok, msg = r.answer_reset(lambda: False, clock=loop.clock, sleep=loop.sleep)
    assert not ok and msg == "reset done, but the fault latched again: RuntimeError: bus off"


def test_a_reset_and_a_tare_between_the_same_cycles():
    r, dev, _ = requests()
    g_reset = r.reset.request()
    g_tare = r.tare.request()
    r.between_cycles()  # reset first, then the tare starts
    assert dev.resets == 1 and r.core.tare_result.status == "collecting"
    assert r.reset.outcome(g_reset) is None  # reported after the next cycle
    r.core.cycle_lists(0, None, None)
    r.between_cycles()
    assert r.reset.outcome(g_reset) == "" and r.tare.outcome(g_tare).status == "collecting"
