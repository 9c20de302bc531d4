"""Codec round-trips for every frame of the map; length and range errors."""

from __future__ import annotations

import numpy as np
import pytest
from can_rig import CAN_MAP

from bam_driver.can.codec import CodecError, FrameCodec, LengthError
from bam_driver.can.frame_map import TYPES, load_can_map

CMAP = load_can_map(CAN_MAP)


@pytest.mark.parametrize("name", sorted(CMAP.frames))
def test_round_trip(name: str) -> None:
    spec = CMAP.frames[name]
    codec = FrameCodec(spec)
    rng = np.random.default_rng(len(name))
    for _ in range(200):
        vals = []
        for f in spec.fields:
            lo, hi = (
                f.range
                if f.range is not None
                else (TYPES[f.type][2] * f.scale + f.offset, TYPES[f.type][3] * f.scale + f.offset)
            )
            vals.append(float(rng.uniform(lo, hi)) if lo != hi else lo)
        data = codec.encode(vals)
        assert len(data) == spec.length
        back = codec.decode(data)
        for f, v, b in zip(spec.fields, vals, back, strict=True):
            tol = abs(f.scale) / 2 + 1e-9 if f.type != "f32" else 1e-6 * max(1.0, abs(v))
            assert abs(b - v) <= tol, (f.name, v, b)
        assert codec.encode(back) == data  # decoded values re-encode to the same bytes
    raw = codec.decode_raw(codec.encode(codec.safe_values()))
    assert codec.encode_raw(raw) == codec.encode(codec.safe_values())


@pytest.mark.parametrize("name", sorted(CMAP.frames))
def test_wrong_length_is_detected_by_actual_length(name: str) -> None:
    spec = CMAP.frames[name]
    codec = FrameCodec(spec)
    for n in (spec.length - 1, spec.length + 1):
        if 0 <= n <= 8:
            with pytest.raises(LengthError):
                codec.decode(bytes(n))


def test_out_of_range_and_non_finite_are_refused() -> None:
    c = FrameCodec(CMAP.frame("brake_cmd"))
    with pytest.raises(CodecError, match="outside"):
        c.encode([0.6, 0.0, 0.0, 1])
    with pytest.raises(CodecError, match="not finite"):
        c.encode([float("nan"), 0.0, 0.0, 1])
    t = FrameCodec(CMAP.frame("motor_tpdo1"))
    assert t.out_of_range(t.decode(t.encode_raw([0x27, 4000])))  # 0.28 N*m > 0.2


def test_ati_reply_is_big_endian() -> None:
    c = FrameCodec(CMAP.frame("ati_reply0"))
    assert c.encode_raw([0, 1, -1, 0x1234]) == bytes([0, 0, 0, 1, 0xFF, 0xFF, 0x12, 0x34])
