"""The setpoint datagram of ``parapose.protocol`` against an independent encoder and decoder.

The datagram is Parapose's own (no vendor format exists), so the reference is a second
implementation written from the byte table of ``docs/wire-formats.md`` ("Setpoint datagram")
with :mod:`struct` and :func:`zlib.crc32` only, sharing no code with the core's codec. The
core's fuzz target (``setpoint_datagram``) covers the decoder's refusals at length; here the
binding's layout, round trip and typed errors.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from parapose.errors import InvalidInputError, ProtocolError
from parapose.protocol import ERROR_CODES, SETPOINT_DATAGRAM_LEN, PoseBounds, SetpointDatagram

# magic, version, flags, length, sequence, sender time, 6 pose f64, 6 velocity f64 (little-endian)
LAYOUT = struct.Struct("<4sBBHQQ6d6d")
U64 = st.integers(0, 2**64 - 1)
POSE = st.tuples(*[st.floats(-4.9, 4.9)] * 3, *[st.floats(-3.14, 3.14)] * 3)
VELOCITY = st.none() | st.tuples(*[st.floats(-1e6, 1e6)] * 6)


def reference_encode(
    sequence: int, sender_time_ns: int, pose: list[float], velocity: list[float] | None
) -> bytes:
    """The datagram as the table says, built without the codec."""
    flags = 0 if velocity is None else 1
    body = LAYOUT.pack(b"PPSP", 1, flags, 124, sequence, sender_time_ns, *pose, *(velocity or [0.0] * 6))
    return body + struct.pack("<I", zlib.crc32(body))


def reference_decode(data: bytes) -> tuple[int, int, list[float], list[float] | None]:
    """The fields of a valid datagram, read as the table says."""
    assert len(data) == 124 and struct.unpack("<I", data[120:]) == (zlib.crc32(data[:120]),)
    magic, version, flags, length, sequence, sender_time_ns, *values = LAYOUT.unpack(data[:120])
    assert (magic, version, length) == (b"PPSP", 1, 124) and flags in (0, 1)
    return sequence, sender_time_ns, values[:6], values[6:] if flags else None


def reseal(data: bytearray) -> bytes:
    data[120:] = struct.pack("<I", zlib.crc32(bytes(data[:120])))
    return bytes(data)


def test_the_length_is_the_documented_one():
    assert SETPOINT_DATAGRAM_LEN == LAYOUT.size + 4 == 124


@settings(max_examples=300, deadline=None)
@given(U64, U64, POSE, VELOCITY)
def test_the_codec_writes_and_reads_the_reference_bytes(sequence, sender_time_ns, pose, velocity):
    expected = reference_encode(
        sequence, sender_time_ns, list(pose), None if velocity is None else list(velocity)
    )
    datagram = SetpointDatagram(
        sequence, sender_time_ns, np.array(pose), None if velocity is None else np.array(velocity)
    )
    assert datagram.encode() == expected
    decoded = SetpointDatagram.decode(expected)
    ref_sequence, ref_time, ref_pose, ref_velocity = reference_decode(expected)
    assert (decoded.sequence, decoded.sender_time_ns) == (ref_sequence, ref_time)
    assert decoded.pose.tolist() == ref_pose
    assert (decoded.velocity is None) == (ref_velocity is None)
    if decoded.velocity is not None:
        assert decoded.velocity.tolist() == ref_velocity


def test_every_single_bit_flip_is_refused():
    data = reference_encode(7, 10**9, [0.01, 0.0, 0.2, 0.0, 0.01, 0.0], [0.02, 0, 0, 0, 0, 0.03])
    for bit in range(8 * len(data)):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(ProtocolError):
            SetpointDatagram.decode(bytes(flipped))


@pytest.mark.parametrize(
    ("offset", "value", "code", "index"),
    [
        (0, b"PPTK", "bad_magic", None),
        (4, b"\x02", "unsupported_version", None),
        (5, b"\x02", "reserved_flags", None),
        (6, b"\x7b\x00", "declared_length", None),
        (24 + 8 * 2, struct.pack("<d", 7.0), "implausible_field", 2),
        (24 + 8 * 4, struct.pack("<d", float("nan")), "non_finite", 4),
        (72 + 8 * 3, struct.pack("<d", float("inf")), "non_finite", 9),
    ],
)
def test_each_bad_field_under_a_good_crc_is_refused_with_its_code(offset, value, code, index):
    data = bytearray(reference_encode(1, 2, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], None))
    data[offset : offset + len(value)] = value
    with pytest.raises(ProtocolError) as refused:
        SetpointDatagram.decode(reseal(data))
    assert refused.value.code == code and refused.value.index == index
    assert code in ERROR_CODES


def test_wrong_size_and_crc_are_refused_and_narrow_bounds_apply():
    data = reference_encode(1, 2, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], None)
    with pytest.raises(ProtocolError) as short:
        SetpointDatagram.decode(data[:-1])
    assert short.value.code == "wrong_length"
    corrupt = bytearray(data)
    corrupt[-1] ^= 0xFF
    with pytest.raises(ProtocolError) as crc:
        SetpointDatagram.decode(bytes(corrupt))
    assert crc.value.code == "crc_mismatch"
    narrow = PoseBounds(position_min_m=(-0.1, -0.1, 0.1), position_max_m=(0.1, 0.1, 0.15))
    with pytest.raises(ProtocolError) as far:
        SetpointDatagram.decode(data, narrow)
    assert (far.value.code, far.value.index) == ("implausible_field", 2)


def test_bad_arguments_are_invalid_input_and_nothing_non_finite_goes_out():
    with pytest.raises(InvalidInputError):
        SetpointDatagram(-1, 0, np.zeros(6)).encode()
    with pytest.raises(InvalidInputError):
        SetpointDatagram(0, 0, np.zeros(5)).encode()
    with pytest.raises(InvalidInputError):
        SetpointDatagram(0, 0, np.zeros(6), np.array([0.0, 0, 0, 0, 0, np.nan])).encode()
