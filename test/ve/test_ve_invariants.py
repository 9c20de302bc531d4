"""Invariants of every VE: dissipativity f_ve·ṗ ≤ 0 (hypothesis), finiteness, determinism."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bam_control.kinematics import jacobian
from bam_virtual_env.base import VirtualEnvironment
from bam_virtual_env.params import CoulombParams, ViscousParams, WallParams
from bam_virtual_env.registry import make_ve

angle = st.floats(-math.pi, math.pi, allow_nan=False)
pitch = st.one_of(
    st.floats(-math.pi / 2, math.pi / 2, allow_nan=False),
    st.sampled_from([-math.pi / 2, math.pi / 2, 0.0]),
)
radius = st.one_of(st.floats(0.0, 1.5, allow_nan=False), st.just(0.0), st.just(1e-4))
rate = st.one_of(st.floats(-5.0, 5.0, allow_nan=False), st.just(0.0))
time = st.floats(0.0, 1e4, allow_nan=False)
small = st.floats(0.0, 200.0, allow_nan=False)

qs = st.tuples(angle, pitch, radius)
qds = st.tuples(rate, rate, rate)


def _power(ve: VirtualEnvironment, t: float, q: tuple, qd: tuple) -> tuple[float, float]:
    f = ve.force(t, q, qd)
    assert f.shape == (3,)
    assert np.all(np.isfinite(f))
    pd = jacobian(q) @ np.asarray(qd)
    return float(f @ pd), float(np.linalg.norm(f) * np.linalg.norm(pd))


@st.composite
def viscous_envs(draw: st.DrawFn) -> VirtualEnvironment:
    b = draw(st.tuples(small, small, small))
    frame = draw(st.sampled_from(["joint", "base"]))
    return make_ve("viscous", {"damping_ns_per_m": list(b), "frame": frame})


@st.composite
def coulomb_envs(draw: st.DrawFn) -> VirtualEnvironment:
    off = draw(st.tuples(small, small, small))
    amp = tuple(draw(st.floats(-1.0, 1.0)) * c for c in off)
    freq = draw(st.tuples(*[st.floats(0.0, 5.0)] * 3))
    scale = draw(st.tuples(*[st.floats(1e-4, 1.0)] * 3))
    return make_ve(
        "coulomb",
        {
            "offset": list(off),
            "amplitude": list(amp),
            "frequency_hz": list(freq),
            "sign_velocity_scale": list(scale),
        },
    )


@st.composite
def wall_envs(draw: st.DrawFn) -> VirtualEnvironment:
    point = draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3))
    normal = draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda n: math.hypot(*n) > 0.1))
    k = draw(st.floats(0.0, 1e5))
    return make_ve(
        "wall",
        {
            "point_m": list(point),
            "normal": list(normal),
            "stiffness_n_per_m": k,
            "max_force_n": 200.0,
        },
    )


envs = st.one_of(viscous_envs(), coulomb_envs(), wall_envs(), st.just(make_ve("free")))


@settings(max_examples=400, deadline=None)
@given(ve=envs, t=time, q=qs, qd=qds)
def test_every_ve_is_dissipative(ve: VirtualEnvironment, t: float, q: tuple, qd: tuple) -> None:
    power, scale = _power(ve, t, q, qd)
    assert power <= 1e-9 * max(1.0, scale)


@settings(max_examples=100, deadline=None)
@given(t=time, q=qs, qd=qds)
def test_default_ves_dissipative(t: float, q: tuple, qd: tuple) -> None:
    for ve in (make_ve("viscous"), make_ve("coulomb"), make_ve("wall"), make_ve("free")):
        power, scale = _power(ve, t, q, qd)
        assert power <= 1e-9 * max(1.0, scale)


def test_deterministic_and_reset() -> None:
    q, qd = [0.2, 0.3, 0.65], [0.1, -0.2, 0.3]
    for kind in ("viscous", "coulomb", "wall", "free"):
        ve = make_ve(kind)
        a = ve.force(1.5, q, qd)
        ve.reset()
        np.testing.assert_array_equal(a, make_ve(kind).force(1.5, q, qd))


def test_params_types_roundtrip() -> None:
    assert isinstance(make_ve("viscous").params, ViscousParams)  # type: ignore[attr-defined]
    assert isinstance(make_ve("coulomb").params, CoulombParams)  # type: ignore[attr-defined]
    assert isinstance(make_ve("wall").params, WallParams)  # type: ignore[attr-defined]
