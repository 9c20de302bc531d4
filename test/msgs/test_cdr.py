"""bam_msgs_py.cdr against rclpy's own serialization, byte for byte.

Random messages (hypothesis) of the two stream types, any frame id, names and sequence lengths:
our encoding equals ``rclpy.serialization.serialize_message`` on every byte that carries a value
(Fast-CDR leaves its padding bytes uninitialised, and ``serialize_message`` returns a buffer
of its size estimate, longer than the message after empty sequences: :func:`same_cdr`; what
goes on the wire has the message's own length), rclpy deserializes our bytes to the message
(so it ends where ours ends), our decoding of rclpy's bytes gives the message back,
and the fixed layouts of the 1 kHz streams pack and unpack the same bytes. Bad bytes are a
CdrError, never a crash or a wrong value."""

from __future__ import annotations

import math
import struct

import pytest
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from bam_msgs_py import convert
from bam_msgs_py.cdr import (
    CdrError,
    JointStateFields,
    JointStateLayout,
    WrenchFields,
    WrenchLayout,
    decode_joint_state,
    decode_wrench,
    encode_joint_state,
    encode_wrench,
)
from bam_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, FT_FRAME, JOINT_NAMES, ContractError

pytestmark = pytest.mark.ros  # rclpy's serialization is the reference

NS = 1_000_000_000
stamps = st.integers(0, (2**31 - 1) * NS + NS - 1)
texts = st.text(
    st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=12
)
floats = st.floats(allow_nan=False, width=64)  # NaN != NaN: compared bitwise below instead
seqs = st.lists(floats, max_size=6).map(tuple)


def _align(pos: int, n: int) -> int:
    return pos + (-(pos - 4) % n)  # CDR alignment counts from the end of the 4-byte header


def padding(f: JointStateFields | WrenchFields) -> set[int]:
    """Offsets of the padding bytes of ``f``'s CDR (an independent walk of the CDR rules)."""
    pad: set[int] = set()
    pos = 4 + 8  # header, stamp

    def string(text: str) -> None:
        nonlocal pos
        start = _align(pos, 4)
        pad.update(range(pos, start))
        pos = start + 4 + len(text.encode()) + 1

    def align(n: int) -> None:
        nonlocal pos
        start = _align(pos, n)
        pad.update(range(pos, start))
        pos = start

    string(f.frame_id)
    if isinstance(f, WrenchFields):
        align(8)
        return pad
    align(4)
    pos += 4
    for name in f.name:
        string(name)
    for seq in (f.position, f.velocity, f.effort):
        align(4)
        pos += 4
        if seq:
            align(8)
            pos += 8 * len(seq)
    return pad


def same_cdr(ours: bytes, theirs: bytes, f: JointStateFields | WrenchFields) -> bool:
    """Equal on every byte but the padding; theirs may go on past the message."""
    if len(theirs) < len(ours):
        return False
    pad = padding(f)
    return all(ours[i] == theirs[i] or i in pad for i in range(len(ours)))


def joint_state_msg(f: JointStateFields) -> JointState:
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(f.stamp_ns, NS)
    m.header.frame_id = f.frame_id
    m.name = list(f.name)
    m.position, m.velocity, m.effort = list(f.position), list(f.velocity), list(f.effort)
    return m


def wrench_msg(f: WrenchFields) -> WrenchStamped:
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(f.stamp_ns, NS)
    m.header.frame_id = f.frame_id
    w = m.wrench
    w.force.x, w.force.y, w.force.z = f.force
    w.torque.x, w.torque.y, w.torque.z = f.torque
    return m


joint_states = st.builds(
    JointStateFields, stamps, texts, st.lists(texts, max_size=5).map(tuple), seqs, seqs, seqs
)
wrenches = st.builds(
    WrenchFields,
    stamps,
    texts,
    st.tuples(floats, floats, floats),
    st.tuples(floats, floats, floats),
)


@settings(max_examples=300, deadline=None)
@given(joint_states)
def test_joint_state_bytes_equal_rclpys(f):
    ours = encode_joint_state(f)
    theirs = serialize_message(joint_state_msg(f))
    assert same_cdr(ours, theirs, f)
    assert all(ours[i] == 0 for i in padding(f))  # we write zeros
    assert decode_joint_state(ours) == f
    assert decode_joint_state(theirs) == f
    back = deserialize_message(ours, JointState)
    assert (back.header.stamp.sec * NS + back.header.stamp.nanosec, back.header.frame_id) == (
        f.stamp_ns,
        f.frame_id,
    )
    assert tuple(back.name) == f.name and tuple(back.position) == f.position
    assert tuple(back.velocity) == f.velocity and tuple(back.effort) == f.effort


@settings(max_examples=300, deadline=None)
@given(wrenches)
def test_wrench_bytes_equal_rclpys(f):
    ours = encode_wrench(f)
    theirs = serialize_message(wrench_msg(f))
    assert same_cdr(ours, theirs, f)
    assert decode_wrench(ours) == f and decode_wrench(theirs) == f
    back = deserialize_message(ours, WrenchStamped)
    w = back.wrench
    assert back.header.frame_id == f.frame_id
    assert (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z) == (
        *f.force,
        *f.torque,
    )


@settings(max_examples=200, deadline=None)
@given(stamps, st.tuples(floats, floats, floats), st.tuples(floats, floats, floats))
def test_the_stream_layouts_pack_and_unpack_rclpys_bytes(stamp, a, b):
    js = JointStateLayout(BASE_FRAME, JOINT_NAMES, 3, 3, 0)
    f = JointStateFields(stamp, BASE_FRAME, JOINT_NAMES, a, b, ())
    data, theirs = js.pack(stamp, a, b), serialize_message(joint_state_msg(f))
    assert data == encode_joint_state(f) and same_cdr(data, theirs, f)
    assert js.unpack(data) == js.unpack(theirs[: len(data)]) == (stamp, a, b, ())
    cmd = JointStateLayout("", ACTUATOR_NAMES, 0, 0, 4)
    effort = (*a, b[0])
    f = JointStateFields(stamp, "", ACTUATOR_NAMES, (), (), effort)
    data, theirs = cmd.pack(stamp, (), (), effort), serialize_message(joint_state_msg(f))
    assert data == encode_joint_state(f) and same_cdr(data, theirs, f)
    assert cmd.unpack(data) == cmd.unpack(theirs[: len(data)]) == (stamp, (), (), effort)
    for frame in (BASE_FRAME, FT_FRAME):
        wr = WrenchLayout(frame)
        f = WrenchFields(stamp, frame, a, b)
        data, theirs = wr.pack(stamp, *a, *b), serialize_message(wrench_msg(f))
        assert data == encode_wrench(f) and same_cdr(data, theirs, f)
        assert wr.unpack(data) == wr.unpack(theirs[: len(data)]) == (stamp, *a, *b)


def test_a_layout_refuses_bytes_of_any_other_layout():
    js = JointStateLayout(BASE_FRAME, JOINT_NAMES, 3, 3, 0)
    other = [
        JointStateFields(1, "other", JOINT_NAMES, (0.0,) * 3, (0.0,) * 3, ()),
        JointStateFields(1, BASE_FRAME, ("yaw", "pitch", "lineaR"), (0.0,) * 3, (0.0,) * 3, ()),
        JointStateFields(1, BASE_FRAME, JOINT_NAMES, (0.0,) * 3, (0.0,) * 3, (0.0,)),
        JointStateFields(1, BASE_FRAME, JOINT_NAMES[:2], (0.0,) * 3, (0.0,) * 3, ()),
    ]
    for f in other:
        assert js.unpack(encode_joint_state(f)) is None
    good = js.pack(5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    assert js.unpack(good[:-1]) is None and js.unpack(good + b"\x00" * 8) is None
    assert js.unpack(good + b"\x00" * 7) is not None  # a longer buffer (module docstring)
    assert WrenchLayout(FT_FRAME).unpack(WrenchLayout(BASE_FRAME).pack(1, 0, 0, 0)) is None


def test_padding_is_not_read():
    """Fast-CDR may leave any bytes in the padding: the layout and the decoder ignore them."""
    js = JointStateLayout("", ACTUATOR_NAMES, 0, 0, 4)
    data = bytearray(js.pack(7, (), (), (1.0, 2.0, 3.0, 4.0)))
    # header 4 + stamp 8 + frame (4 + 1) → padding 3 bytes at 17..19
    data[17:20] = b"\xff\xff\xff"
    assert js.unpack(bytes(data)) == (7, (), (), (1.0, 2.0, 3.0, 4.0))
    assert decode_joint_state(bytes(data)).effort == (1.0, 2.0, 3.0, 4.0)


def test_non_finite_values_pass_the_codec_bitwise():
    """The codec carries any float64 (the converters reject non-finite values, not the codec)."""
    f = WrenchFields(1, FT_FRAME, (math.nan, math.inf, -math.inf), (0.0, -0.0, 1e308))
    data = encode_wrench(f)
    assert same_cdr(data, serialize_message(wrench_msg(f)), f)
    got = decode_wrench(data)
    assert struct.pack("<6d", *got.force, *got.torque) == struct.pack("<6d", *f.force, *f.torque)


def test_big_endian_cdr_is_decoded():
    body = struct.pack(">iI", 3, 4) + struct.pack(">I", 2) + b"b\x00"
    body += b"\x00\x00"  # pad to 4
    body += struct.pack(">I", 1) + struct.pack(">I", 2) + b"j\x00" + b"\x00\x00"  # pad to 4
    body += struct.pack(">I", 1) + struct.pack(">d", 2.5)  # at 8n from the header: no pad
    body += struct.pack(">I", 0) + struct.pack(">I", 0)
    f = decode_joint_state(b"\x00\x00\x00\x00" + body)
    assert f == JointStateFields(3 * NS + 4, "b", ("j",), (2.5,), (), ())


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\x00\x01\x00",
        b"\x00\x07\x00\x00" + b"\x00" * 20,  # unknown encapsulation
        b"\x00\x01\x00\x00" + b"\x00" * 6,  # truncated stamp
        b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 1000) + b"ab",  # string past the end
        b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 2) + b"ab",  # string without NUL
        b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 2) + b"\xff\x00",  # not UTF-8
        b"\x00\x01\x00\x00" + struct.pack("<iIII", 0, 0, 1, 10**9),  # absurd name count
    ],
)
def test_bad_bytes_are_a_cdr_error(data):
    with pytest.raises(CdrError):
        decode_joint_state(data)
    with pytest.raises(CdrError):
        decode_wrench(data)


def test_values_cdr_cannot_carry_are_refused():
    with pytest.raises(CdrError, match="stamp"):
        WrenchLayout(FT_FRAME).pack(-1, 0, 0, 0)
    with pytest.raises(CdrError, match="stamp"):
        WrenchLayout(FT_FRAME).pack(2**31 * NS, 0, 0, 0)
    with pytest.raises(CdrError, match="NUL"):
        WrenchLayout("a\x00b")
    with pytest.raises(CdrError, match="lengths"):
        JointStateLayout(BASE_FRAME, JOINT_NAMES, 3, 3, 0).pack(1, (0.0,) * 2, (0.0,) * 3)
    with pytest.raises(CdrError, match="packable"):
        WrenchLayout(FT_FRAME).pack(1, "x", 0, 0)  # type: ignore[arg-type]


# ------------------------------------------------------------------ the converters of the streams

near_names = st.one_of(
    st.just(JOINT_NAMES), st.just(ACTUATOR_NAMES), st.lists(texts, max_size=5).map(tuple)
)
any_floats = st.floats(width=64)  # NaN and ±inf included: the converters must reject them
stream_seqs = st.one_of(
    st.lists(any_floats, min_size=3, max_size=3),
    st.lists(any_floats, min_size=4, max_size=4),
    st.lists(any_floats, max_size=5),
).map(tuple)
stream_joint_states = st.builds(
    JointStateFields,
    stamps,
    st.sampled_from(("", BASE_FRAME, FT_FRAME, "x")),
    near_names,
    stream_seqs,
    stream_seqs,
    st.one_of(st.just(()), stream_seqs),
)


def outcome(fn, *args):
    """("ok", value) or ("error", message) — the two converters must give the same."""
    try:
        return "ok", fn(*args)
    except ContractError as exc:
        return "error", str(exc)


def filled(fill, msg, stamp: int, args: tuple) -> bytes:
    return serialize_message(fill(msg, stamp, *args))


def bitwise(values) -> bytes:
    return struct.pack(f"<{len(values)}d", *values)


@settings(max_examples=400, deadline=None)
@given(stream_joint_states)
def test_stream_decoders_agree_with_the_message_converters(f):
    """Any JointState, however wrong, gets the same result (values or error text) from its bytes
    as from its message, on /bam/joint_states and /bam/command."""
    msg, data = joint_state_msg(f), encode_joint_state(f)
    kind, want = outcome(convert.joint_state_from_msg, msg)
    got_kind, got = outcome(convert.joint_state_from_cdr, data)
    assert got_kind == kind
    if kind == "ok":
        assert got[0] == want.stamp_ns
        assert bitwise(got[1]) == bitwise(want.position.tolist())
        assert bitwise(got[2]) == bitwise(want.velocity.tolist())
    else:
        assert got == want
    kind, want = outcome(convert.command_from_msg, msg)
    got_kind, got = outcome(convert.command_from_cdr, data)
    assert got_kind == kind
    if kind == "ok":
        assert got[0] == want[0] and bitwise(got[1]) == bitwise(want[1].tolist())
    else:
        assert got == want


@settings(max_examples=300, deadline=None)
@given(
    st.builds(
        WrenchFields,
        stamps,
        st.sampled_from(("", BASE_FRAME, FT_FRAME, "x")),
        st.tuples(any_floats, any_floats, any_floats),
        st.tuples(any_floats, any_floats, any_floats),
    ),
    st.sampled_from((BASE_FRAME, FT_FRAME, "x")),
)
def test_wrench_decoder_agrees_with_the_message_converter(f, expected):
    kind, want = outcome(convert.wrench_from_msg, wrench_msg(f), expected)
    got_kind, got = outcome(convert.wrench_from_cdr, encode_wrench(f), expected)
    assert got_kind == kind
    if kind == "ok":
        assert got[0] == want.stamp_ns
        assert bitwise((*got[1], *got[2])) == bitwise([*want.force, *want.torque])
    else:
        assert got == want


@settings(max_examples=300, deadline=None)
@given(
    stamps,
    st.lists(any_floats, min_size=3, max_size=5),
    st.lists(any_floats, min_size=3, max_size=3),
)
def test_stream_encoders_write_what_the_fill_functions_write(stamp, a, b):
    """Same bytes as rclpy's serialization of the filled message (padding aside), or the same
    error."""
    for fill, enc, msg_of, args in (
        (convert.fill_joint_state, convert.joint_state_cdr, JointState, (a[:3], b)),
        (convert.fill_command, convert.command_cdr, JointState, (a[:4],)),
        (convert.fill_command, convert.command_cdr, JointState, (a,)),
        (
            lambda m, s, *v: convert.fill_wrench(m, s, FT_FRAME, *v),
            lambda s, *v: convert.wrench_cdr(s, FT_FRAME, *v),
            WrenchStamped,
            (a[:3], b),
        ),
    ):
        kind, want = outcome(filled, fill, msg_of(), stamp, args)
        got_kind, got = outcome(enc, stamp, *args)
        assert got_kind == kind, (fill, args)
        if kind == "ok":
            f = decode_wrench(got) if msg_of is WrenchStamped else decode_joint_state(got)
            assert same_cdr(got, want, f)
        else:
            assert got == want


def test_stream_encoders_refuse_what_cdr_cannot_carry():
    with pytest.raises(ContractError, match="negative stamp"):
        convert.joint_state_cdr(-1, (0.0,) * 3, (0.0,) * 3)
    with pytest.raises(ContractError, match="3 positions"):
        convert.joint_state_cdr(1, (0.0,) * 2, (0.0,) * 3)
    with pytest.raises(ContractError, match="unknown frame_id"):
        convert.wrench_cdr(1, "world", (0.0,) * 3)
    with pytest.raises(CdrError):
        convert.command_from_cdr(b"\x00\x01\x00\x00\x01")
