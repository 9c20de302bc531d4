"""The kinematics the VE laws compute with, in the form the batch engine compiles (no ROS import).

:mod:`bam_control.kinematics` takes floats or arrays; its one formula of A(q) f,
``_a(cos θ, sin θ, cos φ, sin φ, fx, fy, fz)``, is plain float arithmetic and is registered here
as a law (:mod:`bam_control.kernel`), so that a VE law written on it is the same arithmetic
interpreted and compiled: grip position p = A (r, 0, 0), ṗ = J q̇ = A (ṙ, r cos φ θ̇, r φ̇).
"""

from __future__ import annotations

from bam_control import kinematics
from bam_control.kernel import law

__all__ = ["a_times"]

a_times = law(kinematics._a)
"""A(q) f from (cos θ, sin θ, cos φ, sin φ) and f = (fx, fy, fz) in ``bam_ft_sensor``: the
formula of :func:`bam_control.kinematics.attitude_times` (m, N: whatever f is in)."""
