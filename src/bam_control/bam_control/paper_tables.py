"""The paper's numbers: Tables I-IV, Sec. 2.2's mass and Sec. 4.2's results (no ROS import).

"Interaction Control for a Brake Actuated Manipulator": every value here is quoted from it, and
this is the only module that quotes them. ``bam reproduce`` compares with them, ``bam
calibrate`` fits the control-off rows, :meth:`bam_control.params.ControllerParams.paper` is
Table III, and the simulated plant's defaults (``bam_sim.params``) are the paper's device.

What the lab knows of *its* device (its own identified Table I estimates, its masses and
gearings) is not here but in the device description, ``config/device.yaml``
(:mod:`bam_msgs_py.device`); today its friction estimates and mass equal the paper's.
"""

from __future__ import annotations

__all__ = [
    "COULOMB_RMS",
    "ITAE",
    "LINEAR_MASS_KG",
    "TABLE1",
    "TABLE2",
    "TABLE3",
    "VISCOUS",
]

LINEAR_MASS_KG = 3.56
"""Sec. 2.2: effective mass m of the linear joint plus end effector (kg), from [3]."""

TABLE1 = {
    "fc": 15.81,
    "fc_sd": 0.05,
    "b": 7.59,
    "b_sd": 0.04,
    "alpha": 19.72,
    "alpha_sd": 0.20,
    "sigma2": 5.47,
    "kc_bound": 0.704,
    "cancelled_ratio": 0.54,
}
"""Table I (friction model (1) without compensation: F̂c N, B̂ N·s/m, α s/m, their standard
deviations, σ² N²) and Sec. 2.3's bound (6) on Kc with its cancelled ratio."""

TABLE2 = {
    "fc": 5.75,
    "fc_sd": 0.06,
    "b": 0.0013,
    "b_sd": 0.10,
    "alpha": 13.83,
    "alpha_sd": 0.29,
}
"""Table II (friction with compensation at Kc = 0.704; units as Table I)."""

TABLE3 = {
    "kp": (1.0, 1.0, 1.0),
    "ki": (5.0, 5.0, 10.0),
    "kis": (6.0, 6.0, 11.0),
    "eta": (0.25, 0.75, 0.25),
}
"""Table III: controller gains Kp (10), Ki (10) in 1/s, Kis (11.b) in 1/s and η (11.a), per
joint (yaw θ, pitch φ, linear r)."""

VISCOUS = {
    ("pitch", "off"): (33.94, 0.085, 0.92),
    ("pitch", "on"): (45.69, 0.56, 0.98),
    ("linear", "off"): (49.33, 0.24, 0.83),
    ("linear", "on"): (44.77, 0.081, 0.98),
}
"""Section 4.2, Fig. 4: viscous 44 N·s/m, (slope N·s/m, its SE, R²) per (axis, control)."""

COULOMB_RMS = {
    ("pitch", "off"): 3.93,
    ("pitch", "on"): 2.07,
    ("linear", "off"): 8.15,
    ("linear", "on"): 3.94,
}
"""Section 4.2, Fig. 5: RMS force error of the non-linear Coulomb trials (N·m pitch, N linear)."""

ITAE = {
    ("viscous", "pitch", "on"): 456,
    ("viscous", "pitch", "off"): 2160,
    ("coulomb", "pitch", "on"): 620,
    ("coulomb", "pitch", "off"): 1900,
    ("viscous", "linear", "on"): 436,
    ("viscous", "linear", "off"): 2630,
    ("coulomb", "linear", "on"): 1180,
    ("coulomb", "linear", "off"): 3940,
}
"""Table IV: ITAE (N·m·s² pitch, N·s² linear) per (field, axis, control)."""
