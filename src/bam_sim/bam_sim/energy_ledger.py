"""The simulated BAM's energy ledger (:meth:`bam_sim.plant.SimulatedBAM.energy`): works done on
the arm by each actuator and force since construction, in J, and the identity that closes them
(the plant's integration scheme, step 4: :mod:`bam_sim.plant`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EnergyLedger"]


@dataclass(frozen=True)
class EnergyLedger:
    """Energy bookkeeping since construction (J). Works are done *on* the arm.

    Identity (exact up to rounding): ``kinetic_J − kinetic0_J = work_motor_J + work_brakes_J +
    work_friction_J + work_gravity_J + work_balance_J + work_hand_J + work_end_stops_J +
    work_numerical_J``.
    Passivity: work_brakes_J ≤ 0, work_friction_J ≤ 0, work_numerical_J ≤ 0 and
    work_end_stops_J ≤ −stop_potential_J at all times.
    """

    kinetic_J: float
    kinetic0_J: float
    work_motor_J: float
    work_brakes_J: float
    work_friction_J: float
    work_gravity_J: float
    work_balance_J: float
    """Work of the pitch balancer's residual potential V_b (≈ −ΔV_b)."""
    work_hand_J: float
    work_end_stops_J: float
    work_numerical_J: float
    stop_potential_J: float
    """Energy stored in the end-stop springs now (J)."""
    balance_potential_J: float
    """V_b(q) − V_b(q0): the balancer residual's potential relative to the start (J)."""

    @property
    def total_work_J(self) -> float:
        """Sum of all works (J)."""
        return (
            self.work_motor_J
            + self.work_brakes_J
            + self.work_friction_J
            + self.work_gravity_J
            + self.work_balance_J
            + self.work_hand_J
            + self.work_end_stops_J
            + self.work_numerical_J
        )

    @property
    def residual_J(self) -> float:
        """ΔKE − Σ works (J); zero up to floating-point rounding."""
        return self.kinetic_J - self.kinetic0_J - self.total_work_J
