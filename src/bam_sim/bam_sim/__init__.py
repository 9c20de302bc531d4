"""The simulated BAM (no ROS): plant, MR brakes, motor, sensors and a human operator model.

See :mod:`bam_sim.plant` for the dynamics and integration scheme, and ``config/sim.yaml``
for every default with its unit and source. :mod:`bam_sim.backend` is the driver's ``backend:
sim``; :mod:`bam_sim.firmware` plays the real device over CAN frames (``sim_firmware``).
"""

from bam_sim.energy_ledger import EnergyLedger
from bam_sim.operator import Operator, TargetTrajectory, TrajectorySchedule
from bam_sim.params import (
    BrakeParams,
    MotorParams,
    OperatorParams,
    PlantParams,
    SensorParams,
    SimParams,
    TrajectoryParams,
    load_sim_params,
)
from bam_sim.plant import SimulatedBAM

__all__ = [
    "BrakeParams",
    "EnergyLedger",
    "MotorParams",
    "Operator",
    "OperatorParams",
    "PlantParams",
    "SensorParams",
    "SimParams",
    "SimulatedBAM",
    "TargetTrajectory",
    "TrajectoryParams",
    "TrajectorySchedule",
    "load_sim_params",
]
