"""ve_force (the batch kernel's VE) renders every VE kind as its class's force_xyz, bit for bit,
compiled and interpreted."""

from __future__ import annotations

import numpy as np
import pytest

from bam_control.kernel import compiled
from bam_virtual_env.base import VirtualEnvironment
from bam_virtual_env.registry import make_ve
from bam_virtual_env.ve_kernel import VeKernelUnsupported, ve_force, ve_kernel_params

VES = [
    ("viscous", {}),
    ("viscous", {"damping_ns_per_m": [30.0, 44.0, 12.0], "frame": "base"}),
    ("coulomb", {}),
    ("wall", {}),
    ("wall", {"shape": "box", "box_min_m": [-0.2, -0.5, -0.3], "box_max_m": [0.7, 0.5, 0.3]}),
    ("wall", {"shape": "cylinder", "cylinder_radius_m": 0.5, "cylinder_axis": [0.0, 0.0, 1.0]}),
    ("free", {}),
]


def _inputs(seed: int, n: int = 4000) -> np.ndarray:
    """Rows (t, θ, φ, r, θ̇, φ̇, ṙ) over the workspace, a few exactly at rest."""
    rng = np.random.default_rng(seed)
    x = np.column_stack(
        [
            rng.uniform(0.0, 30.0, n),
            rng.uniform(-1.2, 1.2, n),
            rng.uniform(-1.4, 1.4, n),
            rng.uniform(0.0, 1.0, n),
            rng.normal(0.0, 0.5, n),
            rng.normal(0.0, 0.5, n),
            rng.normal(0.0, 0.3, n),
        ]
    )
    x[::50, 4:] = 0.0
    x[::71, 3] = 0.0  # r = 0: singular J
    return x


def _ve_loop(vp, x):  # type: ignore[no-untyped-def]
    out = np.zeros((x.shape[0], 3))
    for k in range(x.shape[0]):
        f0, f1, f2 = ve_force(vp, x[k, 0], x[k, 1], x[k, 2], x[k, 3], x[k, 4], x[k, 5], x[k, 6])
        out[k, 0] = f0
        out[k, 1] = f1
        out[k, 2] = f2
    return out


def _class(ve: VirtualEnvironment, x: np.ndarray) -> np.ndarray:
    return np.array([ve.force_xyz(r[0], r[1:4], r[4:7]) for r in x.tolist()])


@pytest.mark.parametrize(("kind", "mapping"), VES)
@pytest.mark.parametrize("seed", [0, 1])
def test_compiled_ve_force_equals_force_xyz(kind: str, mapping: dict, seed: int) -> None:
    ve = make_ve(kind, mapping)
    x = _inputs(seed)
    want = _class(ve, x)
    got = compiled(_ve_loop)(ve_kernel_params(ve), x)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert np.array_equal(_ve_loop(ve_kernel_params(ve), x).view(np.int64), want.view(np.int64))
    if kind != "free":
        assert np.any(want != 0.0)


def test_no_ve_renders_zero_and_custom_ves_are_refused() -> None:
    x = _inputs(2, 10)
    assert not np.any(compiled(_ve_loop)(ve_kernel_params(None), x))

    class Custom(VirtualEnvironment):
        kind = "custom"

        def force_xyz(self, t, q, qd):  # type: ignore[no-untyped-def]
            return 1.0, 0.0, 0.0

    with pytest.raises(VeKernelUnsupported):
        ve_kernel_params(Custom())
