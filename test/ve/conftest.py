"""Test helpers for the VE cores.

If ``bam_control.kinematics`` is not available yet (it is written in parallel), a private fallback
implementing ARCHITECTURE.md's formulas is installed for these tests only.
"""

from __future__ import annotations

import importlib
import sys
import types

import numpy as np


def _install_kinematics_fallback() -> None:
    try:
        importlib.import_module("bam_control.kinematics")
        return
    except ModuleNotFoundError as exc:
        if exc.name != "bam_control.kinematics":
            raise

    def _units(q):  # type: ignore[no-untyped-def]
        th, ph, _ = np.asarray(q, dtype=float)
        e_r = np.array([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)])
        e_th = np.array([-np.sin(th), np.cos(th), 0.0])
        e_ph = np.array([-np.sin(ph) * np.cos(th), -np.sin(ph) * np.sin(th), np.cos(ph)])
        return e_r, e_th, e_ph

    def forward(q):  # type: ignore[no-untyped-def]
        return float(np.asarray(q, dtype=float)[2]) * _units(q)[0]

    def jacobian(q):  # type: ignore[no-untyped-def]
        _, ph, r = np.asarray(q, dtype=float)
        e_r, e_th, e_ph = _units(q)
        return np.column_stack([r * np.cos(ph) * e_th, r * e_ph, e_r])

    def attitude(q):  # type: ignore[no-untyped-def]
        e_r, e_th, e_ph = _units(q)
        return np.column_stack([e_r, e_th, e_ph])

    mod = types.ModuleType("bam_control.kinematics")
    mod.forward = forward  # type: ignore[attr-defined]
    mod.jacobian = jacobian  # type: ignore[attr-defined]
    mod.attitude = attitude  # type: ignore[attr-defined]
    sys.modules["bam_control.kinematics"] = mod


_install_kinematics_fallback()
