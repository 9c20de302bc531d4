"""Simulated BAM (no ROS): plant, MR brakes, motor, sensors and a human operator model.

See :mod:`bam_driver.sim.plant` for the dynamics and integration scheme, and ``config/sim.yaml``
for every default with its unit and source.
"""

from bam_driver.sim.operator import Operator, TargetTrajectory
from bam_driver.sim.params import (
    BrakeParams,
    MotorParams,
    OperatorParams,
    PlantParams,
    SensorParams,
    SimParams,
    TrajectoryParams,
    load_sim_params,
)
from bam_driver.sim.plant import EnergyLedger, SimulatedBAM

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
    "load_sim_params",
]
