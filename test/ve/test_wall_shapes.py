"""Wall VE shapes (plane, box, cylinder): formulas and dissipativity (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.kinematics import forward, jacobian
from bam_virtual_env.params import WallParams
from bam_virtual_env.registry import make_ve
from bam_virtual_env.wall import Wall


def test_plane_default_unchanged() -> None:
    w = Wall()
    d, n = w.distance_and_normal([0.7, 0.0, 0.0])  # 0.1 m past the plane x = 0.6, n = −x
    assert d == pytest.approx(-0.1) and np.allclose(n, [-1.0, 0.0, 0.0])
    f = w.force(0.0, [0.0, 0.0, 0.7], [0.0, 0.0, 0.0])
    assert np.allclose(f, [-200.0, 0.0, 0.0])  # k·0.1 = 200 N = the cap


def test_box_inside_and_outside() -> None:
    w = Wall(WallParams(shape="box", box_min_m=(0.3, -0.5, -0.5), box_max_m=(0.9, 0.5, 0.5)))
    d, n = w.distance_and_normal([0.85, 0.0, 0.0])
    assert d == pytest.approx(0.05) and np.allclose(n, [-1.0, 0.0, 0.0])
    d, n = w.distance_and_normal([0.35, 0.1, 0.0])
    assert d == pytest.approx(0.05) and np.allclose(n, [1.0, 0.0, 0.0])
    d, n = w.distance_and_normal([1.0, 0.0, 0.6])  # outside a corner edge
    assert d == pytest.approx(-np.hypot(0.1, 0.1))
    assert np.allclose(n, [-1.0, 0.0, -1.0] / np.sqrt(2.0))


def test_cylinder() -> None:
    w = Wall(WallParams(shape="cylinder", cylinder_radius_m=0.8, stiffness_n_per_m=1000.0))
    d, n = w.distance_and_normal([0.9, 0.0, 0.3])
    assert d == pytest.approx(-0.1) and np.allclose(n, [-1.0, 0.0, 0.0])
    f = w.force(0.0, [0.0, 0.0, 0.9], [0.0, 0.0, 0.0])  # r = 0.9 along x, at rest: holds
    assert np.allclose(f, [-100.0, 0.0, 0.0])
    f = w.force(0.0, [0.0, 0.0, 0.9], [0.0, 0.0, -0.1])  # moving out (r decreasing): no force
    assert np.allclose(f, 0.0)
    assert w.distance_and_normal([0.0, 0.0, 2.0])[0] == pytest.approx(0.8)  # on the axis


def test_bad_shape_params() -> None:
    with pytest.raises(ValueError, match="shape"):
        make_ve("wall", {"shape": "sphere"})
    with pytest.raises(ValueError, match="box_min_m"):
        make_ve(
            "wall", {"shape": "box", "box_min_m": [1.0, 0.0, 0.0], "box_max_m": [0.5, 1.0, 1.0]}
        )
    with pytest.raises(ValueError, match="cylinder_radius_m"):
        make_ve("wall", {"shape": "cylinder", "cylinder_radius_m": 0.0})


_WALLS = [
    WallParams(),
    WallParams(point_m=(0.0, 0.0, 0.1), normal=(0.3, -0.2, -1.0)),
    WallParams(shape="box", box_min_m=(0.3, -0.4, -0.3), box_max_m=(0.8, 0.4, 0.3)),
    WallParams(
        shape="cylinder",
        cylinder_point_m=(0.1, 0.0, 0.0),
        cylinder_axis=(0.0, 0.3, 1.0),
        cylinder_radius_m=0.6,
    ),
]


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from(range(len(_WALLS))),
    st.tuples(st.floats(-1.5, 1.5), st.floats(-0.7, 0.7), st.floats(0.25, 1.25)),
    st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-1.0, 1.0)),
)
def test_dissipative_and_pushes_back_into_free_space(i: int, q: tuple, qd: tuple) -> None:
    """f_ve·ṗ ≤ 0; f_ve is zero outside the wall and points along n(p) inside it."""
    w = Wall(_WALLS[i])
    f = w.force(0.0, q, qd)
    pd = np.asarray(jacobian(np.array(q)), dtype=float) @ np.array(qd)
    assert float(f @ pd) <= 1e-9
    d, n = w.distance_and_normal(np.asarray(forward(np.array(q)), dtype=float))
    if d >= 0.0:
        assert np.all(f == 0.0)
    else:
        assert float(f @ n) >= 0.0
        assert np.linalg.norm(f) <= _WALLS[i].max_force_n + 1e-9
