//! The NatNet decoder against the emulator's packets (`tests/data/natnet/`, written by
//! `tests/test_emulate_natnet.py` from the emulator that OptiTrack's NatNetClient and python-natnet
//! read): the platform at `T · POSE` and the base at `T`, y up on the wire.

use super::*;
use crate::pose::Pose;

const FRAME_POSE: [f64; 6] = [0.4, -0.2, 1.1, 0.1, -0.2, 0.7];
const POSE: [f64; 6] = [0.01, -0.02, 0.55, 0.02, -0.01, 0.3];

macro_rules! vectors {
    ($kind:literal) => {
        [
            (
                NatNetVersion { major: 3, minor: 0, build: 0, revision: 0 },
                &include_bytes!(concat!("../../tests/data/natnet/", $kind, "_30.bin"))[..],
            ),
            (
                NatNetVersion { major: 3, minor: 1, build: 0, revision: 0 },
                &include_bytes!(concat!("../../tests/data/natnet/", $kind, "_31.bin"))[..],
            ),
            (
                NatNetVersion { major: 4, minor: 0, build: 0, revision: 0 },
                &include_bytes!(concat!("../../tests/data/natnet/", $kind, "_40.bin"))[..],
            ),
            (
                NatNetVersion { major: 4, minor: 1, build: 0, revision: 0 },
                &include_bytes!(concat!("../../tests/data/natnet/", $kind, "_41.bin"))[..],
            ),
        ]
    };
}

fn decoder(version: NatNetVersion) -> NatNetFrameDecoder {
    NatNetFrameDecoder::new(version, UpAxis::Y, Some(10_000_000)).unwrap()
}

fn assert_pose(actual: [f64; 6], expected: [f64; 6]) {
    let (a, e) = (Pose::from_array(actual), Pose::from_array(expected));
    assert!((a.position_m - e.position_m).norm() < 2e-6, "{actual:?} vs {expected:?}");
    assert!((a.rotation() - e.rotation()).norm() < 2e-6, "{actual:?} vs {expected:?}");
}

#[test]
fn server_info_gives_the_version_the_clock_and_unicast() {
    for (version, packet) in vectors!("serverinfo") {
        let info = ServerInfo::decode(packet).unwrap();
        assert_eq!(info.application, "Parapose NatNet emulator");
        assert_eq!(info.version, version);
        assert_eq!(info.clock_frequency_hz, Some(10_000_000));
        let connection = info.connection.unwrap();
        assert_eq!((connection.data_port, connection.multicast), (NATNET_DATA_PORT, false));
        assert_eq!(connection.multicast_group, NATNET_MULTICAST_GROUP);
    }
}

#[test]
fn model_definitions_name_the_rigid_bodies() {
    for (version, packet) in vectors!("modeldef") {
        let mut bodies = [("", 0); 4];
        let mut n = 0;
        let counts = decode_model_definitions(packet, version, |b| {
            bodies[n] = (b.name, b.id);
            n += 1;
            assert_eq!(b.parent_id, -1);
        })
        .unwrap();
        assert_eq!(&bodies[..n], &[("Platform", 1), ("Base", 2)], "{version}");
        assert_eq!(counts, ModelDefinitionCounts { marker_sets: 2, rigid_bodies: 2, others: 0 });
    }
}

#[test]
fn a_frame_gives_both_bodies_z_up_with_the_capture_time_and_latency() {
    let mut frame = MocapFrame::default();
    for (version, packet) in vectors!("frame") {
        let suffix = decoder(version).decode(packet, &mut frame).unwrap();
        assert_eq!(frame.frame_number, 77);
        assert_eq!(
            frame.bodies().iter().map(|b| (b.id, b.tracked)).collect::<Vec<_>>(),
            [(1, true), (2, true)]
        );
        let (platform, base) = (frame.body(1).unwrap(), frame.body(2).unwrap());
        assert_pose(base.pose().unwrap(), FRAME_POSE);
        assert_pose(platform.pose_relative_to(base).unwrap(), POSE);
        // 12 345 678 ticks of 10 MHz; transmit 322 ticks later.
        assert_eq!(frame.capture_ns, Some(1_234_567_800));
        assert_eq!(frame.latency_ns, Some(32_200));
        assert_eq!(suffix, FrameSuffix { timestamp_s: 1.5, models_changed: false });
    }
}

#[test]
fn an_untracked_platform_is_flagged_and_without_a_clock_motives_timestamp_is_the_capture_time() {
    let mut frame = MocapFrame::default();
    for (version, packet) in vectors!("frame_untracked") {
        let no_clock = NatNetFrameDecoder::new(version, UpAxis::Y, None).unwrap();
        no_clock.decode(packet, &mut frame).unwrap();
        assert_eq!(frame.frame_number, 78);
        assert!(!frame.body(1).unwrap().tracked && frame.body(2).unwrap().tracked);
        assert_eq!((frame.capture_ns, frame.latency_ns), (Some(1_500_000_000), None));
    }
}

/// `packet` with its header's size set to its length.
fn resized(packet: &[u8]) -> Vec<u8> {
    let mut out = packet.to_vec();
    let size = (out.len() - 4) as u16;
    out[2..4].copy_from_slice(&size.to_le_bytes());
    out
}

#[test]
fn every_cut_of_a_frame_or_a_description_is_refused() {
    let mut frame = MocapFrame::default();
    for ((version, packet), (_, defs)) in vectors!("frame").into_iter().zip(vectors!("modeldef")) {
        for cut in 0..packet.len() {
            let refused = decoder(version).decode(&resized(&packet[..cut.max(4)]), &mut frame);
            assert_eq!(refused.err(), Some(NatNetError::Truncated), "{version} cut at {cut}");
            assert!(decoder(version).decode(&packet[..cut], &mut frame).is_err(), "{version} cut at {cut}");
        }
        for cut in 4..defs.len() {
            let refused = decode_model_definitions(&resized(&defs[..cut]), version, |_| {});
            assert!(refused.is_err(), "{version} description cut at {cut}");
        }
    }
}

#[test]
fn malformed_messages_are_refused_with_their_codes() {
    let (v41, frame41) = vectors!("frame")[3];
    let (v30, defs30) = vectors!("modeldef")[0];
    let mut frame = MocapFrame::default();
    let code = |r: Result<FrameSuffix, NatNetError>| r.unwrap_err().code();
    assert_eq!(code(decoder(v41).decode(&frame41[..frame41.len() - 1], &mut frame)), "length_mismatch");
    assert_eq!(code(decoder(v41).decode(vectors!("modeldef")[3].1, &mut frame)), "unexpected_message");
    // 4.1: frame number, marker sets (count, size) … the rigid-body count at 4 + 4 + 8 + size + 8.
    let marker_size = i32::from_le_bytes(frame41[12..16].try_into().unwrap()) as usize;
    let rigid = 4 + 4 + 8 + marker_size + 8;
    let mut bad = frame41.to_vec();
    bad[rigid..rigid + 4].copy_from_slice(&(-1i32).to_le_bytes());
    assert_eq!(code(decoder(v41).decode(&bad, &mut frame)), "bad_count");
    let mut bad = frame41.to_vec();
    bad[rigid + 4..rigid + 8].copy_from_slice(&39i32.to_le_bytes());
    assert_eq!(code(decoder(v41).decode(&bad, &mut frame)), "bad_size");
    // 3.0 (marker sets walked, not skipped by size): a marker set's name not UTF-8.
    let mut bad = vectors!("frame")[0].1.to_vec();
    bad[12] = 0xff;
    assert_eq!(code(decoder(v30).decode(&bad, &mut frame)), "bad_string");
    // 3.0: the first description's type (after the count) made unknown.
    let mut bad = defs30.to_vec();
    bad[8..12].copy_from_slice(&9i32.to_le_bytes());
    assert_eq!(decode_model_definitions(&bad, v30, |_| {}).unwrap_err().code(), "unknown_dataset");
    let v2 = NatNetVersion { major: 2, minor: 10, build: 0, revision: 0 };
    assert_eq!(NatNetFrameDecoder::new(v2, UpAxis::Y, None).unwrap_err().code(), "unsupported_version");
    assert_eq!(encode_request(message::CONNECT, v41, &mut [0u8; 8]).unwrap_err().code(), "buffer_too_short");
    assert_eq!(ServerInfo::decode(&[1, 0]).unwrap_err().code(), "truncated");
}

#[test]
fn requests_are_the_sdks_bytes() {
    let mut out = [0u8; NATNET_REQUEST_MAX_LEN];
    let len = encode_request(message::CONNECT, NatNetVersion::NEWEST, &mut out).unwrap();
    assert_eq!(len, 275);
    assert_eq!(&out[..8], &[0, 0, 15, 1, b'P', b'i', b'n', b'g']);
    assert_eq!(&out[269..275], &[4, 1, 0, 0, 0, 0]);
    assert_eq!(&out[8..269], &[0u8; 261][..]);
    let len = encode_request(message::REQUEST_MODELDEF, NatNetVersion::NEWEST, &mut out).unwrap();
    assert_eq!(&out[..len], &[4, 0, 0, 0, 0]);
    let len = encode_request(message::KEEPALIVE, NatNetVersion::NEWEST, &mut out).unwrap();
    assert_eq!(&out[..len], &[10, 0, 0, 0, 0]);
}

#[test]
fn the_codes_are_stable() {
    use strum::VariantArray;
    let codes: Vec<&str> = NatNetError::VARIANTS.iter().map(|e| e.code()).collect();
    assert_eq!(
        codes,
        [
            "truncated",
            "length_mismatch",
            "unexpected_message",
            "bad_count",
            "bad_size",
            "bad_string",
            "unknown_dataset",
            "unsupported_version",
            "buffer_too_short"
        ]
    );
}
