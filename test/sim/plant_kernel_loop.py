"""The driver loop test_plant_kernel compiles: ``n`` periods of :func:`bam_sim.plant_kernel.
sim_period` on recorded commands, every output, record and energy row kept."""

from __future__ import annotations

from typing import Any

from bam_sim.plant_kernel import sim_energy, sim_period, sim_record

OUT_COLUMNS = 14
"""Encoders (3), F/T force (3) and torque (3), saturated (1.0/0.0), currents (4)."""


def replay(P: Any, S: Any, cmds: Any, dt: float, out: Any, rec: Any, en: Any) -> Any:
    """``sim_period`` for each row of ``cmds`` (n, 4); rows of ``out`` (n, 14), ``rec`` (n, 9:
    :func:`sim_record`) and ``en`` (n, 10: :func:`sim_energy`); returns the last state."""
    for k in range(cmds.shape[0]):
        S, e0, e1, e2, a0, a1, a2, m0, m1, m2, sat, c0, c1, c2, c3 = sim_period(
            P, S, cmds[k, 0], cmds[k, 1], cmds[k, 2], cmds[k, 3], dt
        )
        out[k, 0], out[k, 1], out[k, 2] = e0, e1, e2
        out[k, 3], out[k, 4], out[k, 5] = a0, a1, a2
        out[k, 6], out[k, 7], out[k, 8] = m0, m1, m2
        out[k, 9] = 1.0 if sat else 0.0
        out[k, 10], out[k, 11], out[k, 12], out[k, 13] = c0, c1, c2, c3
        r = sim_record(P, S)
        for j in range(9):
            rec[k, j] = r[j]
        e = sim_energy(P, S)
        for j in range(10):
            en[k, j] = e[j]
    return S
