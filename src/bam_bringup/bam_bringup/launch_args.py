"""The launch arguments of ``bam_bringup``'s launch files, typed and checked (no ROS import).

Both launch files (``graph.launch.py``: one process per node; ``composed.launch.py``: the
``container`` executable) declare :data:`ARGUMENTS` and turn the values given on the command line
(``ros2 launch bam_bringup graph.launch.py ve:=coulomb lockstep:=true``) into
:class:`LaunchSettings` with :func:`resolve`, which refuses a bad value with a one-line reason.
An empty params-file argument means the file of that name in the bam config folder
(:func:`bam_msgs_py.config.config_file`: ``$BAM_CONFIG_DIR``, else the installed
``share/bam_msgs_py/config``).

The CAN arguments (``can_interface``, ``can_channel_main``, ``can_channel_ft``, ``can_map``) are
the driver's node settings of the same names (:class:`bam_driver.node_settings.
DriverNodeSettings`), so the real device comes up without a params file of one's own::

    ros2 launch bam_bringup graph.launch.py backend:=can can_interface:=socketcan \
        can_channel_main:=can0 can_channel_ft:=can1

Empty (the default) leaves the driver params file's value (there: '' = the map's channels,
``config/can_map.yaml``). They are refused unless ``backend:=can``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from bam_msgs_py.config import config_file
from bam_msgs_py.names import ContractError, namespace_of

BACKENDS = ("sim", "can")
CAN_ARGUMENTS = ("can_interface", "can_channel_main", "can_channel_ft", "can_map")
"""The driver's CAN node settings that are launch arguments too (module doc)."""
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
        "driver backend: sim (the simulated BAM) or can (the device over CAN frames; "
        "interface, channels and map: the can_* arguments, else driver_params)",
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
    Argument(
        "can_interface",
        "",
        "backend can: python-can interface of every channel, e.g. socketcan on the lab PC "
        "(empty: driver_params' can_interface, '' there = the map's)",
    ),
    Argument(
        "can_channel_main",
        "",
        "backend can: channel of the main bus (motor, brakes, encoders), e.g. can0 "
        "(empty: driver_params', '' there = the map's)",
    ),
    Argument(
        "can_channel_ft",
        "",
        "backend can: channel of the F/T bus (ATI Mini45), e.g. can1 "
        "(empty: driver_params', '' there = the map's)",
    ),
    Argument(
        "can_map",
        "",
        "backend can: frame map file (empty: driver_params' can_map, '' there = can_map.yaml "
        "of the bam config)",
    ),
    Argument(
        "namespace",
        "",
        "the graph's namespace, e.g. left: every node and its topics move under it "
        "(/left/bam/joint_states), so several devices share a ROS domain (empty: the root, "
        "/bam/...)",
    ),
    Argument(
        "autostart",
        "true",
        "configure and activate the managed driver (lifecycle events); false: it waits "
        "unconfigured for `ros2 lifecycle set`",
    ),
    Argument(
        "rviz",
        "false",
        "also start RViz with bam_description's config (if rviz2 is installed)",
    ),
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
    can_interface: str = ""
    can_channel_main: str = ""
    can_channel_ft: str = ""
    can_map: Path | None = None
    namespace: str = "/"
    autostart: bool = True
    rviz: bool = False

    def driver_parameters(self) -> dict[str, object]:
        """What the launch files give the driver beyond its params file: ``backend``,
        ``lockstep``, ``seed`` and the CAN arguments that were given (``autostart``: the
        launch file's, which drives the lifecycle itself)."""
        params: dict[str, object] = {
            "backend": self.backend,
            "lockstep": self.lockstep,
            "seed": self.seed,
        }
        for name, value in (
            ("can_interface", self.can_interface),
            ("can_channel_main", self.can_channel_main),
            ("can_channel_ft", self.can_channel_ft),
        ):
            if value:
                params[name] = value
        if self.can_map is not None:
            params["can_map"] = str(self.can_map)
        return params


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


def _given_file(name: str, raw: str) -> Path | None:
    if not raw:
        return None
    path = Path(raw).expanduser()
    if not path.is_file():
        raise ValueError(f"launch argument {name}:={raw!r}: no such file")
    return path.resolve()


def _params_file(name: str, raw: str, default_file: str) -> Path:
    return _given_file(name, raw) or config_file(default_file)


def _can_interface(raw: str) -> str:
    if not raw:
        return ""
    from bam_driver.can.buses import known_interfaces

    known = known_interfaces()
    if raw not in known:
        raise ValueError(
            f"launch argument can_interface:={raw!r}: not a python-can interface "
            f"(known: {', '.join(known)})"
        )
    return raw


def _can_channel(name: str, raw: str) -> str:
    if raw != raw.strip() or any(c.isspace() for c in raw):
        raise ValueError(f"launch argument {name}:={raw!r}: a channel has no spaces")
    if raw.startswith("socketcand://"):
        from bam_driver.can.buses import expand_channel

        try:
            expand_channel({"channel": raw})
        except ValueError as exc:
            raise ValueError(f"launch argument {name}:={raw!r}: {exc}") from None
    return raw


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
    backend = _choice("backend", v["backend"], BACKENDS)
    given = [n for n in CAN_ARGUMENTS if v[n]]
    if given and backend != "can":
        raise ValueError(
            f"launch argument {given[0]}:={v[given[0]]!r}: only with backend:=can "
            f"(backend:={backend} has no CAN bus)"
        )
    return LaunchSettings(
        backend=backend,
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
        can_interface=_can_interface(v["can_interface"]),
        can_channel_main=_can_channel("can_channel_main", v["can_channel_main"]),
        can_channel_ft=_can_channel("can_channel_ft", v["can_channel_ft"]),
        can_map=_given_file("can_map", v["can_map"]),
        namespace=_namespace(v["namespace"]),
        autostart=_bool("autostart", v["autostart"]),
        rviz=_bool("rviz", v["rviz"]),
    )


def _namespace(raw: str) -> str:
    try:
        return namespace_of(raw)
    except ContractError as exc:
        raise ValueError(f"launch argument namespace:={raw!r}: {exc}") from None
