"""One joint's implicit substep of the simulated BAM: friction, brake and end stop.

The plant (:mod:`bam_sim.plant`, step 1-2 of its integration scheme) gives each joint the impulse
``P = M v + h F`` (N·s or N·m·s) of every force but friction and the end stop over a substep of
h seconds; this module returns the joint's velocity after the substep and the forces that acted.
Viscous friction b and the end-stop spring/damper are implicit (in ``K = M + h b + h D``); the
Coulomb friction and the brake form a capacity, with Karnopp's stick test.

- Revolute joints (paper Sec. 2.1: "minimal friction (<2 N·m)"): hard-sign Coulomb friction plus
  the brake, one capacity C ≥ 0 (:func:`revolute_karnopp`).
- Linear joint: model (1) ``F̂_c (2/(1 + e^{−α ṙ}) − 1) = F̂_c tanh(α ṙ / 2)`` with the
  noisy magnitude F_c + w (Table I), implicit at the new velocity, plus the brake as a
  hard-sign term (:func:`linear_karnopp`); at rest the static capacity ``s (F_c + w) + brake``.
- End stops (:func:`solve_revolute_joint`, :func:`solve_linear_joint`): when the free substep
  would end beyond a limit, the spring acts on the penetration at the end of the substep and the
  damper only if the joint was already in contact; the stop force may push, never pull.

Results are plain tuples of floats (the plant's 1 kHz path runs in pure Python; a named tuple
costs a Python-level constructor call per joint and substep), their fields named in each
function's docstring. All forces are signed, in joint units (N·m for yaw and pitch, N for r).
"""

from __future__ import annotations

import math

from bam_control.kernel import law

__all__ = [
    "STICK_VELOCITY_MPS",
    "linear_karnopp",
    "revolute_karnopp",
    "solve_linear_joint",
    "solve_revolute_joint",
]

STICK_VELOCITY_MPS = 1e-3
"""Karnopp dead band of the linear axis (m/s): inside it (or when the velocity would reverse) the
joint sticks if the impulse is within the static capacity."""


@law
def revolute_karnopp(imp: float, K: float, h: float, C: float) -> tuple[float, float]:
    """Karnopp friction of capacity ``C`` ≥ 0: (v', Coulomb force).

    ``imp``: the impulse without Coulomb friction; ``K``: M plus the implicit h·damping terms.
    The joint sticks exactly (v' = 0, force −imp/h) when friction can absorb the impulse, else
    it slides with the full capacity against the impulse, ``v' = (imp ∓ h C)/K``: friction stops
    a joint but never reverses it."""
    cap_impulse = h * C
    if imp > cap_impulse:
        return (imp - cap_impulse) / K, -C
    if imp < -cap_impulse:
        return (imp + cap_impulse) / K, C
    return 0.0, -imp / h


@law
def linear_karnopp(
    imp: float,
    K: float,
    h: float,
    Cs: float,
    Cb: float,
    a: float,
    v_prev: float,
    s: float,
) -> tuple[float, float, float]:
    """The linear joint with model (1): (v', Coulomb force, brake force).

    Sliding (implicit in v'): friction ``Cs tanh(a|v'|) + Cb`` against the motion, with
    a = α/2 (``2/(1+e^{−α|v|}) − 1 = tanh(α|v|/2)``), Cs = F_c + w, Cb the brake (+ drag)
    capacity. Static capacity ``s Cs + Cb`` (s the static friction ratio, 0–1): a joint in the
    dead band (``v_prev`` within ±:data:`STICK_VELOCITY_MPS`, or a sliding speed below it), or
    whose velocity would reverse, sticks exactly when friction can absorb the impulse.

    The sliding speed u is the root of ``g(u) = K u + h (Cs tanh(a u) + Cb) − |imp|`` (unique,
    g increasing and concave), by Newton's method from ``u0 = max((|imp| − h (s Cs + Cb))/K, 0)``,
    which stops at the first step that does not rise by 1e-15 (1 + u). From a start below the
    root Newton rises monotonically to it (to rounding); from a start above it (g(u0) > 0: fast
    sliding, ``tanh(a u0) > s``) the first step lands below the root and ends the iteration, so
    u is then short of the root by about ``|g''| e0² / (2 K)``, e0 = u0 − root (≈1e-8 relative at
    the defaults). ``bam reproduce``'s metrics depend on it bit for bit; the differential tests
    (``test/sim/reference_plant.py``) model this stopping rule. u keeps the sign of ``imp``, so
    friction never propels nor reverses the joint."""
    big = imp if imp >= 0.0 else -imp
    hst = h * (s * Cs + Cb)
    if big <= hst and (v_prev * imp <= 0.0 or -STICK_VELOCITY_MPS < v_prev < STICK_VELOCITY_MPS):
        return 0.0, -imp / h, 0.0
    hcs, hcb = h * Cs, h * Cb
    hcsa = hcs * a
    u = (big - hst) / K
    if u < 0.0:
        u = 0.0
    if big > hcb:
        tanh = math.tanh
        for _ in range(30):
            th = tanh(a * u)
            g = K * u + hcs * th + hcb - big
            du = -g / (K + hcsa * (1.0 - th * th))
            u += du
            if du < 1e-15 * (1.0 + u):
                break
        if u < 0.0:
            u = 0.0
    else:
        u = 0.0
    if u < STICK_VELOCITY_MPS and big <= hst:
        return 0.0, -imp / h, 0.0
    fcoul = Cs * math.tanh(a * u)
    if imp > 0.0:
        return u, -fcoul, -Cb
    return -u, fcoul, Cb


@law
def solve_revolute_joint(
    M: float,
    imp: float,
    h: float,
    b: float,
    C: float,
    q: float,
    lo: float,
    hi: float,
    k: float,
    d: float,
) -> tuple[float, float, float]:
    """A revolute joint's implicit substep: (v' rad/s, Coulomb force N·m, end-stop force N·m).

    M (kg·m²), ``imp`` (N·m·s), h (s), viscous b (N·m·s/rad), capacity C (N·m), position q and
    limits lo, hi (rad), stop stiffness k (N·m/rad) and damping d (N·m·s/rad)."""
    K = M + h * b
    v, fc = revolute_karnopp(imp, K, h, C)
    qn = q + h * v
    if qn < lo:
        pen = lo - q
        F0 = k * pen
        D = k * h + d if pen > 0.0 else k * h
        vb, fcb = revolute_karnopp(imp + h * F0, K + h * D, h, C)
        fs = F0 - D * vb
        if fs >= 0.0:
            return vb, fcb, fs
    elif qn > hi:
        pen = q - hi
        F0 = -k * pen
        D = k * h + d if pen > 0.0 else k * h
        vb, fcb = revolute_karnopp(imp + h * F0, K + h * D, h, C)
        fs = F0 - D * vb
        if fs <= 0.0:
            return vb, fcb, fs
    return v, fc, 0.0


@law
def solve_linear_joint(
    M: float,
    imp: float,
    h: float,
    b: float,
    Cs: float,
    Cb: float,
    a: float,
    v_prev: float,
    s: float,
    q: float,
    lo: float,
    hi: float,
    k: float,
    d: float,
) -> tuple[float, float, float, float]:
    """The linear joint's implicit substep: (v' m/s, Coulomb force N, brake force N, end-stop
    force N); the arguments as :func:`linear_karnopp`'s and :func:`solve_revolute_joint`'s, in
    kg, N·s, s, N·s/m, N, m, N/m."""
    K = M + h * b
    v, fc, fb = linear_karnopp(imp, K, h, Cs, Cb, a, v_prev, s)
    qn = q + h * v
    if qn < lo:
        pen = lo - q
        F0 = k * pen
        D = k * h + d if pen > 0.0 else k * h
        vb, fcb, fbb = linear_karnopp(imp + h * F0, K + h * D, h, Cs, Cb, a, v_prev, s)
        fs = F0 - D * vb
        if fs >= 0.0:
            return vb, fcb, fbb, fs
    elif qn > hi:
        pen = q - hi
        F0 = -k * pen
        D = k * h + d if pen > 0.0 else k * h
        vb, fcb, fbb = linear_karnopp(imp + h * F0, K + h * D, h, Cs, Cb, a, v_prev, s)
        fs = F0 - D * vb
        if fs <= 0.0:
            return vb, fcb, fbb, fs
    return v, fc, fb, 0.0
