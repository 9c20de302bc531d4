"""Seeded random controller inputs for the differential tests (test support)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from bam_control.kinematics import attitude

Inputs = tuple[list[float], list[float], list[float], list[float] | None]


def trajectory(
    seed: int, steps: int, dt: float, no_ve_rate: float = 0.05, zero_ve_rate: float = 0.05
) -> Iterator[Inputs]:
    """``steps`` (q, q̇, f_u, f_ve) of a smooth random stroke of every joint (reversals included),
    a VE force against the motion plus a sinusoid, a hand that pushes back by a random share of
    it plus noise (f_ve None with probability ``no_ve_rate``, exactly 0 — out of a wall's contact
    — with ``zero_ve_rate``). Continuous random values: no input
    sits on a threshold of the law by construction."""
    rng = np.random.default_rng(seed)
    centre = np.array([rng.uniform(-1, 1), rng.uniform(-0.4, 0.4), rng.uniform(0.4, 1.1)])
    amp = np.array([rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.4), rng.uniform(0.02, 0.3)])
    freq = rng.uniform(0.3, 3.0, 3)
    phase = rng.uniform(0, 2 * np.pi, 3)
    damping = rng.uniform(5.0, 80.0)
    for k in range(steps):
        t = k * dt
        w = 2 * np.pi * freq
        q = centre + amp * np.sin(w * t + phase)
        qd = amp * w * np.cos(w * t + phase) + rng.normal(0.0, 0.01, 3)
        a = attitude(q)
        grip_velocity = a @ (qd * np.array([q[2] * np.cos(q[1]), q[2], 1.0])[[2, 0, 1]])
        f_ve = -damping * grip_velocity + rng.normal(0.0, 3.0, 3) + 5.0 * np.sin(3.0 * t)
        share = rng.uniform(0.3, 1.5)
        f_u = a.T @ (-share * f_ve) + rng.normal(0.0, 2.0, 3)
        draw = rng.uniform()
        ve = None if draw < no_ve_rate else f_ve.tolist()
        if no_ve_rate <= draw < no_ve_rate + zero_ve_rate:
            ve = [0.0, 0.0, 0.0]
        yield q.tolist(), qd.tolist(), f_u.tolist(), ve
