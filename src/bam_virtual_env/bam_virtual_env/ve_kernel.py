"""Every VE kind as one law for the batch engine's kernel (no ROS import).

:func:`ve_kernel_params` turns a VE object into the numbers :func:`ve_force` renders it from:
a kind code and the parameter tuples of :func:`~bam_virtual_env.viscous.viscous_force`,
:func:`~bam_virtual_env.coulomb.coulomb_force` and :func:`~bam_virtual_env.wall.wall_force`
(those of the other kinds are placeholders, so that the tuple's types do not depend on the kind).
The VE classes' ``force_xyz`` call the same laws, so a compiled kernel renders exactly what the
VE node renders.
"""

from __future__ import annotations

from typing import Any

from bam_control.kernel import law
from bam_virtual_env.coulomb import CoulombLaw, NonlinearCoulomb, coulomb_force
from bam_virtual_env.free import Free
from bam_virtual_env.viscous import ViscousField, viscous_force
from bam_virtual_env.wall import Wall, WallLaw, wall_force

__all__ = ["VE_NONE", "VeKernelUnsupported", "VeLaw", "ve_force", "ve_kernel_params"]

VE_NONE, VE_FREE, VE_VISCOUS, VE_COULOMB, VE_WALL = 0, 1, 2, 3, 4
"""Kind codes of :data:`VeLaw`: no VE at all, free, viscous, coulomb, wall."""

ViscousLaw = tuple[bool, float, float, float]
"""The parameters of :func:`~bam_virtual_env.viscous.viscous_force`: joint frame?, b (N·s/m)."""

VeLaw = tuple[int, ViscousLaw, CoulombLaw, WallLaw]

_NO_VISCOUS: ViscousLaw = (False, 0.0, 0.0, 0.0)
_NO_COULOMB: CoulombLaw = (0.0,) * 12 + (1.0, 1.0, 1.0, 0.0)
_NO_WALL: WallLaw = (0,) + (0.0,) * 21


class VeKernelUnsupported(ValueError):  # noqa: N818 (the batch engine's name)
    """A VE the kernel cannot render (a type other than the four built-in kinds)."""


def ve_kernel_params(ve: Any) -> VeLaw:
    """``ve`` (a built-in VE or None) as the parameters of :func:`ve_force`; a VE of another
    type (a subclass, a custom VE) raises :class:`VeKernelUnsupported`."""
    if ve is None:
        return VE_NONE, _NO_VISCOUS, _NO_COULOMB, _NO_WALL
    kind = type(ve)
    if kind is Free:
        return VE_FREE, _NO_VISCOUS, _NO_COULOMB, _NO_WALL
    if kind is ViscousField:
        return VE_VISCOUS, ve.law_params, _NO_COULOMB, _NO_WALL
    if kind is NonlinearCoulomb:
        return VE_COULOMB, _NO_VISCOUS, ve.law_params, _NO_WALL
    if kind is Wall:
        return VE_WALL, _NO_VISCOUS, _NO_COULOMB, ve.law_params
    raise VeKernelUnsupported(
        f"the batch kernel renders the built-in VEs only, not {kind.__name__}"
    )


@law(inline=True)
def ve_force(
    ve: VeLaw, t: float, q0: float, q1: float, q2: float, qd0: float, qd1: float, qd2: float
) -> tuple[float, float, float]:
    """f_ve (N, ``bam_base``) of the VE ``ve`` (:func:`ve_kernel_params`) at time t (s) and the
    measured state (q, q̇): the kind's ``force_xyz``; zero for free motion and for no VE."""
    kind = ve[0]
    if kind == VE_VISCOUS:
        v = ve[1]
        return viscous_force(v[0], v[1], v[2], v[3], q0, q1, q2, qd0, qd1, qd2)
    if kind == VE_COULOMB:
        return coulomb_force(ve[2], t, q0, q1, q2, qd0, qd1, qd2)
    if kind == VE_WALL:
        return wall_force(ve[3], q0, q1, q2, qd0, qd1, qd2)
    return 0.0, 0.0, 0.0
