"""Driver-level passivity guard and energy tank for the one motor of the BAM (no ROS import).

Only the linear motor can add energy to a brake-actuated device. The controller already keeps
its friction compensator below the passivity bound (6), but the driver must not rely on that: a
wrong or hostile controller must not make the device active. Two independent layers run in the
driver, after the command is received and before it reaches the motor:

1. **Envelope** (:class:`PassivityGuard`). The motor force along r may only

   * hold the carriage against gravity, ``F_g = m·g·sin φ`` (8) (a conservative exchange with the
     potential energy), plus
   * cancel friction along the measured motion, by at most the compensator (2) at the bound:
     ``s(ṙ) = Kc_max·F̂c·tanh(α ṙ / 2) + B̂·ṙ`` (the sigmoid of (1) written with tanh).

   * lend itself to the user's push at rest, against the static friction that model (1) does
     not have: at most the static-friction assist ``a = K_s,max·F̂s·clamp(F_r/F_band, −1, 1)·
     max(0, 1 − |ṙ|/v_s)`` (:func:`bam_control.friction.static_friction_assist`), in the
     direction of the user's force F_r along r that the driver itself measures (tared F/T x; 0
     while the sensor is not tared or saturated). With F̂s = 0 there is none.

   With ``s' = s + a`` (friction part) ``F_m`` must lie between 0 and the envelope
   ``[F_g + min(0, s'), F_g + max(0, s')]``, i.e. in
   ``[min(0, F_g + min(0, s')), max(0, F_g + max(0, s'))]``: less compensation, down to a
   motor that is off, is always allowed (the guard only ever reduces a command, it never makes
   one); more than the gravity hold plus friction along the motion and the assist along the
   user's push is not. At rest without a push that leaves at most the gravity hold. Anything
   outside is clamped to the nearest edge and counted.

2. **Energy tank** (:class:`EnergyTank`, after Franken et al. and Hannaford & Ryu's time-domain
   passivity observer). The motor's non-conservative power into the mechanism is
   ``P = e(F_m)·ṙ`` with ``e`` the part of the motor force beyond the gravity hold it provides
   (:func:`bam_control.friction.motor_force_beyond_hold`: ``F_m − clamp(F_m, min(0, F_g),
   max(0, F_g))``). A motor force between 0 and ``F_g`` holds (part of) the carriage's weight, a
   counterweight's exchange with the potential energy; gravity's own work, while the brake or
   friction holds the carriage and the motor is off, is not the motor's and is not charged.
   The tank is charged only by the friction dissipation that is *certain*,
   deliberately under-estimated from the identification: ``D = F_low·|tanh(α ṙ/2)|·|ṙ| +
   B_low·ṙ²`` with ``F_low = F̂c − 2σ`` (the 95 % lower bound of the paper's passivity analysis
   (5)-(6)) and ``B_low`` below B̂. ``E ← min(E_max, E + (D − P)·dt)``. While E is below
   ``low_level_j`` the friction part of the envelope (the assist too) is scaled by
   ``E / low_level_j`` (down to 0: only the gravity hold remains and the brake dissipates).
   The tank starts full only to ``initial_level_j``.

   **E never falls below 0, by construction.** Before a command leaves, the guard caps its
   power beyond the hold at what the tank holds plus this period's certain dissipation,
   ``P·dt ≤ E + D·dt``, with the same ṙ the tank then accounts: the energy is refused before it
   leaves, not counted after. At E = 0 only the gravity band is left, which draws nothing.

Both are stepped with an explicit dt and the measured state; deterministic. On this 1 kHz path
``b if b < a else a`` stands for min(a, b) and ``b if b > a else a`` for max(a, b): the same
values, without the builtins' call overhead.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from bam_control.passivity import KC_BOUND_TOL, confidence_half_width, kc_bound
from bam_driver.guard_laws import (
    GuardLaw,
    guard_envelope,
    guard_filter,
    guard_kernel_params,
    guard_kernel_state,
    guard_load_kernel_state,
    tank_budget,
    tank_dissipation,
    tank_scale,
    tank_update,
)
from bam_msgs_py.config import config_file
from bam_msgs_py.health import ERROR
from bam_msgs_py.param_spec import check_fields, spec
from bam_msgs_py.protections import Weakening
from bam_msgs_py.settings import SettingsError, load_yaml

__all__ = ["GUARD_FILE", "EnergyTank", "GuardParams", "GuardState", "PassivityGuard"]

GUARD_FILE = "guard.yaml"
"""The guard's own file in the config folder (section ``guard``): the defaults of
:class:`GuardParams`, read once per process, when this module is first imported (the driver's
start)."""


def _guard_file() -> dict[str, Any]:
    """The ``guard`` section of :data:`GUARD_FILE` (:func:`bam_msgs_py.config.config_file`)."""
    path = config_file(GUARD_FILE)
    section = load_yaml(path).get("guard")
    if not isinstance(section, dict):
        raise SettingsError(f"{path}: no 'guard:' section")
    return section


_FILE = _guard_file()


def _default(key: str) -> Any:
    """The guard file's value of ``key`` (SettingsError naming the file when it lacks it)."""
    if key not in _FILE:
        raise SettingsError(f"{GUARD_FILE}: guard.{key} missing")
    return _FILE[key]


@dataclass(frozen=True)
class GuardParams:
    """What the driver itself knows about the linear axis: the defaults are ``config/guard.yaml``
    (:data:`GUARD_FILE`), the driver's read-only parameters ``guard.*`` override them.

    Deliberately separate from the controller's estimates and from the device description
    (``config/device.yaml``): its own copy of the Table I values, never read from the
    controller at run time, so the guard holds even when the controller or an identification
    is wrong. Fixed at start-up (read-only parameters)."""

    enabled: bool = spec(
        _default("enabled"),
        "passivity guard on the motor command (off only for tests of the guard itself)",
        read_only=True,
    )
    fc_hat_n: float = spec(
        _default("fc_hat_n"),
        "Coulomb friction estimate F̂c of (1) (Table I)",
        unit="N",
        range=(0.0, 500.0),
        lo_open=True,
        read_only=True,
    )
    b_hat_nspm: float = spec(
        _default("b_hat_nspm"),
        "viscous friction estimate B̂ of (1) (Table I)",
        unit="N·s/m",
        range=(0.0, 500.0),
        lo_open=True,
        read_only=True,
    )
    alpha_spm: float = spec(
        _default("alpha_spm"),
        "sigmoid constant α of (1) (Table I)",
        unit="s/m",
        range=(0.0, 1000.0),
        lo_open=True,
        read_only=True,
    )
    sigma2_n2: float = spec(
        _default("sigma2_n2"),
        "residual variance σ² (Table I); the tank credits F̂c − 2σ (the 95 % bound of (6))",
        unit="N²",
        range=(0.0, 1e4),
        lo_open=True,
        read_only=True,
    )
    kc_max: float = spec(
        _default("kc_max"),
        "largest Coulomb gain let through: the passivity bound (6); K_c > 1 runs away",
        range=(0.0, 1.0),
        read_only=True,
    )
    fs_hat_n: float = spec(
        _default("fs_hat_n"),
        "breakaway force F̂s at rest (bam_control.identification.identify_breakaway); the "
        "envelope lends the user's push at most static_gain_max·F̂s at rest (0 = never)",
        unit="N",
        range=(0.0, 500.0),
        read_only=True,
    )
    static_gain_max: float = spec(
        _default("static_gain_max"),
        "largest static-friction assist gain K_s let through (the bound 1 − 2σ_s/F̂s)",
        range=(0.0, 1.0),
        read_only=True,
    )
    static_speed_mps: float = spec(
        _default("static_speed_mps"),
        "the static-friction assist allowed fades out linearly by this speed |ṙ|",
        unit="m/s",
        range=(0.0, 1.0),
        lo_open=True,
        read_only=True,
    )
    static_band_n: float = spec(
        _default("static_band_n"),
        "user push along r that is lent the whole static-friction assist",
        unit="N",
        range=(0.0, 100.0),
        lo_open=True,
        read_only=True,
    )
    mass_kg: float = spec(
        _default("mass_kg"),
        "effective mass of the linear joint + end effector (gravity hold m·g·sin φ (8))",
        unit="kg",
        range=(0.0, 100.0),
        lo_open=True,
        read_only=True,
    )
    gravity_mps2: float = spec(
        _default("gravity_mps2"),
        "gravitational acceleration",
        unit="m/s²",
        range=(0.0, 20.0),
        lo_open=True,
        read_only=True,
    )
    km_m: float = spec(
        _default("km_m"),
        "motor gearing Km: shaft N·m per N along r (pulley radius / 4:1)",
        unit="m",
        range=(0.0, 1.0),
        lo_open=True,
        read_only=True,
    )
    dissipation_b_fraction: float = spec(
        _default("dissipation_b_fraction"),
        "B_low = fraction · B̂: the viscous dissipation the tank counts (an "
        "under-estimate, so at most 1)",
        range=(0.0, 1.0),
        read_only=True,
    )
    tank_max_j: float = spec(
        _default("tank_max_j"),
        "energy tank capacity",
        unit="J",
        range=(0.0, 1000.0),
        lo_open=True,
        read_only=True,
    )
    tank_initial_j: float = spec(
        _default("tank_initial_j"),
        "energy tank level at start",
        unit="J",
        range=(0.0, 1000.0),
        read_only=True,
        constraints="tank_initial_j <= tank_max_j",
    )
    tank_low_j: float = spec(
        _default("tank_low_j"),
        "below this level the friction compensation is scaled down linearly to 0",
        unit="J",
        range=(0.0, 1000.0),
        lo_open=True,
        read_only=True,
        constraints="tank_low_j <= tank_max_j",
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if self.tank_initial_j > self.tank_max_j:
            raise ValueError("tank_initial_j: must be in [0, tank_max_j]")
        if self.tank_low_j > self.tank_max_j:
            raise ValueError("tank_low_j: must not exceed tank_max_j")

    @property
    def f_low_n(self) -> float:
        """Certain Coulomb friction F̂c − 2σ (N), never below 0 (the 95 % bound of (6))."""
        return max(0.0, self.fc_hat_n - confidence_half_width(self.sigma2_n2))

    def weakenings(self) -> list[Weakening]:
        """The protections these settings weaken (:mod:`bam_msgs_py.protections`): the guard
        disabled (ERROR), its Kc above the passivity bound (6) of its own estimates (WARN)."""
        out = []
        if not self.enabled:
            out.append(
                Weakening(
                    "passivity guard",
                    "guard.enabled = false",
                    "motor commands reach the motor unclamped and the energy tank caps nothing: "
                    "a wrong or hostile controller can make the device active (only for tests "
                    "of the guard itself)",
                    ERROR,
                )
            )
        bound = kc_bound(self.fc_hat_n, self.sigma2_n2)
        if self.kc_max > bound + KC_BOUND_TOL:
            out.append(
                Weakening(
                    "passivity bound (6) in the guard",
                    f"guard.kc_max = {self.kc_max:g} > 1 − 2σ/F̂c = {bound:.4f}",
                    "the motor may cancel more Coulomb friction than is certainly there; only "
                    "the energy tank still bounds what it puts in",
                )
            )
        return out


_UNKNOWN = sorted(set(_FILE) - {f.name for f in dataclasses.fields(GuardParams)})
if _UNKNOWN:
    raise SettingsError(f"{GUARD_FILE}: unknown key(s) guard.{', guard.'.join(_UNKNOWN)}")


@dataclass
class GuardState:
    """Counters and the energy account of one session (J, counts)."""

    cycles: int = 0
    clamped: int = 0
    tank_limited: int = 0
    """Clamps made while the tank limited the envelope (below its low level, or at its cap)."""
    tank_level_j: float = 0.0
    tank_min_j: float = 0.0
    """The lowest level the tank reached (J), every cycle counted (its initial level at start)."""
    motor_work_j: float = 0.0
    """∫ F_m·ṙ dt: the motor's whole work on the carriage at the measured ṙ (J), hold included."""
    injected_j: float = 0.0
    """∫ max(P, 0) dt: non-conservative energy the motor put in beyond the hold (J)."""
    net_motor_j: float = 0.0
    """∫ P dt: net non-conservative motor work beyond the hold (J); negative when the motor
    brakes."""
    credited_j: float = 0.0
    """∫ D dt: certain friction dissipation the tank was charged with (J)."""
    withheld_j: float = 0.0
    """∫ max(0, (F_cmd − F_applied)·ṙ) dt over the tank-limited clamps: the compensation work
    along the motion the tank withheld from the controller (J)."""


class EnergyTank:
    """Energy tank on the motor's non-conservative power (see the module docstring)."""

    __slots__ = ("_law", "state")

    def __init__(self, params: GuardParams, state: GuardState) -> None:
        self._law = guard_kernel_params(params)
        self.state = state
        state.tank_level_j = state.tank_min_j = params.tank_initial_j

    def scale(self) -> float:
        """Factor in [0, 1] on the friction part of the envelope: 1 while the tank is above its
        low level, falling linearly to 0 when it is empty (:func:`tank_scale`)."""
        return tank_scale(self.state.tank_level_j, self._law[15])

    def dissipation_w(self, rdot_mps: float) -> float:
        """The certain friction dissipation D (W) at ṙ: model (1) at (F_low, B_low)
        (:func:`tank_dissipation`)."""
        p = self._law
        return tank_dissipation(rdot_mps, p[12], p[13], p[3])

    def budget_j(self, dt_s: float, rdot_mps: float) -> float:
        """The most energy (J) the motor may put in beyond the hold over the next period: what
        the tank holds plus that period's certain dissipation, ``E + D·dt`` (≥ 0)."""
        return tank_budget(self.state.tank_level_j, self.dissipation_w(rdot_mps), dt_s)

    def update(
        self,
        dt_s: float,
        motor_force_n: float,
        gravity_force_n: float,
        rdot_mps: float,
        floor: bool = True,
    ) -> None:
        """Account one period: the motor force that was applied, the gravity hold, measured ṙ
        (:func:`tank_update`).

        The guard has capped the motor's power beyond the hold at :meth:`budget_j` before the
        command left, so the level stays ≥ 0 up to rounding, which ``floor`` puts back at 0; an
        unguarded account (``floor=False``: the guard disabled) shows how far below 0 the motor
        drew."""
        st = self.state
        t = tank_update(
            self._law,
            guard_kernel_state(st),
            dt_s,
            motor_force_n,
            gravity_force_n,
            rdot_mps,
            floor,
        )
        guard_load_kernel_state(st, t)


class PassivityGuard:
    """Clamp a motor torque command into the passive envelope, with the energy tank behind it."""

    __slots__ = ("_law", "_p", "_tank", "state")

    def __init__(self, params: GuardParams | None = None) -> None:
        self._p = params if params is not None else GuardParams()
        self.state = GuardState()
        self._tank = EnergyTank(self._p, self.state)
        self._law = guard_kernel_params(self._p)

    @property
    def params(self) -> GuardParams:
        """The guard's parameters."""
        return self._p

    @property
    def law_params(self) -> GuardLaw:
        """The parameters of :func:`guard_filter`."""
        return self._law

    def gravity_force_n(self, phi_rad: float) -> float:
        """Gravity hold along r (8): m·g·sin φ (N)."""
        return self._p.mass_kg * self._p.gravity_mps2 * math.sin(phi_rad)

    def envelope_n(
        self, rdot_mps: float, phi_rad: float, push_n: float = 0.0
    ) -> tuple[float, float]:
        """(lowest, highest) motor force along +r (N) allowed now; 0 is always inside: the gravity
        hold (8) plus the compensator (2) at Kc_max along the motion and the static-friction
        assist along the user's push ``push_n`` (N along +r), the friction part scaled by the
        tank (:func:`guard_envelope`)."""
        fg = self.gravity_force_n(phi_rad)
        return guard_envelope(self._law, self.state.tank_level_j, fg, rdot_mps, push_n)

    def filter(
        self,
        dt_s: float,
        motor_torque_nm: float,
        rdot_mps: float,
        phi_rad: float,
        push_n: float = 0.0,
    ) -> float:
        """The motor torque (N·m) to apply: the command clamped into the envelope and capped at
        what the tank holds; accounts the applied force in the energy tank (:func:`guard_filter`).
        ``push_n``: the user's force along +r (N) as the driver measured it (tared F/T x), 0 when
        not known. Non-finite input gives 0 N·m. Disabled, the command passes unchanged and is
        still accounted (the tank then says what the unguarded motor drew, below 0 too)."""
        st = self.state
        t, motor = guard_filter(
            self._law, guard_kernel_state(st), dt_s, motor_torque_nm, rdot_mps, phi_rad, push_n
        )
        guard_load_kernel_state(st, t)
        return motor
