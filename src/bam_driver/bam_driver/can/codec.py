"""Pack and unpack the frames of the map (no ROS import): physical values ↔ payload bytes.

``raw = round((physical − offset) / scale)``; ``physical = raw · scale + offset``. Integer raw
values are clamped to the type's limits when encoding only if the physical value is inside the
field's range (so the range check happens first and is the only source of errors).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence

from bam_driver.can.frame_map import TYPES, FrameSpec

__all__ = ["CodecError", "FrameCodec", "LengthError"]


class CodecError(ValueError):
    """A value cannot be encoded (outside its field's range, not finite) or decoded."""


class LengthError(CodecError):
    """The payload's actual length (``len(data)``, never the dlc) differs from the map."""


class FrameCodec:
    """Encoder/decoder of one :class:`FrameSpec` (struct precompiled)."""

    __slots__ = ("_ints", "_lims", "_names", "_offsets", "_ranges", "_scales", "_st", "spec")

    def __init__(self, spec: FrameSpec) -> None:
        self.spec = spec
        self._st = struct.Struct(spec.struct_format)
        self._names = [f.name for f in spec.fields]
        self._scales = [f.scale for f in spec.fields]
        self._offsets = [f.offset for f in spec.fields]
        self._ints = [f.type != "f32" for f in spec.fields]
        self._lims = [(TYPES[f.type][2], TYPES[f.type][3]) for f in spec.fields]
        self._ranges = [f.range for f in spec.fields]

    @property
    def names(self) -> list[str]:
        """Field names in payload order."""
        return list(self._names)

    def encode(self, values: Sequence[float] | Mapping[str, float]) -> bytes:
        """Payload from physical values (sequence in field order, or a mapping by name).

        Raises :class:`CodecError` for a missing, non-finite or out-of-range value."""
        if isinstance(values, Mapping):
            try:
                values = [values[n] for n in self._names]
            except KeyError as exc:
                raise CodecError(f"{self.spec.name}: missing field {exc}") from None
        if len(values) != len(self._names):
            raise CodecError(
                f"{self.spec.name}: {len(values)} values for {len(self._names)} fields"
            )
        raw: list[float | int] = []
        for i, v in enumerate(values):
            v = float(v)
            if v != v or v in (float("inf"), float("-inf")):
                raise CodecError(f"{self.spec.name}.{self._names[i]}: not finite ({v})")
            rng = self._ranges[i]
            if rng is not None and not rng[0] - 1e-12 <= v <= rng[1] + 1e-12:
                raise CodecError(f"{self.spec.name}.{self._names[i]} = {v} outside {rng}")
            r = (v - self._offsets[i]) / self._scales[i]
            if self._ints[i]:
                lo, hi = self._lims[i]
                ri = round(r)
                if not lo <= ri <= hi:
                    raise CodecError(
                        f"{self.spec.name}.{self._names[i]} = {v} does not fit its raw type"
                    )
                raw.append(ri)
            else:
                raw.append(r)
        return self._st.pack(*raw)

    def encode_raw(self, raw: Sequence[int | float]) -> bytes:
        """Payload from raw integers (sequence numbers, counts, bit words); struct checks widths."""
        try:
            return self._st.pack(*raw)
        except struct.error as exc:
            raise CodecError(f"{self.spec.name}: {exc}") from None

    def decode_raw(self, data: bytes | bytearray) -> tuple[int | float, ...]:
        """Raw field values; :class:`LengthError` when ``len(data)`` differs from the map."""
        if len(data) != self.spec.length:
            raise LengthError(
                f"{self.spec.name} (0x{self.spec.id:03X}): {len(data)} data bytes, "
                f"the map says {self.spec.length}"
            )
        return self._st.unpack(bytes(data))

    def decode(self, data: bytes | bytearray) -> list[float]:
        """Physical values in field order (no range check: see :meth:`out_of_range`)."""
        raw = self.decode_raw(data)
        return [r * s + o for r, s, o in zip(raw, self._scales, self._offsets, strict=True)]

    def decode_dict(self, data: bytes | bytearray) -> dict[str, float]:
        """Physical values by field name."""
        return dict(zip(self._names, self.decode(data), strict=True))

    def out_of_range(self, values: Sequence[float]) -> list[str]:
        """Names of the value-role fields whose physical value lies outside their range."""
        bad = []
        for f, v in zip(self.spec.fields, values, strict=True):
            if (
                f.role == "value"
                and f.range is not None
                and not (f.range[0] - 1e-9 <= v <= f.range[1] + 1e-9)
            ):
                bad.append(f"{f.name}={v:g} {f.unit} outside [{f.range[0]:g}, {f.range[1]:g}]")
        return bad

    def safe_values(self) -> list[float]:
        """The safe value of every field (0 where none is configured)."""
        return [f.safe if f.safe is not None else 0.0 for f in self.spec.fields]
