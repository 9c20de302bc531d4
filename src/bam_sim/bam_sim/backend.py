"""The simulated BAM as a driver backend (no ROS import): :class:`SimBackend` implements
:class:`bam_driver.driver_core.Backend` over the plant, with the operator model in the loop.

The driver node finds it by name (``backend: sim``) through the ``bam_driver.backends`` entry
point this package registers (:func:`from_node_settings`); the driver itself never imports the
simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bam_driver.backends import RawSample
from bam_driver.brake_lut import BrakeLut, BrakeLutParams
from bam_msgs_py.settings import merge
from bam_sim.operator import Operator, TargetTrajectory, TrajectorySchedule
from bam_sim.params import TrajectoryParams, load_sim_params
from bam_sim.plant import SimulatedBAM

FloatArray = NDArray[np.float64]

__all__ = ["SimBackend", "from_node_settings"]


class SimBackend:
    """Backend over :class:`bam_sim.plant.SimulatedBAM`, with the operator model in the loop.

    ``apply(command)`` takes the driver's command (brake shaft torques N·m, motor N·m) and turns
    the brake torques into coil currents through the driver's table ``brake_lut``
    (:mod:`bam_driver.brake_lut`, ``config/driver.yaml``; default its defaults), exactly as the CAN
    backend fills ``brake_cmd``; the plant's brakes take those currents (their current → torque
    truth is ``config/sim.yaml``). :meth:`apply_currents` is the brake board's path (the simulated
    firmware receives currents).

    Each ``advance(dt)``: the operator's hand force is computed from the true grip state at the
    present sim time (zero when ``operator_enabled`` is False, so the device rests), then the plant
    is stepped with the applied command held. ``hand_force_override`` (N, ``bam_base``), when not
    None, replaces the operator (tests). ``plant``, ``operator``, ``trajectory`` and ``t`` (s) are
    exposed; ``last_hand_force`` is the hand force of the last step (N, base).

    ``read()`` returns the plant's encoder, F/T and current models (:mod:`bam_sim.sensors`)
    as lists of floats, the driver's list fast path. The simulated F/T has no bias:
    ``ft_tared`` is True (:class:`bam_driver.driver_core.Backend`)."""

    ft_tared = True

    def __init__(
        self,
        params: Any,
        seed: int,
        operator_enabled: bool = True,
        q0: ArrayLike | None = None,
        brake_lut: BrakeLutParams | None = None,
    ) -> None:
        self.params = params
        self.lut = BrakeLut(brake_lut)
        self.seed = int(seed)
        ss_plant, ss_op = np.random.SeedSequence(self.seed).spawn(2)
        plant_seed = int(ss_plant.generate_state(1)[0])
        op_seed = int(ss_op.generate_state(1)[0])
        self._seeds = (plant_seed, op_seed)
        self._pending: list[tuple[TrajectoryParams, float]] = []  # dot switches not yet due
        if q0 is None:
            q0 = params.trajectory.centre
        self.plant = SimulatedBAM(params.plant, plant_seed, q0=q0)
        self.trajectory = TrajectorySchedule(TargetTrajectory(params.trajectory))
        self.operator = Operator(params.operator, self.trajectory, op_seed)
        self.operator_enabled = bool(operator_enabled)
        self.hand_force_override: FloatArray | None = None
        self._hand: FloatArray | tuple[float, float, float] = np.zeros(3)
        self._cmd: list[float] = [0.0, 0.0, 0.0, 0.0]
        self._closed = False

    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return self.plant.t

    @property
    def last_hand_force(self) -> FloatArray:
        """The hand force of the last step (N, ``bam_base``); built on first access (the batch
        loop reads the plain floats instead)."""
        h = self._hand
        if isinstance(h, tuple):
            self._hand = h = np.array(h)
        return h

    @last_hand_force.setter
    def last_hand_force(self, value: FloatArray) -> None:
        self._hand = value

    def last_hand_list(self) -> list[float]:
        """:attr:`last_hand_force` as a list of floats (same values, no array built)."""
        h = self._hand
        return list(h) if isinstance(h, tuple) else h.tolist()

    def apply(self, command: FloatArray | Sequence[float]) -> None:
        if type(command) is list:
            c = command  # only read
        else:
            c = command.tolist() if isinstance(command, np.ndarray) else list(command)
        if len(c) != 4:
            raise ValueError(f"command must have 4 values, got {len(c)}")
        cur = self.lut.current
        self._cmd = [cur(c[0]), cur(c[1]), cur(c[2]), c[3]]

    def apply_currents(self, brake_currents_a: list[float], motor_nm: float) -> None:
        """Drive the brake coils with ``brake_currents_a`` (three A ≥ 0) and the motor with
        ``motor_nm`` (N·m): the simulated brake board's path (no table)."""
        self._cmd = [*brake_currents_a, motor_nm]

    def advance(self, dt_s: float) -> None:
        if self._closed:
            raise RuntimeError("SimBackend is closed")
        plant = self.plant
        if self._pending and plant._t > self._pending[0][1] + 1e-9:
            self._start_trial(self._pending.pop(0)[0], plant._t)
        if self.hand_force_override is not None:
            f = np.asarray(self.hand_force_override, dtype=float)
        elif self.operator_enabled:
            pv = plant._grip_pv()
            t = plant._t
            if math.isfinite(t + sum(pv)):  # fast path: plain floats, no array round trips
                px, py, pz, vx, vy, vz = pv
                fl = self.operator._force_xyz(t, px, py, pz, vx, vy, vz)
                self._hand = fl  # a tuple of floats; the property makes the array on demand
                plant.step(dt_s, self._cmd, fl)
                return
            f = self.operator.force(t, plant.grip_position(), plant.grip_velocity())
        else:
            f = np.zeros(3)
        self.last_hand_force = f
        plant.step(dt_s, self._cmd, f)

    def follow_target(self, trajectory: Mapping[str, Any], from_ns: int, now_ns: int) -> str:
        """The dot changed (:mod:`bam_msgs_py.target_switch`): from the first sample stamped after
        the device time ``from_ns`` (given at the cycle stamped ``now_ns``) the simulated
        operator follows ``trajectory`` (``TrajectoryParams`` fields; validated), its time zero
        there, and the simulated world's random processes — the friction noise w, the F/T noise,
        the tremor — start over from this backend's seed: a study's trial meets the operator and
        the noise a batch trial of the same seed meets from its t = 0, whatever ran before it
        (the plant's state and the brakes go on). A switch already due starts at the next step.
        Returns a line for the log; ValueError for a trajectory TrajectoryParams refuses."""
        params = merge(TrajectoryParams(), dict(trajectory))
        from_t = self.t + (from_ns - now_ns) * 1e-9
        late = from_t < self.t
        self._pending = [p for p in self._pending if p[1] < from_t]  # the newest plan wins
        self._pending.append((params, max(from_t, self.t - 1.0)))
        return (
            f"simulated operator follows the {params.axis} dot from device time "
            f"{from_ns * 1e-9:.3f} s" + (" (late: from now)" if late else "")
        )

    def _start_trial(self, params: TrajectoryParams, t: float) -> None:
        """A pending switch is due at plant time ``t`` (s): the new dot from there, the random
        streams from the seed again (:meth:`follow_target`)."""
        self.trajectory.switch(TargetTrajectory(params), t)
        plant_seed, op_seed = self._seeds
        self.plant.reseed(plant_seed)
        self.operator.reseed(op_seed, t)

    def read(self) -> RawSample:
        plant = self.plant
        force, torque, saturated = plant.ft_reading_list()
        return RawSample(plant.encoders_list(), force, torque, saturated, plant._currents_list())

    def close(self) -> None:
        self._cmd = [0.0, 0.0, 0.0, 0.0]
        self._closed = True


def from_node_settings(settings: Any, log: Any = None) -> SimBackend:
    """The driver's ``backend: sim`` (entry point ``bam_driver.backends``): the simulated BAM of
    ``settings.sim_config`` ('' = config/sim.yaml) with seed ``settings.seed`` and the driver's
    brake table ``settings.brake_lut``; the operator pushes the grip unless
    ``settings.operator_enabled`` is false."""
    sim = load_sim_params(settings.sim_config or None)
    return SimBackend(
        sim,
        settings.seed,
        operator_enabled=settings.operator_enabled,
        brake_lut=settings.brake_lut,
    )
