"""Measuring the driver's brake table on the simulated brake, as a lab measures it on the bench.

The procedure (docs/REAL_DEVICE.md gives the same steps for the real B15):

1. the brake slips at a constant speed on a dynamometer, so the torque read is its capacity;
2. *conditioning*: ``cycles`` slow ramps 0 → rated current → 0 (a lab cycles a magnetic part
   before measuring so that its magnetic state is reproducible: the major loop);
3. a *slowly rising* current ramp 0 → rated over ``sweep_s``, torque logged at ``rate_hz`` by a
   torque sensor with white noise ``noise_std_nm`` (seeded);
4. the table: at ``points`` currents evenly spaced from 0 to rated, the mean logged torque over
   a window of ±``window_a`` about that current; points whose torque does not exceed the
   previous one (the flat threshold region) are dropped, so torque is strictly ascending.

The table is therefore the rising branch of the major loop, right on average along that branch
and wrong for everything else: a falling current gives more torque than the table says (the
hysteresis), a small command after a small peak less (little remanence: the minor loops), and a
unit of ``torque_scale`` ≠ 1 or a drifted one differently again. The driver's closed loop is what
corrects that (paper section 3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from bam_driver.brake_lut import BrakeLut, BrakeLutParams
from bam_sim.brake import BrakeBank
from bam_sim.params import BrakeParams

__all__ = ["LutMeasurement", "lut_errors", "measure_lut", "sweep_torques"]


@dataclass(frozen=True)
class LutMeasurement:
    """A measured table and the sweep it came from (currents A, torques N·m)."""

    table: BrakeLutParams
    sweep_current_a: np.ndarray
    sweep_torque_nm: np.ndarray


def sweep_torques(bank: BrakeBank, currents_a: np.ndarray, dt_s: float) -> np.ndarray:
    """Drive brake 0 of ``bank`` through ``currents_a`` (one per ``dt_s``) and return its
    capacity (N·m) after each: the torque a dynamometer reads while the brake slips."""
    out = np.empty(len(currents_a))
    for k, i in enumerate(currents_a.tolist()):
        bank.set_current(i, 0.0, 0.0)
        out[k] = bank.advance(dt_s)[0]
    return out


def measure_lut(
    brake: BrakeParams,
    points: int = 21,
    sweep_s: float = 60.0,
    cycles: int = 2,
    rate_hz: float = 1000.0,
    noise_std_nm: float = 0.002,
    window_a: float | None = None,
    seed: int = 0,
) -> LutMeasurement:
    """The driver's table measured on the brake ``brake`` describes, as the unit of torque scale 1
    (by definition the unit the table is measured on: ``torque_scale`` says how the mounted units
    differ from it); the module docstring gives the procedure. Deterministic for ``seed``."""
    if points < 2:
        raise ValueError(f"points must be >= 2, got {points}")
    if not sweep_s > 0.0 or not rate_hz > 0.0:
        raise ValueError("sweep_s and rate_hz must be > 0")
    dt = 1.0 / rate_hz
    imax = brake.rated_current_A
    n = max(2, round(sweep_s * rate_hz))
    up = np.linspace(0.0, imax, n)
    bank = BrakeBank(dataclasses.replace(brake, torque_scale=(1.0, 1.0, 1.0)))
    for _ in range(cycles):
        sweep_torques(bank, np.concatenate([up, up[::-1]]), dt)
    torque = sweep_torques(bank, up, dt)
    rng = np.random.default_rng(seed)
    torque = torque + noise_std_nm * rng.standard_normal(n)
    grid = np.linspace(0.0, imax, points)
    half = window_a if window_a is not None else 0.1 * imax / (points - 1)
    table_t: list[float] = []
    table_c: list[float] = []
    for c in grid.tolist():
        sel = np.abs(up - c) <= half
        t = float(np.mean(torque[sel]))
        if not table_t or t > table_t[-1]:
            table_t.append(max(t, 0.0))
            table_c.append(c)
    return LutMeasurement(BrakeLutParams(tuple(table_t), tuple(table_c)), up, torque)


def lut_errors(brake: BrakeParams, lut: BrakeLutParams, unit: int = 1) -> dict[str, float]:
    """How the table renders on brake ``unit`` (0 yaw, 1 pitch, 2 linear) of ``brake``: the
    static torque delivered for commands 10 %..90 % of the table's range, as a fraction of the
    command, on a rising and a falling command after conditioning, and after small peaks (a
    minor loop from rest to 10 % of the range and back)."""
    table = BrakeLut(lut)
    bank = BrakeBank(brake)
    dt, settle = 1e-3, 400

    def held(torque: float) -> float:
        cur = table.current(torque)
        cap = 0.0
        for _ in range(settle):
            bank.set_current(*(cur if j == unit else 0.0 for j in range(3)))
            cap = bank.advance(dt)[unit]
        return cap

    top = table.max_torque_nm
    for _ in range(2):
        held(top)
        held(0.0)
    cmds = np.linspace(0.1, 0.9, 9) * top
    rising = [held(t) / t for t in cmds]
    falling = [held(t) / t for t in cmds[::-1]][::-1]
    bank.reset()
    small = 0.1 * top
    minor = []
    for _ in range(3):
        minor.append(held(small) / small)
        held(0.0)
    return {
        "rising_mean": float(np.mean(rising)),
        "falling_mean": float(np.mean(falling)),
        "minor_loop_10pct": float(minor[-1]),
    }
