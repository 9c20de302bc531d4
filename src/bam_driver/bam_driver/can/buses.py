"""Opening the CAN buses of the frame map (no ROS import): python-can buses by name, with the
reason in one line when one cannot be opened.

- :func:`default_bus_factory`: ``can.Bus(**kwargs)`` of a channel of the map's ``channels``
  (after :func:`expand_channel`: a ``socketcand://HOST:PORT/CHANNEL`` channel string);
- :func:`override_bus_factory`: the same with the driver node's overrides (``can_interface``,
  ``can_channel_main`` / ``can_channel_ft``);
- :func:`open_buses`: one bus per channel of the map, all or none (:class:`CanBusError` names
  the channel that failed, its interface and channel, why, and a hint for the usual errnos);
- :func:`known_interfaces`: what a ``can_interface`` setting may name.
"""

from __future__ import annotations

import errno
from collections.abc import Callable, Mapping
from typing import Any

import can

from bam_driver.can.frame_map import CanMap
from bam_msgs_py.names import StartupError

__all__ = [
    "CAN_ERR_BUSOFF",
    "BusFactory",
    "CanBusError",
    "default_bus_factory",
    "expand_channel",
    "known_interfaces",
    "open_buses",
    "override_bus_factory",
]

BusFactory = Callable[[str, Mapping[str, Any]], can.BusABC]
"""``factory(channel_name, bus_kwargs) -> can.BusABC`` (kwargs from the map's ``channels``)."""

CAN_ERR_BUSOFF = 0x040
"""Linux SocketCAN error class bit "bus off" in an error frame's id (linux/can/error.h)."""


_BUS_HINTS = {
    errno.EAFNOSUPPORT: "no SocketCAN here: this kernel (modprobe can_raw) or network namespace "
    "(a loopback-only one has no CAN device) cannot open CAN sockets",
    errno.ENODEV: "no such CAN interface: see `ip -details link show`, bring it up with "
    "`ip link set can0 up type can bitrate 1000000`",
    errno.ENETDOWN: "the CAN interface is down: `ip link set can0 up type can bitrate 1000000`",
    errno.ECONNREFUSED: "nothing listens there (is sim_firmware running, in the same network "
    "namespace?)",
}


class CanBusError(StartupError):
    """A CAN channel of the map that cannot be opened (:func:`open_buses`): the channel, its
    interface and channel string, and why, in one line. The driver cannot start
    without its buses: no frame, not even the safe one, can reach the device, whose own
    watchdogs hold it (brake board to 0 A, the drive faulted)."""

    def __init__(self, name: str, kwargs: Mapping[str, Any], exc: BaseException) -> None:
        code = getattr(exc, "errno", None)
        reason = " ".join(str(exc).split()) or type(exc).__name__
        hint = _BUS_HINTS.get(code) if isinstance(code, int) else None
        where = f"interface {kwargs.get('interface')!s}, channel {kwargs.get('channel')!s}"
        super().__init__(
            f"cannot open CAN channel {name} ({where}): {reason}" + (f"; {hint}" if hint else "")
        )
        self.channel = name


def known_interfaces() -> tuple[str, ...]:
    """The python-can interface names of this installation (``can.interfaces.VALID_INTERFACES``),
    sorted: what a ``can_interface`` setting may name."""
    return tuple(sorted(can.interfaces.VALID_INTERFACES))


def default_bus_factory(name: str, kwargs: Mapping[str, Any]) -> can.BusABC:
    """``can.Bus(**kwargs)`` after :func:`expand_channel`; ``bitrate`` is dropped for
    ``virtual``/``remote``/``socketcand`` (no bit timing on those)."""
    kw = expand_channel(kwargs)
    if kw.get("interface") in ("virtual", "remote", "socketcand"):
        kw.pop("bitrate", None)
    return can.Bus(**kw)


def expand_channel(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Bus kwargs with a ``socketcand://HOST:PORT/CHANNEL`` channel expanded into python-can's
    socketcand kwargs (``interface=socketcand, host, port, channel``), so one channel string
    (the driver's ``can_channel_*`` parameters) can name a socketcand server, e.g.
    ``sim_firmware --transport socketcand`` on 127.0.0.1. Other channels are left as they are."""
    kw = dict(kwargs)
    ch = kw.get("channel")
    if isinstance(ch, str) and ch.startswith("socketcand://"):
        from urllib.parse import urlsplit

        url = urlsplit(ch)
        if not url.hostname or url.port is None or not url.path.strip("/"):
            raise ValueError(f"channel {ch!r}: expected socketcand://HOST:PORT/CHANNEL")
        kw.update(
            interface="socketcand", host=url.hostname, port=url.port, channel=url.path.strip("/")
        )
    return kw


def open_buses(cmap: CanMap, factory: BusFactory) -> dict[str, can.BusABC]:
    """One bus per channel of ``cmap``, ``factory(name, kwargs)`` each. A channel that cannot be
    opened raises :class:`CanBusError` (the factory's own, or one made of its exception), after
    closing the ones already open."""
    buses: dict[str, can.BusABC] = {}
    name: str = ""
    kwargs: Mapping[str, Any] = {}
    try:
        for name, spec in cmap.channels.items():
            kwargs = spec.kwargs
            buses[name] = factory(name, kwargs)
    except Exception as exc:  # python-can: OSError, CanError, ImportError, ValueError, ...
        for b in buses.values():
            b.shutdown()
        if isinstance(exc, CanBusError):
            raise
        raise CanBusError(name, kwargs, exc) from exc
    return buses


def override_bus_factory(
    interface: str, channels: Mapping[str, str], log: Callable[[str], None] | None = None
) -> BusFactory:
    """:func:`default_bus_factory` with the driver node's overrides: ``interface`` (if not '')
    for every channel, ``channels[name]`` (if not '') as that channel's channel string (a
    ``socketcand://`` one selects the socketcand interface). ``log`` receives one line per bus
    opened; a bus that cannot be opened raises :class:`CanBusError` named with the overrides."""

    def factory(name: str, kwargs: Mapping[str, Any]) -> can.BusABC:
        kw = dict(kwargs)
        if interface:
            kw["interface"] = interface
        if channels.get(name):
            kw["channel"] = channels[name]
            if kw["channel"].startswith("socketcand://"):
                kw["interface"] = "socketcand"
        if log is not None:
            log(f"CAN channel {name}: {kw}")
        try:
            return default_bus_factory(name, kw)
        except Exception as exc:  # named with the node's overrides, not the map's values
            raise CanBusError(name, kw, exc) from exc

    return factory
