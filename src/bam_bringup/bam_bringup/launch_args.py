"""The launch arguments of ``bam_bringup``'s launch files, typed and checked (no ROS import).

Both launch files (``graph.launch.py``: one process per node; ``composed.launch.py``: the
``container`` executable) declare :data:`ARGUMENTS` and turn the values given on the command line
(``ros2 launch bam_bringup graph.launch.py ve:=coulomb lockstep:=true``) into
:class:`LaunchSettings` with :func:`resolve`, which refuses a bad value with a one-line reason.
An empty params-file argument means the file of that name in the bam config folder
(:func:`bam_msgs_py.config.config_file`: ``$BAM_CONFIG_DIR``, else the installed
``share/bam_msgs_py/config``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from bam_msgs_py.config import config_file

BACKENDS = ("sim", "can")
VE_KINDS = ("viscous", "coulomb", "wall", "free", "none")
_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


@dataclass(frozen=True)
class Argument:
    """One launch argument: its name, default (a string, as launch keeps it) and description."""

    name: str
    default: str
    description: str


ARGUMENTS: tuple[Argument, ...] = (
    Argument(
        "backend",
        "sim",
        "driver backend: sim (the simulated BAM) or can (the device over "
        "CAN frames; interface and channels from driver_params)",
    ),
    Argument(
        "lockstep",
        "false",
        "driver in lockstep, publishing sim time on /clock; the other nodes then use_sim_time",
    ),
    Argument("seed", "0", "simulation seed (sim backend)"),
    Argument("ve", "viscous", "virtual environment: viscous, coulomb, wall, free or none"),
    Argument("driver_params", "", "driver params file (empty: driver.yaml of the bam config)"),
    Argument(
        "controller_params", "", "controller params file (empty: controller.yaml of the bam config)"
    ),
    Argument("ve_params", "", "VE params file (empty: ve.yaml of the bam config)"),
    Argument("record", "false", "also start the session recorder (an MCAP bag)"),
    Argument(
        "record_out",
        "",
        "the recorder's bag folder, which must not exist (empty: "
        "bam-bag-<UTC> in the current folder)",
    ),
)


@dataclass(frozen=True)
class LaunchSettings:
    """The checked values of :data:`ARGUMENTS`."""

    backend: str
    lockstep: bool
    seed: int
    ve: str
    driver_params: Path
    controller_params: Path
    ve_params: Path
    record: bool
    record_out: Path


def _bool(name: str, raw: str) -> bool:
    value = raw.strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(f"launch argument {name}:={raw!r}: expected true or false")


def _choice(name: str, raw: str, choices: tuple[str, ...]) -> str:
    if raw not in choices:
        raise ValueError(f"launch argument {name}:={raw!r}: expected one of {', '.join(choices)}")
    return raw


def _params_file(name: str, raw: str, default_file: str) -> Path:
    if not raw:
        return config_file(default_file)
    path = Path(raw).expanduser()
    if not path.is_file():
        raise ValueError(f"launch argument {name}:={raw!r}: no such file")
    return path.resolve()


def resolve(values: Mapping[str, str]) -> LaunchSettings:
    """:class:`LaunchSettings` from the arguments' string values (missing ones: the defaults).

    Raises ValueError naming the argument for an unknown argument or a bad value.
    """
    known = {a.name: a.default for a in ARGUMENTS}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown launch argument(s): {', '.join(unknown)}")
    v = {**known, **values}
    try:
        seed = int(v["seed"])
    except ValueError:
        raise ValueError(f"launch argument seed:={v['seed']!r}: expected an integer") from None
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    return LaunchSettings(
        backend=_choice("backend", v["backend"], BACKENDS),
        lockstep=_bool("lockstep", v["lockstep"]),
        seed=seed,
        ve=_choice("ve", v["ve"], VE_KINDS),
        driver_params=_params_file("driver_params", v["driver_params"], "driver.yaml"),
        controller_params=_params_file(
            "controller_params", v["controller_params"], "controller.yaml"
        ),
        ve_params=_params_file("ve_params", v["ve_params"], "ve.yaml"),
        record=_bool("record", v["record"]),
        record_out=Path(v["record_out"] or f"bam-bag-{stamp}").expanduser().absolute(),
    )
