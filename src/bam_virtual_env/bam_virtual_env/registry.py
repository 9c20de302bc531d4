"""Build a virtual environment by kind name from a parameter mapping (no ROS import).

``make_ve("viscous", {"damping_ns_per_m": [0, 44, 0]})`` builds a :class:`ViscousField` from
:class:`ViscousParams` defaults updated by the mapping (``bam_msgs_py.settings.build``: unknown
keys and ill-typed values raise :class:`bam_msgs_py.settings.SettingsError`, a ValueError).
:func:`load_ve_params` reads the node section ``bam_ve_<kind>`` of ``config/ve.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

from bam_msgs_py import config as bam_config
from bam_msgs_py.names import NodeNames
from bam_msgs_py.settings import SettingsError, build, load_yaml, ros_parameters
from bam_virtual_env.base import VirtualEnvironment
from bam_virtual_env.coulomb import NonlinearCoulomb
from bam_virtual_env.free import Free
from bam_virtual_env.params import (
    CoulombParams,
    FreeParams,
    VeNodeSettings,
    ViscousParams,
    WallParams,
)
from bam_virtual_env.viscous import ViscousField
from bam_virtual_env.wall import Wall

PARAMS: dict[str, type] = {
    "viscous": ViscousParams,
    "coulomb": CoulombParams,
    "wall": WallParams,
    "free": FreeParams,
}
"""Parameter dataclass per VE kind."""

_FACTORIES: dict[str, Callable[[Any], VirtualEnvironment]] = {
    "viscous": ViscousField,
    "coulomb": NonlinearCoulomb,
    "wall": Wall,
    "free": Free,
}

KINDS: tuple[str, ...] = tuple(PARAMS)
"""Known VE kinds: ("viscous", "coulomb", "wall", "free")."""


def _check_kind(kind: str) -> None:
    if kind not in PARAMS:
        raise ValueError(f"unknown virtual environment kind {kind!r}; known: {', '.join(KINDS)}")


def make_params(kind: str, params_mapping: Mapping[str, Any] | None = None) -> Any:
    """The params dataclass of ``kind``: its defaults updated by ``params_mapping``."""
    _check_kind(kind)
    return build(PARAMS[kind], params_mapping or {})


def make_ve(kind: str, params_mapping: Mapping[str, Any] | None = None) -> VirtualEnvironment:
    """A VE of ``kind`` ("viscous", "coulomb", "wall", "free"); unknown kind → ValueError."""
    params = make_params(kind, params_mapping)
    return _FACTORIES[kind](params)


def load_ve_params(kind: str, path: str | Path | None = None) -> dict[str, Any]:
    """The VE's parameters in the ``bam_ve_<kind>: ros__parameters:`` mapping of ``path``
    (default ``config/ve.yaml``): the section without the node's own settings
    (:class:`~bam_virtual_env.params.VeNodeSettings`)."""
    _check_kind(kind)
    document = load_yaml(path if path is not None else bam_config.config_file("ve.yaml"))
    section = ros_parameters(document, NodeNames.virtual_env(kind))
    node = {f.name for f in fields(VeNodeSettings)}
    return {k: v for k, v in section.items() if k not in node}


def ve_defaults(kind: str) -> Any:
    """The VE node's defaults: ``kind``'s params from ``config/ve.yaml``, or its dataclass
    defaults if the file (or its section) cannot be found or read."""
    try:
        return make_params(kind, load_ve_params(kind))
    except (FileNotFoundError, SettingsError):
        return PARAMS[kind]()
