//! Property tests of the wire-format codecs (`parapose_core::protocol`), with explicit
//! tolerances and fixed seeds.
//!
//! The ASCII frame has no checksum, so what "never accepts a frame that was not encoded" can
//! mean is stated precisely here and in `docs/wire-formats.md`:
//!
//! - The decoder is checked against an independent oracle written from the format's rules
//!   (`support/ctrack_oracle.rs`): a greedy scan that accepts the leftmost well-formed, plausible
//!   77-byte window and continues after it (and otherwise moves on by one byte). On any stream —
//!   uniform random bytes, bytes of the frame's own alphabet, real frames with garbage between
//!   them — and under any chunking, the decoder returns exactly the oracle's frames, and ends
//!   with its counts, its buffered bytes and its last refusal. So it never accepts a malformed window,
//!   never misses a well-formed one, and after garbage it takes the first intact frame: it
//!   resynchronises within one frame.
//! - Corruptions that the frame's syntax can always detect — a byte replaced by anything but a
//!   digit, space or sign; a run of bytes deleted whose length is not a multiple of 11 (one
//!   line); an inserted run of such bytes or an inserted header line — never yield a frame that
//!   was not encoded, and every frame they did not touch is still decoded. (Replacing a digit by
//!   another digit, or splicing whole lines, yields a well-formed frame with other values: no
//!   decoder of this format can see that; the binary datagrams carry a CRC-32 for this reason.)
//! - Binary datagrams: round trips are bit-exact; every single-bit flip is refused (by the CRC,
//!   or by the magic, version or length check when it hits those); wrong versions and lengths
//!   are refused with their codes.
//!
//! Every `proptest!` block uses [`config`]: a fixed seed, an explicit number of cases and no
//! failure-persistence files (a failure found here becomes an explicit regression test).

use proptest::prelude::*;

use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, AngleUnit, CommandMode, CtrackDecoder, CtrackEncoder, CtrackFormat,
    CtrackStats, PoseBounds, PoseDatagram, ProtocolError, StateFlags, TrackerStatus, ACTUATOR_COMMAND_LEN,
    ACTUATOR_STATE_LEN, CTRACK_FRAME_LEN, CTRACK_HEADER, POSE_DATAGRAM_LEN,
};

#[path = "support/ctrack_oracle.rs"]
#[allow(dead_code)] // the windows' offsets are for the fuzz harness
mod ctrack_oracle;
#[path = "support/proptest_config.rs"]
mod proptest_config;

use proptest_config::config;

// ---------------------------------------------------------------------------------------------
// Helpers.

fn encode(pose: &[f64; 6], format: CtrackFormat) -> [u8; CTRACK_FRAME_LEN] {
    let mut frame = [0; CTRACK_FRAME_LEN];
    CtrackEncoder::new(format).encode(pose, &mut frame).expect("poses of the strategies are representable");
    frame
}

/// Feeds `stream` in chunks of the sizes given (cycled), checks the byte accounting after every
/// chunk, and returns the frames.
fn decode_chunked(decoder: &mut CtrackDecoder, stream: &[u8], chunk_sizes: &[usize]) -> Vec<[f64; 6]> {
    let mut frames = Vec::new();
    let mut fed = 0usize;
    let mut sizes = chunk_sizes.iter().cycle();
    while fed < stream.len() {
        let size = (*sizes.next().unwrap()).min(stream.len() - fed);
        decoder.feed(&stream[fed..fed + size], |pose| frames.push(pose));
        fed += size;
        let stats = decoder.stats();
        let accounted =
            CTRACK_FRAME_LEN as u64 * stats.frames + stats.dropped_bytes + decoder.buffered() as u64;
        assert_eq!(accounted, fed as u64, "every byte fed is in a frame, dropped, or buffered: {stats:?}");
        assert!(decoder.buffered() < CTRACK_FRAME_LEN);
    }
    frames
}

/// Checks the poses, the counts, the buffered bytes and the last refusal of a decoder fed all of
/// `stream` against the oracle's scan.
fn assert_as_the_oracle_says(
    decoder: &CtrackDecoder,
    decoded: &[[f64; 6]],
    stream: &[u8],
    format: CtrackFormat,
) -> Result<(), TestCaseError> {
    let scan = ctrack_oracle::scan(stream, format, &PoseBounds::DEFAULT);
    prop_assert_eq!(decoded, &scan.poses()[..]);
    let expected = CtrackStats {
        frames: scan.frames(),
        dropped_bytes: scan.dropped_bytes(stream.len()),
        rejected_frames: scan.rejected_frames(),
        resyncs: scan.resyncs,
    };
    prop_assert_eq!(decoder.stats(), expected);
    prop_assert_eq!(decoder.buffered(), scan.buffered);
    prop_assert_eq!(decoder.last_error(), scan.windows.iter().rev().find_map(|window| window.verdict.err()));
    Ok(())
}

/// The index of the original frame each decoded pose re-encodes to (bytes equal), in order.
fn original_indices(
    decoded: &[[f64; 6]],
    originals: &[[u8; CTRACK_FRAME_LEN]],
    format: CtrackFormat,
) -> Vec<usize> {
    let mut indices = Vec::new();
    let mut next = 0;
    for pose in decoded {
        let bytes = encode(pose, format);
        let offset = originals[next..]
            .iter()
            .position(|original| *original == bytes)
            .unwrap_or_else(|| panic!("decoded a frame that was not encoded (or out of order): {pose:?}"));
        indices.push(next + offset);
        next += offset + 1;
    }
    indices
}

// ---------------------------------------------------------------------------------------------
// Strategies.

fn format() -> impl Strategy<Value = CtrackFormat> {
    prop_oneof![Just(AngleUnit::Rad), Just(AngleUnit::Deg)].prop_map(|angle_unit| CtrackFormat { angle_unit })
}

/// A pose inside the default plausibility bounds (m, rad).
fn plausible_pose() -> impl Strategy<Value = [f64; 6]> {
    let position = -PoseBounds::DEFAULT_POSITION_LIMIT_M..PoseBounds::DEFAULT_POSITION_LIMIT_M;
    let angle = -std::f64::consts::PI..std::f64::consts::PI;
    (position.clone(), position.clone(), position, angle.clone(), angle.clone(), angle)
        .prop_map(|(x, y, z, a, b, g)| [x, y, z, a, b, g])
}

/// Chunk sizes of a feed: single bytes, a line, more than a frame.
fn chunk_sizes() -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(prop_oneof![Just(1usize), 1usize..12, 1usize..200], 1..8)
}

/// Bytes that the frame's syntax detects wherever they land: not a digit, a space or a sign.
fn detectable_byte() -> impl Strategy<Value = u8> {
    let bytes: Vec<u8> =
        (0u8..=255).filter(|b| !b.is_ascii_digit() && !matches!(b, b' ' | b'+' | b'-')).collect();
    prop::sample::select(bytes)
}

/// Garbage that looks like frames: the frame alphabet (zeros and newlines heavy), header lines,
/// and the starts and ends of real frames.
fn frame_like_garbage() -> impl Strategy<Value = Vec<u8>> {
    let token = prop_oneof![
        4 => prop::sample::select(b"000000 \n\n.-+0123456789".to_vec()).prop_map(|b| vec![b]),
        1 => Just(CTRACK_HEADER.to_vec()),
        1 => (plausible_pose(), 1usize..CTRACK_FRAME_LEN)
            .prop_map(|(pose, cut)| encode(&pose, CtrackFormat::default())[..cut].to_vec()),
        1 => (plausible_pose(), 1usize..CTRACK_FRAME_LEN)
            .prop_map(|(pose, cut)| encode(&pose, CtrackFormat::default())[cut..].to_vec()),
    ];
    prop::collection::vec(token, 0..12).prop_map(|tokens| tokens.concat())
}

/// A corruption of one frame that the syntax always detects.
#[derive(Clone, Debug)]
enum Mutation {
    /// Replace the byte at an offset.
    Substitute { offset: usize, byte: u8 },
    /// Delete a run (clamped to the frame; a multiple of 11 is shortened by one).
    Delete { offset: usize, len: usize },
    /// Insert bytes before an offset (77 = after the frame).
    Insert { offset: usize, bytes: Vec<u8> },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0..CTRACK_FRAME_LEN, detectable_byte())
            .prop_map(|(offset, byte)| Mutation::Substitute { offset, byte }),
        (0..CTRACK_FRAME_LEN, 1..CTRACK_FRAME_LEN).prop_map(|(offset, len)| Mutation::Delete { offset, len }),
        (0..=CTRACK_FRAME_LEN, prop::collection::vec(detectable_byte(), 1..30))
            .prop_map(|(offset, bytes)| Mutation::Insert { offset, bytes }),
        (0..=CTRACK_FRAME_LEN).prop_map(|offset| Mutation::Insert { offset, bytes: CTRACK_HEADER.to_vec() }),
    ]
}

fn apply(frame: &[u8; CTRACK_FRAME_LEN], mutation: &Mutation) -> Vec<u8> {
    let mut bytes = frame.to_vec();
    match mutation {
        Mutation::Substitute { offset, byte } => bytes[*offset] = *byte,
        Mutation::Delete { offset, len } => {
            let mut len = (*len).min(CTRACK_FRAME_LEN - offset);
            if len % 11 == 0 {
                len -= 1;
            }
            bytes.drain(*offset..offset + len);
        }
        Mutation::Insert { offset, bytes: inserted } => {
            bytes.splice(*offset..*offset, inserted.iter().copied());
        }
    }
    bytes
}

// ---------------------------------------------------------------------------------------------
// ASCII frame properties.

proptest! {
    #![proptest_config(config(512, 0x5050_5254_0001))]

    /// decode(encode(pose)) is the pose to half a quantisation step (plus a few ulps of the unit
    /// conversion), and re-encoding the decoded pose gives the same bytes.
    #[test]
    fn ctrack_round_trip_is_exact_to_the_quantisation(pose in plausible_pose(), format in format()) {
        let frame = encode(&pose, format);
        let mut decoder = CtrackDecoder::new(format, PoseBounds::DEFAULT).unwrap();
        let decoded = decode_chunked(&mut decoder, &frame, &[CTRACK_FRAME_LEN]);
        prop_assert_eq!(decoded.len(), 1);
        for index in 0..6 {
            let tolerance = 0.5 * format.step_si(index) * (1.0 + 1e-9) + 1e-15;
            prop_assert!(
                (decoded[0][index] - pose[index]).abs() <= tolerance,
                "component {}: {} decoded as {} (tolerance {})", index, pose[index], decoded[0][index], tolerance
            );
        }
        prop_assert_eq!(encode(&decoded[0], format), frame);
        prop_assert_eq!(decoder.stats().frames, 1);
    }

    /// Uniform random bytes: no panic, every byte accounted for, and no frame (a header is
    /// 11 given bytes: it does not occur by chance in a few kilobytes).
    #[test]
    fn random_bytes_never_panic_and_yield_nothing(
        stream in prop::collection::vec(any::<u8>(), 0..3000),
        sizes in chunk_sizes(),
    ) {
        let mut decoder = CtrackDecoder::default();
        prop_assert!(decode_chunked(&mut decoder, &stream, &sizes).is_empty());
        prop_assert_eq!(decoder.stats().frames, 0);
    }

    /// Bytes of the frame's own alphabet (headers and frame pieces among them): the decoder
    /// returns exactly the frames of the oracle, whatever the chunking.
    #[test]
    fn frame_alphabet_streams_decode_as_the_oracle_says(
        pieces in prop::collection::vec(frame_like_garbage(), 1..20),
        sizes in chunk_sizes(),
        format in format(),
    ) {
        let stream = pieces.concat();
        let mut decoder = CtrackDecoder::new(format, PoseBounds::DEFAULT).unwrap();
        let decoded = decode_chunked(&mut decoder, &stream, &sizes);
        assert_as_the_oracle_says(&decoder, &decoded, &stream, format)?;
        let stats = decoder.stats();
        prop_assert_eq!(stats.frames as usize, decoded.len());
        prop_assert!(stats.resyncs <= stats.dropped_bytes);
    }

    /// Real frames with frame-like garbage before each: every frame is decoded, in order (the
    /// first frame after any garbage included: resynchronisation within one frame), and the
    /// result is the oracle's.
    #[test]
    fn after_garbage_the_next_intact_frame_is_decoded(
        frames in prop::collection::vec((frame_like_garbage(), plausible_pose()), 1..10),
        sizes in chunk_sizes(),
    ) {
        let format = CtrackFormat::default();
        let originals: Vec<_> = frames.iter().map(|(_, pose)| encode(pose, format)).collect();
        let mut stream = Vec::new();
        for ((garbage, _), frame) in frames.iter().zip(&originals) {
            stream.extend_from_slice(garbage);
            stream.extend_from_slice(frame);
        }
        let mut decoder = CtrackDecoder::default();
        let decoded = decode_chunked(&mut decoder, &stream, &sizes);
        assert_as_the_oracle_says(&decoder, &decoded, &stream, format)?;
        // Every original frame appears, in order (garbage may add frames of its own between).
        let mut remaining = decoded.iter().map(|pose| encode(pose, format));
        for (index, original) in originals.iter().enumerate() {
            prop_assert!(remaining.any(|bytes| bytes == *original), "frame {} was lost", index);
        }
    }

    /// Detectable corruptions of some frames (each with two intact frames after it): no frame
    /// that was not encoded is accepted, and every untouched frame is.
    #[test]
    fn detectable_corruptions_never_yield_a_frame_that_was_not_encoded(
        poses in prop::collection::vec(plausible_pose(), 4..13),
        mutations in prop::collection::vec(mutation(), 4),
        sizes in chunk_sizes(),
        format in format(),
    ) {
        let originals: Vec<_> = poses.iter().map(|pose| encode(pose, format)).collect();
        let mut stream = Vec::new();
        let mut untouched = Vec::new();
        for (index, frame) in originals.iter().enumerate() {
            let mutation = if index % 3 == 1 { mutations.get(index / 3) } else { None };
            match mutation {
                Some(mutation) => stream.extend_from_slice(&apply(frame, mutation)),
                None => {
                    untouched.push(index);
                    stream.extend_from_slice(frame);
                }
            }
        }
        let mut decoder = CtrackDecoder::new(format, PoseBounds::DEFAULT).unwrap();
        let decoded = decode_chunked(&mut decoder, &stream, &sizes);
        assert_as_the_oracle_says(&decoder, &decoded, &stream, format)?;
        let indices = original_indices(&decoded, &originals, format);
        for index in untouched {
            prop_assert!(indices.contains(&index), "untouched frame {} was lost; decoded {:?}", index, indices);
        }
    }

    /// A field replaced by a NaN, an infinity, an exponent or an absurd value refuses the frame
    /// with its code, and the next frame is decoded.
    #[test]
    fn non_finite_and_absurd_fields_refuse_the_frame(
        pose in plausible_pose(),
        index in 0usize..6,
        text in prop::sample::select(vec!["       NaN", "       inf", "      -inf", "    1.0e-3", " 9999.9999"]),
    ) {
        let format = CtrackFormat::default();
        let mut bad = encode(&pose, format);
        let start = 11 * (index + 1);
        bad[start..start + 10].copy_from_slice(text.as_bytes());
        let good = encode(&pose, format);
        let mut decoder = CtrackDecoder::default();
        let decoded = decode_chunked(&mut decoder, &[bad, good].concat(), &[7]);
        prop_assert_eq!(decoded.len(), 1);
        prop_assert_eq!(decoder.stats().rejected_frames, 1);
        let error = decoder.last_error().unwrap();
        let expected = if text.contains('.') && !text.contains('e') { "implausible_field" } else { "malformed_field" };
        prop_assert_eq!(error.code(), expected);
        prop_assert_eq!(error.index(), Some(index as u8));
    }
}

// ---------------------------------------------------------------------------------------------
// Binary datagram properties.

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-10.0..10.0, any::<f64>().prop_filter("finite", |v| v.is_finite())]
}

fn six_finite() -> impl Strategy<Value = [f64; 6]> {
    prop::array::uniform6(finite())
}

fn pose_datagram() -> impl Strategy<Value = PoseDatagram> {
    let status =
        prop_oneof![Just(TrackerStatus::Ok), Just(TrackerStatus::Degraded), Just(TrackerStatus::Lost)];
    (any::<u64>(), any::<u64>(), status, plausible_pose()).prop_map(
        |(sequence, capture_time_ns, status, pose)| PoseDatagram { sequence, capture_time_ns, status, pose },
    )
}

fn actuator_command() -> impl Strategy<Value = ActuatorCommand> {
    let mode = prop_oneof![Just(CommandMode::Voltage), Just(CommandMode::Setpoint)];
    (any::<u64>(), mode, six_finite()).prop_map(|(sequence, mode, values)| ActuatorCommand {
        sequence,
        mode,
        values,
    })
}

fn actuator_state() -> impl Strategy<Value = ActuatorState> {
    (any::<u64>(), six_finite(), 0u8..=StateFlags::DEFINED).prop_map(|(sequence, joint_angles_rad, bits)| {
        ActuatorState { sequence, joint_angles_rad, flags: StateFlags::from_bits(bits).unwrap() }
    })
}

/// The error expected when bit `bit` of byte `byte` of a valid datagram is flipped.
fn expected_flip_code(byte: usize) -> &'static str {
    match byte {
        0..=3 => "bad_magic",
        4 => "unsupported_version",
        6 | 7 => "declared_length",
        _ => "crc_mismatch",
    }
}

/// Flips every bit of `bytes` in turn and checks `decode` refuses each with the expected code.
fn check_every_bit_flip<T: std::fmt::Debug>(
    bytes: &[u8],
    decode: impl Fn(&[u8]) -> Result<T, ProtocolError>,
) -> Result<(), TestCaseError> {
    let mut flipped = bytes.to_vec();
    for byte in 0..bytes.len() {
        for bit in 0..8 {
            flipped[byte] ^= 1 << bit;
            let result = decode(&flipped);
            flipped[byte] ^= 1 << bit;
            match result {
                Err(error) => {
                    prop_assert_eq!(error.code(), expected_flip_code(byte), "byte {} bit {}", byte, bit)
                }
                Ok(value) => {
                    return Err(TestCaseError::fail(format!("byte {byte} bit {bit} accepted: {value:?}")))
                }
            }
        }
    }
    Ok(())
}

/// Truncations, extensions and a wrong version (with a valid CRC) are refused with their codes.
fn check_length_and_version<T: std::fmt::Debug>(
    bytes: &[u8],
    decode: impl Fn(&[u8]) -> Result<T, ProtocolError>,
) -> Result<(), TestCaseError> {
    for len in 0..bytes.len() {
        let error = decode(&bytes[..len]).unwrap_err();
        prop_assert_eq!(error.code(), "wrong_length", "truncated to {}", len);
    }
    let mut longer = bytes.to_vec();
    longer.push(0);
    prop_assert_eq!(decode(&longer).unwrap_err().code(), "wrong_length");
    for version in [0u8, 2, 255] {
        let mut other = bytes.to_vec();
        other[4] = version;
        let crc_at = other.len() - 4;
        let crc = crc32fast::hash(&other[..crc_at]);
        other[crc_at..].copy_from_slice(&crc.to_le_bytes());
        prop_assert_eq!(decode(&other).unwrap_err().code(), "unsupported_version");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128, 0x5050_5254_0002))]

    #[test]
    fn pose_datagrams_round_trip_bit_exact_and_refuse_every_bit_flip(datagram in pose_datagram()) {
        let mut bytes = [0u8; POSE_DATAGRAM_LEN];
        datagram.encode(&mut bytes).unwrap();
        let decode = |b: &[u8]| PoseDatagram::decode(b, &PoseBounds::DEFAULT);
        let decoded = decode(&bytes).unwrap();
        prop_assert_eq!(decoded.pose.map(f64::to_bits), datagram.pose.map(f64::to_bits));
        prop_assert_eq!(decoded, datagram);
        check_every_bit_flip(&bytes, decode)?;
        check_length_and_version(&bytes, decode)?;
    }

    #[test]
    fn actuator_commands_round_trip_bit_exact_and_refuse_every_bit_flip(command in actuator_command()) {
        let mut bytes = [0u8; ACTUATOR_COMMAND_LEN];
        command.encode(&mut bytes).unwrap();
        let decoded = ActuatorCommand::decode(&bytes).unwrap();
        prop_assert_eq!(decoded.values.map(f64::to_bits), command.values.map(f64::to_bits));
        prop_assert_eq!(decoded, command);
        check_every_bit_flip(&bytes, ActuatorCommand::decode)?;
        check_length_and_version(&bytes, ActuatorCommand::decode)?;
    }

    #[test]
    fn actuator_states_round_trip_bit_exact_and_refuse_every_bit_flip(state in actuator_state()) {
        let mut bytes = [0u8; ACTUATOR_STATE_LEN];
        state.encode(&mut bytes).unwrap();
        let decoded = ActuatorState::decode(&bytes).unwrap();
        prop_assert_eq!(decoded.joint_angles_rad.map(f64::to_bits), state.joint_angles_rad.map(f64::to_bits));
        prop_assert_eq!(decoded, state);
        check_every_bit_flip(&bytes, ActuatorState::decode)?;
        check_length_and_version(&bytes, ActuatorState::decode)?;
    }

    /// Random bytes, and random bytes behind a valid header, are refused without panicking.
    #[test]
    fn random_datagrams_are_refused(
        tail in prop::collection::vec(any::<u8>(), 0..100),
        header in prop::sample::select(vec![&b"PPTK\x01\x00\x4c\x00"[..], b"PPAC\x01\x00\x44\x00", b"PPAS\x01\x00\x44\x00"]),
    ) {
        let raw: Vec<u8> = tail.clone();
        prop_assert!(PoseDatagram::decode(&raw, &PoseBounds::DEFAULT).is_err());
        prop_assert!(ActuatorCommand::decode(&raw).is_err());
        prop_assert!(ActuatorState::decode(&raw).is_err());
        let with_header = [header, &tail].concat();
        prop_assert!(PoseDatagram::decode(&with_header, &PoseBounds::DEFAULT).is_err());
        prop_assert!(ActuatorCommand::decode(&with_header).is_err());
        prop_assert!(ActuatorState::decode(&with_header).is_err());
    }
}

/// A datagram whose CRC is valid but whose values are NaN (a sender that skipped the encoder's
/// check) is refused by the non-finite check.
#[test]
fn a_nan_behind_a_valid_crc_is_refused() {
    let mut bytes = [0u8; ACTUATOR_COMMAND_LEN];
    ActuatorCommand::default().encode(&mut bytes).unwrap();
    bytes[24..32].copy_from_slice(&f64::NAN.to_le_bytes());
    let crc = crc32fast::hash(&bytes[..64]);
    bytes[64..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(ActuatorCommand::decode(&bytes), Err(ProtocolError::NonFinite { index: 1 }));
}
