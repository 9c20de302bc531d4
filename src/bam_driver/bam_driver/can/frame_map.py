"""The CAN frame map (``config/can_map.yaml``): typed, validated on load (no ROS import).

Every frame the host and the devices exchange is described once: id, channel, direction (``tx``
host → device, ``rx`` device → host), data length, byte order, fields (type, scale, offset, unit,
physical range, safe value, role), period and maximum age in control cycles. The codec
(:mod:`bam_driver.can.codec`), the devices, the backend and the simulated firmware all read this
one map, so the simulated firmware speaks exactly the frames the real one must.

Load checks (each raises :class:`CanMapError` naming the frame/field):

- ids are legal 11-bit identifiers (0 … 0x7FF); (channel, id, direction, length) unique;
- the field widths add up to the frame length; types are known; byte order little/big;
- ranges are representable by the raw type through the scaling; safe values lie in the ranges;
- a non-CANopen frame must not use a CANopen COB-ID of a node in use (NMT 0x000, SYNC 0x080,
  TIME 0x100, EMCY 0x080+n, TPDO1-4 0x180/0x280/0x380/0x480+n, RPDO1-4 0x200/0x300/0x400/0x500+n,
  SDO 0x580/0x600+n, heartbeat 0x700+n; CiA 301 predefined connection set), and a CANopen
  frame must use one of them;
- the estimated worst-case bus load at ``rate_hz`` is at most ``max_bus_load`` per channel.

Bus-load estimate. Classic CAN, 11-bit identifier, n data bytes, worst-case bit stuffing
(Davis, Burns, Bril & Lukkien 2007, "CAN schedulability analysis: refuted, revisited and
revised", eq. 1 with g = 34): ``bits(n) = 8n + 47 + ⌊(34 + 8n − 1) / 4⌋`` including the 3-bit
interframe space; 55 bits for n = 0, 135 bits for n = 8. Load of a channel =
Σ_frames bits(n) · rate_hz / period_cycles / bitrate; event-driven frames (period 0, e.g. EMCY)
and start-up frames (``startup: true``: the SDO configuration and the ATI calibration reads,
exchanged once before the first cycle; they must have period 0) are excluded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from bam_msgs_py.settings import SettingsError, load_yaml

__all__ = [
    "CanMap",
    "CanMapError",
    "ChannelSpec",
    "FieldSpec",
    "FrameSpec",
    "bus_load",
    "canopen_cob_ids",
    "frame_bits_worst_case",
    "load_can_map",
    "parse_can_map",
]

TYPES: dict[str, tuple[str, int, float, float]] = {
    # name: (struct code, bytes, raw min, raw max)
    "u8": ("B", 1, 0, 0xFF),
    "i8": ("b", 1, -0x80, 0x7F),
    "u16": ("H", 2, 0, 0xFFFF),
    "i16": ("h", 2, -0x8000, 0x7FFF),
    "u32": ("I", 4, 0, 0xFFFFFFFF),
    "i32": ("i", 4, -0x80000000, 0x7FFFFFFF),
    "f32": ("f", 4, -3.4e38, 3.4e38),
}
Role = Literal["value", "sequence", "status"]


class CanMapError(SettingsError):
    """The frame map is not acceptable; the message names the frame and field."""


@dataclass(frozen=True)
class FieldSpec:
    """One field: physical = raw · scale + offset (unit ``unit``), allowed physical ``range``,
    ``safe`` value (tx frames: what the safe command sends), ``role`` (value / sequence / status),
    ``od`` the CANopen object index it maps (0 = none)."""

    name: str
    type: str
    scale: float = 1.0
    offset: float = 0.0
    unit: str = ""
    range: tuple[float, float] | None = None
    safe: float | None = None
    role: Role = "value"
    od: int = 0

    @property
    def size(self) -> int:
        """Width in bytes."""
        return TYPES[self.type][1]


@dataclass(frozen=True)
class FrameSpec:
    """One frame of the map (module docstring)."""

    name: str
    id: int
    channel: str
    direction: Literal["tx", "rx"]
    length: int
    fields: tuple[FieldSpec, ...]
    byte_order: Literal["little", "big"] = "little"
    period_cycles: int = 1
    max_age_cycles: int = 0
    canopen: bool = False
    startup: bool = False
    """Exchanged only during start-up (before the first cycle), never cyclic."""

    @property
    def struct_format(self) -> str:
        """``struct`` format of the payload (byte order prefix + one code per field)."""
        return ("<" if self.byte_order == "little" else ">") + "".join(
            TYPES[f.type][0] for f in self.fields
        )

    @property
    def key(self) -> tuple[str, int, str, int]:
        """(channel, id, direction, length): unique in a map."""
        return (self.channel, self.id, self.direction, self.length)


@dataclass(frozen=True)
class ChannelSpec:
    """One python-can bus: ``kwargs`` go to ``can.Bus(**kwargs)`` (interface, channel, bitrate…)."""

    name: str
    kwargs: Mapping[str, Any]

    @property
    def bitrate_bps(self) -> int:
        """Nominal bit rate (bit/s), default 1 Mbit/s."""
        return int(self.kwargs.get("bitrate", 1_000_000))


@dataclass(frozen=True)
class CanMap:
    """The validated map: channels, frames (by name), devices section, fault limits."""

    rate_hz: float
    max_bus_load: float
    canopen_node_ids: tuple[int, ...]
    channels: Mapping[str, ChannelSpec]
    frames: Mapping[str, FrameSpec]
    devices: Mapping[str, Any] = field(default_factory=dict)
    faults: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    def frame(self, name: str) -> FrameSpec:
        """The frame called ``name`` (KeyError names the known frames)."""
        try:
            return self.frames[name]
        except KeyError:
            raise KeyError(f"no frame {name!r} in the map (known: {sorted(self.frames)})") from None

    def bus_loads(self) -> dict[str, float]:
        """Estimated worst-case load per channel (fraction of the bit rate)."""
        return {c: bus_load(self, c) for c in self.channels}


def frame_bits_worst_case(n_bytes: int) -> int:
    """Worst-case bits on the wire of a classic CAN frame with an 11-bit id and ``n_bytes`` data
    bytes, stuffing and 3-bit interframe space included (module docstring)."""
    return 8 * n_bytes + 47 + (34 + 8 * n_bytes - 1) // 4


def bus_load(cmap: CanMap, channel: str) -> float:
    """Estimated worst-case load of ``channel`` at ``cmap.rate_hz`` (fraction, 1.0 = full)."""
    bits_per_s = sum(
        frame_bits_worst_case(f.length) * cmap.rate_hz / f.period_cycles
        for f in cmap.frames.values()
        if f.channel == channel and f.period_cycles > 0 and not f.startup
    )
    return bits_per_s / cmap.channels[channel].bitrate_bps


def canopen_cob_ids(node_ids: tuple[int, ...] | list[int]) -> dict[int, str]:
    """COB-IDs of the CiA 301 predefined connection set for ``node_ids`` (id → description)."""
    out = {0x000: "NMT", 0x080: "SYNC", 0x100: "TIME"}
    funcs = {
        0x080: "EMCY",
        0x180: "TPDO1",
        0x200: "RPDO1",
        0x280: "TPDO2",
        0x300: "RPDO2",
        0x380: "TPDO3",
        0x400: "RPDO3",
        0x480: "TPDO4",
        0x500: "RPDO4",
        0x580: "SDO tx",
        0x600: "SDO rx",
        0x700: "heartbeat",
    }
    for n in node_ids:
        for base, what in funcs.items():
            out[base + n] = f"{what} of node {n}"
    return out


# --------------------------------------------------------------------------- loading
def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise CanMapError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _int(v: Any, where: str, lo: int = 0, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
        raise CanMapError(f"{where}: expected an integer in [{lo}, {hi}], got {v!r}")
    return v


_FIELD_KEYS = {"name", "type", "scale", "offset", "unit", "range", "safe", "role", "od"}
_FRAME_KEYS = {
    "name",
    "id",
    "channel",
    "direction",
    "length",
    "fields",
    "byte_order",
    "period_cycles",
    "max_age_cycles",
    "canopen",
    "startup",
}


def _field(d: Any, where: str) -> FieldSpec:
    if not isinstance(d, Mapping):
        raise CanMapError(f"{where}: a field must be a mapping, got {d!r}")
    unknown = set(d) - _FIELD_KEYS
    if unknown:
        raise CanMapError(f"{where}: unknown key(s) {sorted(unknown)}")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise CanMapError(f"{where}: field needs a name")
    where = f"{where} ({name})"
    typ = d.get("type")
    if typ not in TYPES:
        raise CanMapError(f"{where}: type must be one of {sorted(TYPES)}, got {typ!r}")
    scale = _num(d.get("scale", 1.0), f"{where}.scale")
    if scale == 0.0:
        raise CanMapError(f"{where}.scale: must not be 0")
    offset = _num(d.get("offset", 0.0), f"{where}.offset")
    lo_raw, hi_raw = TYPES[typ][2], TYPES[typ][3]
    rep = sorted((lo_raw * scale + offset, hi_raw * scale + offset))
    rng = d.get("range")
    if rng is not None:
        if not (isinstance(rng, list | tuple) and len(rng) == 2):
            raise CanMapError(f"{where}.range: expected [lo, hi], got {rng!r}")
        rng = (_num(rng[0], f"{where}.range"), _num(rng[1], f"{where}.range"))
        if rng[0] > rng[1]:
            raise CanMapError(f"{where}.range: lo > hi: {rng}")
        tol = abs(scale) * 1e-6
        if rng[0] < rep[0] - tol or rng[1] > rep[1] + tol:
            raise CanMapError(
                f"{where}.range {rng} is not representable by {typ} with scale "
                f"{scale}, offset {offset} (representable {rep})"
            )
    safe = d.get("safe")
    if safe is not None:
        safe = _num(safe, f"{where}.safe")
        lo, hi = rng if rng is not None else rep
        if not lo <= safe <= hi:
            raise CanMapError(f"{where}: safe value {safe} outside the range [{lo}, {hi}]")
    role = d.get("role", "value")
    if role not in ("value", "sequence", "status"):
        raise CanMapError(f"{where}.role: must be value, sequence or status, got {role!r}")
    od = _int(d.get("od", 0), f"{where}.od", 0, 0xFFFF)
    return FieldSpec(name, typ, scale, offset, str(d.get("unit", "")), rng, safe, role, od)


def _frame(d: Any, i: int, channels: Mapping[str, ChannelSpec]) -> FrameSpec:
    where = f"frames[{i}]"
    if not isinstance(d, Mapping):
        raise CanMapError(f"{where}: a frame must be a mapping")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise CanMapError(f"{where}: frame needs a name")
    where = f"frame '{name}'"
    unknown = set(d) - _FRAME_KEYS
    if unknown:
        raise CanMapError(f"{where}: unknown key(s) {sorted(unknown)}")
    fid = d.get("id")
    if isinstance(fid, bool) or not isinstance(fid, int) or not 0 <= fid <= 0x7FF:
        raise CanMapError(f"{where}: id {fid!r} is not a legal 11-bit identifier (0..0x7FF)")
    ch = d.get("channel")
    if not isinstance(ch, str) or ch not in channels:
        raise CanMapError(f"{where}: channel {ch!r} is not one of {sorted(channels)}")
    direction = d.get("direction")
    if direction not in ("tx", "rx"):
        raise CanMapError(f"{where}: direction must be tx or rx, got {direction!r}")
    length = _int(d.get("length"), f"{where}.length", 0, 8)
    order = d.get("byte_order", "little")
    if order not in ("little", "big"):
        raise CanMapError(f"{where}: byte_order must be little or big, got {order!r}")
    raw_fields = d.get("fields", [])
    if not isinstance(raw_fields, list):
        raise CanMapError(f"{where}: fields must be a list")
    fields = tuple(_field(f, f"{where} field {j}") for j, f in enumerate(raw_fields))
    names = [f.name for f in fields]
    if len(set(names)) != len(names):
        raise CanMapError(f"{where}: duplicate field names {names}")
    width = sum(f.size for f in fields)
    if width != length:
        raise CanMapError(f"{where}: field widths add up to {width} bytes, length is {length}")
    period = _int(d.get("period_cycles", 1), f"{where}.period_cycles", 0)
    max_age = _int(d.get("max_age_cycles", 0), f"{where}.max_age_cycles", 0)
    canopen = d.get("canopen", False)
    if not isinstance(canopen, bool):
        raise CanMapError(f"{where}.canopen: expected true/false")
    startup = d.get("startup", False)
    if not isinstance(startup, bool):
        raise CanMapError(f"{where}.startup: expected true/false")
    if startup and (period != 0 or max_age != 0):
        raise CanMapError(
            f"{where}: a start-up frame is not cyclic: period_cycles and max_age_cycles must be 0"
        )
    return FrameSpec(
        name, fid, ch, direction, length, fields, order, period, max_age, canopen, startup
    )


def parse_can_map(doc: Mapping[str, Any], source: str = "") -> CanMap:
    """A validated :class:`CanMap` from the parsed YAML document (module docstring)."""
    known = {
        "rate_hz",
        "max_bus_load",
        "canopen_node_ids",
        "channels",
        "frames",
        "devices",
        "faults",
    }
    unknown = set(doc) - known
    if unknown:
        raise CanMapError(f"unknown top-level key(s) {sorted(unknown)} (known: {sorted(known)})")
    rate = _num(doc.get("rate_hz", 1000.0), "rate_hz")
    max_load = _num(doc.get("max_bus_load", 0.6), "max_bus_load")
    if not (rate > 0 and 0 < max_load <= 1):
        raise CanMapError("rate_hz must be > 0 and max_bus_load in (0, 1]")
    nodes = doc.get("canopen_node_ids", [])
    if not isinstance(nodes, list):
        raise CanMapError("canopen_node_ids: expected a list")
    node_ids = tuple(_int(n, "canopen_node_ids", 1, 127) for n in nodes)
    raw_ch = doc.get("channels")
    if not isinstance(raw_ch, Mapping) or not raw_ch:
        raise CanMapError("channels: expected a non-empty mapping name -> python-can Bus kwargs")
    channels: dict[str, ChannelSpec] = {}
    for cname, kw in raw_ch.items():
        if not isinstance(kw, Mapping) or "interface" not in kw:
            raise CanMapError(f"channel '{cname}': expected a mapping with 'interface'")
        channels[str(cname)] = ChannelSpec(str(cname), dict(kw))
    raw_frames = doc.get("frames")
    if not isinstance(raw_frames, list) or not raw_frames:
        raise CanMapError("frames: expected a non-empty list")
    frames: dict[str, FrameSpec] = {}
    keys: dict[tuple[str, int, str, int], str] = {}
    cob = canopen_cob_ids(node_ids)
    for i, fd in enumerate(raw_frames):
        f = _frame(fd, i, channels)
        if f.name in frames:
            raise CanMapError(f"frame '{f.name}': name used twice")
        if f.key in keys:
            raise CanMapError(
                f"frame '{f.name}': (channel, id, direction, length) = "
                f"({f.channel}, 0x{f.id:03X}, {f.direction}, {f.length}) is already "
                f"used by frame '{keys[f.key]}'"
            )
        if f.canopen and f.id not in cob:
            raise CanMapError(
                f"frame '{f.name}': marked canopen but 0x{f.id:03X} is not a COB-ID "
                f"of the nodes in use {list(node_ids)}"
            )
        if not f.canopen and f.id in cob:
            raise CanMapError(
                f"frame '{f.name}': id 0x{f.id:03X} collides with the CANopen COB-ID {cob[f.id]}"
            )
        keys[f.key] = f.name
        frames[f.name] = f
    cmap = CanMap(
        rate,
        max_load,
        node_ids,
        channels,
        frames,
        dict(doc.get("devices") or {}),
        dict(doc.get("faults") or {}),
        source,
    )
    for ch in channels:
        load = bus_load(cmap, ch)
        if load > max_load:
            raise CanMapError(
                f"channel '{ch}': estimated worst-case bus load {100 * load:.1f} % "
                f"at {rate:g} Hz exceeds {100 * max_load:.0f} %"
            )
    return cmap


def load_can_map(path: str | Path | None = None) -> CanMap:
    """The validated map from ``path`` (default ``config/can_map.yaml``); errors name the file."""
    if path is None:
        from bam_msgs_py.config import config_file

        path = config_file("can_map.yaml")
    try:
        return parse_can_map(load_yaml(path), str(path))
    except CanMapError as exc:
        raise CanMapError(f"{path}: {exc}") from exc
