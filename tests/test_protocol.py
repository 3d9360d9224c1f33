"""The wire-format codecs of ``parapose.protocol`` against frames and datagrams written by hand.

The ASCII frame is checked byte for byte against one written from docs/design.md §8's rules; the
datagrams against layouts built independently with :mod:`struct` and :func:`zlib.crc32` from the
tables of ``docs/wire-formats.md``. The stream properties (resynchronisation, refusal of corrupted
frames) are tested at length in the core (``crates/parapose-core/tests/protocol_props.rs``);
here a few hypothesis cases check the binding keeps them.
"""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from parapose.errors import InvalidInputError, ParaposeError, ProtocolError
from parapose.protocol import (
    ACTUATOR_COMMAND_LEN,
    ACTUATOR_STATE_LEN,
    CTRACK_FRAME_LEN,
    ERROR_CODES,
    POSE_DATAGRAM_LEN,
    ActuatorCommand,
    ActuatorState,
    CtrackDecoder,
    CtrackEncoder,
    CtrackStats,
    PoseBounds,
    PoseDatagram,
)

# x = -12.3456 mm, y = 7.8901 mm, z = 198.5 mm, alpha = 0.0174533 rad, beta = -0.0175 rad,
# gamma = 3.1415927 rad, written by hand from the rules: 10 characters, right-aligned, spaces,
# 4 decimals for mm and 7 for rad, each field followed by a newline, after the header.
KNOWN_FRAME = b"".join(
    [
        b"0000000000\n",
        b"  -12.3456\n",
        b"    7.8901\n",
        b"  198.5000\n",
        b" 0.0174533\n",
        b"-0.0175000\n",
        b" 3.1415927\n",
    ]
)
KNOWN_POSE = [-0.0123456, 0.0078901, 0.1985, 0.0174533, -0.0175, 3.1415927]

POSITION_M = st.floats(-5.0, 5.0)
ANGLE_RAD = st.floats(-math.pi, math.pi)
POSES = st.tuples(POSITION_M, POSITION_M, POSITION_M, ANGLE_RAD, ANGLE_RAD, ANGLE_RAD)
FINITE = st.floats(-1e6, 1e6)
U64 = st.integers(0, 2**64 - 1)


def _crc_sealed(payload: bytes) -> bytes:
    return payload + struct.pack("<I", zlib.crc32(payload))


# ---- ASCII frame --------------------------------------------------------------------------


def test_the_encoder_writes_the_frame_written_by_hand():
    assert len(KNOWN_FRAME) == CTRACK_FRAME_LEN == 77
    assert CtrackEncoder().encode(KNOWN_POSE) == KNOWN_FRAME
    assert CtrackEncoder().encode(np.array(KNOWN_POSE)) == KNOWN_FRAME


def test_degrees_on_the_wire():
    pose = [0.0, 0.0, 0.2, math.radians(1.0), math.radians(-28.5), 0.0]
    frame = CtrackEncoder("deg").encode(pose)
    assert frame[44:] == b"   1.00000\n -28.50000\n   0.00000\n"
    (decoded,) = CtrackDecoder("deg").feed(frame)
    np.testing.assert_allclose(decoded, pose, rtol=0, atol=1e-12)


def test_the_known_frame_decodes_in_si_byte_by_byte():
    decoder = CtrackDecoder()
    poses = []
    for i in range(len(KNOWN_FRAME)):
        poses += decoder.feed(KNOWN_FRAME[i : i + 1])
    assert len(poses) == 1
    np.testing.assert_allclose(poses[0], KNOWN_POSE, rtol=0, atol=1e-15)
    assert decoder.stats == CtrackStats(frames=1, dropped_bytes=0, rejected_frames=0, resyncs=0)


@settings(max_examples=200, deadline=None)
@given(POSES, st.sampled_from(["rad", "deg"]))
def test_round_trip_within_half_a_quantisation_step(pose, unit):
    frame = CtrackEncoder(unit).encode(pose)
    (decoded,) = CtrackDecoder(unit).feed(frame)
    angle_step = 1e-7 if unit == "rad" else math.radians(1e-5)
    steps = np.array([1e-7] * 3 + [angle_step] * 3)
    assert np.all(np.abs(decoded - np.array(pose)) <= 0.5 * steps * (1 + 1e-9) + 1e-15)
    assert CtrackEncoder(unit).encode(decoded) == frame


def test_garbage_and_a_truncated_frame_are_dropped_and_counted():
    decoder = CtrackDecoder()
    junk = b"\x00\xffjunk 000"
    poses = decoder.feed(junk + KNOWN_FRAME[:40] + KNOWN_FRAME + KNOWN_FRAME)
    assert len(poses) == 2
    # The junk goes (its zeros too: with the next header's they are more than ten), then the
    # truncated frame is refused: its 40 bytes go and the next header is found inside it.
    assert decoder.stats == CtrackStats(frames=2, dropped_bytes=len(junk) + 40, rejected_frames=1, resyncs=2)
    assert decoder.buffered == 0
    error = decoder.last_error
    assert isinstance(error, ProtocolError) and error.code == "missing_newline"


@pytest.mark.parametrize(
    ("field", "text", "code"),
    [
        (0, b"       nan", "malformed_field"),
        (3, b"       inf", "malformed_field"),
        (1, b"   1.0e-03", "malformed_field"),
        (2, b"99999.9999", "implausible_field"),
        (5, b" 4.0000000", "implausible_field"),
    ],
)
def test_nan_and_absurd_fields_refuse_the_frame(field, text, code):
    start = 11 * (field + 1)
    bad = KNOWN_FRAME[:start] + text + KNOWN_FRAME[start + 10 :]
    decoder = CtrackDecoder()
    poses = decoder.feed(bad + KNOWN_FRAME)
    assert len(poses) == 1
    np.testing.assert_allclose(poses[0], KNOWN_POSE, atol=1e-15)
    assert decoder.stats.rejected_frames == 1
    assert decoder.last_error is not None
    assert (decoder.last_error.code, decoder.last_error.index) == (code, field)


def test_narrow_bounds_refuse_a_pose_outside_them():
    bounds = PoseBounds(
        position_min_m=(-0.05, -0.05, 0.15), position_max_m=(0.05, 0.05, 0.25), max_abs_angle_rad=0.5
    )
    decoder = CtrackDecoder(bounds=bounds)
    assert decoder.feed(KNOWN_FRAME) == []  # gamma = pi
    assert decoder.last_error is not None and decoder.last_error.index == 5
    inside = CtrackEncoder().encode([0.01, 0.0, 0.2, 0.0, 0.0, 0.1])
    assert len(decoder.feed(inside)) == 1


def test_encoder_and_bounds_errors_are_typed():
    with pytest.raises(ProtocolError) as info:
        CtrackEncoder().encode([0.0, -10.0, 0.0, 0.0, 0.0, 0.0])
    assert (info.value.code, info.value.index) == ("unrepresentable", 1)
    assert "-9.9999999" in str(info.value)
    with pytest.raises(InvalidInputError):
        CtrackEncoder().encode([0.0, 0.0, math.nan, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError):
        CtrackEncoder().encode([0.0] * 5)
    with pytest.raises(ProtocolError) as info:
        CtrackDecoder(bounds=PoseBounds(max_abs_angle_rad=-1.0))
    assert info.value.code == "invalid_bounds"
    with pytest.raises(ProtocolError) as info:
        CtrackEncoder("grad")  # type: ignore[arg-type]
    assert info.value.code == "invalid_unit"
    assert isinstance(info.value, ParaposeError) and isinstance(info.value, ValueError)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400), st.lists(POSES, max_size=4), st.integers(1, 90))
def test_any_bytes_are_accounted_for_and_frames_survive(garbage, poses, chunk):
    encoder = CtrackEncoder()
    stream = b"".join(garbage + encoder.encode(pose) for pose in poses)
    decoder = CtrackDecoder()
    decoded = []
    for start in range(0, len(stream), chunk):
        decoded += decoder.feed(stream[start : start + chunk])
    stats = decoder.stats
    assert 77 * stats.frames + stats.dropped_bytes + decoder.buffered == len(stream)
    # Random binary garbage does not hold a header; every real frame comes through.
    assert [encoder.encode(p) for p in decoded] == [encoder.encode(p) for p in poses]


# ---- datagrams ------------------------------------------------------------------------------


def test_pose_datagram_matches_the_documented_layout():
    pose = [0.01, -0.02, 0.1985, 0.0175, -0.0175, 1.0]
    expected = _crc_sealed(struct.pack("<4sBBHQQ6d", b"PPTK", 1, 1, 76, 42, 123_456_789, *pose))
    datagram = PoseDatagram(sequence=42, capture_time_ns=123_456_789, pose=np.array(pose), status="degraded")
    assert datagram.encode() == expected
    assert len(expected) == POSE_DATAGRAM_LEN
    decoded = PoseDatagram.decode(expected)
    assert (decoded.sequence, decoded.capture_time_ns, decoded.status) == (42, 123_456_789, "degraded")
    assert decoded.pose.tolist() == pose


def test_actuator_datagrams_match_the_documented_layout():
    values = [1.5, -2.0, 0.25, 10.0, -10.0, 0.0]
    expected = _crc_sealed(struct.pack("<4sBBHQ6d", b"PPAC", 1, 1, 68, 2**64 - 1, *values))
    command = ActuatorCommand(sequence=2**64 - 1, values=np.array(values), mode="setpoint")
    assert command.encode() == expected and len(expected) == ACTUATOR_COMMAND_LEN
    decoded = ActuatorCommand.decode(expected)
    assert (decoded.sequence, decoded.mode, decoded.values.tolist()) == (2**64 - 1, "setpoint", values)

    angles = [0.1, 0.2, 0.3, -0.1, -0.2, -0.3]
    expected = _crc_sealed(struct.pack("<4sBBHQ6d", b"PPAS", 1, 0b101, 68, 9, *angles))
    state = ActuatorState(sequence=9, joint_angles=np.array(angles), fault=True, stopped=True)
    assert state.encode() == expected and len(expected) == ACTUATOR_STATE_LEN
    decoded_state = ActuatorState.decode(expected)
    assert decoded_state.joint_angles.tolist() == angles
    assert (decoded_state.fault, decoded_state.at_limit, decoded_state.stopped) == (True, False, True)


@settings(max_examples=50, deadline=None)
@given(U64, st.lists(FINITE, min_size=6, max_size=6), st.sampled_from(["voltage", "setpoint"]))
def test_every_single_bit_flip_of_a_command_is_refused(sequence, values, mode):
    data = ActuatorCommand(sequence=sequence, values=np.array(values), mode=mode).encode()
    for byte in range(len(data)):
        for bit in range(8):
            flipped = bytearray(data)
            flipped[byte] ^= 1 << bit
            with pytest.raises(ProtocolError) as info:
                ActuatorCommand.decode(flipped)
            assert info.value.code in {"bad_magic", "unsupported_version", "declared_length", "crc_mismatch"}


@settings(max_examples=50, deadline=None)
@given(U64, U64, POSES, st.sampled_from(["ok", "degraded", "lost"]))
def test_pose_datagram_round_trip_is_bit_exact(sequence, capture_time_ns, pose, status):
    data = PoseDatagram(sequence, capture_time_ns, np.array(pose), status).encode()
    decoded = PoseDatagram.decode(data)
    assert (decoded.sequence, decoded.capture_time_ns, decoded.status) == (sequence, capture_time_ns, status)
    assert decoded.pose.tolist() == list(pose)


def test_wrong_version_length_and_message_are_refused_with_their_codes():
    data = ActuatorState(sequence=1, joint_angles=np.zeros(6)).encode()
    v2 = bytearray(data)
    v2[4] = 2
    v2[-4:] = struct.pack("<I", zlib.crc32(bytes(v2[:-4])))
    cases = {
        "unsupported_version": bytes(v2),
        "wrong_length": data[:-1],
        "crc_mismatch": data[:20] + bytes([data[20] ^ 0x10]) + data[21:],
    }
    for code, bad in cases.items():
        with pytest.raises(ProtocolError) as info:
            ActuatorState.decode(bad)
        assert info.value.code == code
    with pytest.raises(ProtocolError) as info:
        ActuatorCommand.decode(data)  # a state where a command belongs
    assert info.value.code == "bad_magic"
    nan = bytearray(data)
    nan[16:24] = struct.pack("<d", math.nan)
    nan[-4:] = struct.pack("<I", zlib.crc32(bytes(nan[:-4])))
    with pytest.raises(ProtocolError) as info:
        ActuatorState.decode(bytes(nan))
    assert (info.value.code, info.value.index) == ("non_finite", 0)
    assert set(ERROR_CODES) >= {"crc_mismatch", "bad_magic", "wrong_length"}


def test_bad_arguments_are_invalid_input():
    with pytest.raises(InvalidInputError):
        ActuatorCommand(sequence=-1, values=np.zeros(6)).encode()
    with pytest.raises(InvalidInputError):
        ActuatorCommand(sequence=0, values=np.zeros(6), mode="torque").encode()  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError):
        PoseDatagram(sequence=0, capture_time_ns=0, pose=np.full(6, np.inf)).encode()
    with pytest.raises(InvalidInputError):
        PoseDatagram.decode("not bytes")  # type: ignore[arg-type]
    lost = PoseDatagram(sequence=0, capture_time_ns=0, pose=np.full(6, 50.0), status="lost").encode()
    assert PoseDatagram.decode(lost).status == "lost"  # not checked against the bounds
    with pytest.raises(ProtocolError) as info:
        PoseDatagram.decode(PoseDatagram(0, 0, np.full(6, 50.0)).encode())
    assert info.value.code == "implausible_field"


def test_decoder_takes_any_bytes_like_and_clear_drops_the_partial_frame():
    decoder = CtrackDecoder()
    assert decoder.feed(bytearray(KNOWN_FRAME[:30])) == []
    assert decoder.buffered == 30
    decoder.clear()
    assert (decoder.buffered, decoder.stats.dropped_bytes) == (0, 30)
    assert len(decoder.feed(memoryview(KNOWN_FRAME))) == 1
    assert decoder.last_error is None
    with pytest.raises(InvalidInputError):
        decoder.feed("0000000000\n")  # type: ignore[arg-type]
