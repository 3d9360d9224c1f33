//! Criterion benchmarks of the wire-format codecs (`parapose_core::protocol`).
//!
//! - `protocol/ctrack_encode`: one pose into a 77-byte ASCII frame (radians).
//! - `protocol/ctrack_decode_frame`: one frame fed to a reused decoder in one chunk (the work per
//!   frame in the tracker's reader thread).
//! - `protocol/ctrack_decode_bytewise`: the same frame fed one byte at a time (a serial port
//!   that returns single bytes).
//! - `protocol/ctrack_decode_garbled`: a frame behind 40 bytes of a truncated frame (a refusal,
//!   the search of its bytes, and the frame).
//! - `protocol/{pose_datagram,actuator_command,actuator_state}_{encode,decode}`: one datagram,
//!   CRC-32 included.
//!
//! Each iteration is one frame or one datagram: the time criterion prints is ns per frame.

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;

use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, CommandMode, CtrackDecoder, CtrackEncoder, PoseBounds, PoseDatagram,
    StateFlags, TrackerStatus, ACTUATOR_COMMAND_LEN, ACTUATOR_STATE_LEN, CTRACK_FRAME_LEN, POSE_DATAGRAM_LEN,
};

/// A pose of the thesis experiment's range (m, rad).
const POSE: [f64; 6] = [0.0087, -0.0049, 0.2072, 0.0151, -0.0088, 0.0151];

fn bench_protocol(c: &mut Criterion) {
    let mut group = c.benchmark_group("protocol");
    let encoder = CtrackEncoder::default();
    let mut frame = [0u8; CTRACK_FRAME_LEN];
    encoder.encode(&POSE, &mut frame).unwrap();

    group.bench_function("ctrack_encode", |b| {
        let mut out = [0u8; CTRACK_FRAME_LEN];
        b.iter(|| encoder.encode(black_box(&POSE), &mut out).map(|()| out[20]))
    });
    group.bench_function("ctrack_decode_frame", |b| {
        let mut decoder = CtrackDecoder::default();
        b.iter(|| {
            let mut sum = 0.0;
            decoder.feed(black_box(&frame), |pose| sum += pose[0]);
            sum
        })
    });
    group.bench_function("ctrack_decode_bytewise", |b| {
        let mut decoder = CtrackDecoder::default();
        b.iter(|| {
            let mut sum = 0.0;
            for &byte in black_box(&frame) {
                if let Some(Ok(pose)) = decoder.push(byte) {
                    sum += pose[0];
                }
            }
            sum
        })
    });
    let mut garbled = frame[..40].to_vec();
    garbled.extend_from_slice(&frame);
    group.bench_function("ctrack_decode_garbled", |b| {
        let mut decoder = CtrackDecoder::default();
        b.iter(|| {
            let mut sum = 0.0;
            decoder.feed(black_box(&garbled), |pose| sum += pose[0]);
            sum
        })
    });

    let datagram =
        PoseDatagram { sequence: 12, capture_time_ns: 3_000_000, status: TrackerStatus::Ok, pose: POSE };
    let mut pose_bytes = [0u8; POSE_DATAGRAM_LEN];
    datagram.encode(&mut pose_bytes).unwrap();
    group.bench_function("pose_datagram_encode", |b| {
        let mut out = [0u8; POSE_DATAGRAM_LEN];
        b.iter(|| black_box(&datagram).encode(&mut out).map(|()| out[75]))
    });
    group.bench_function("pose_datagram_decode", |b| {
        b.iter(|| PoseDatagram::decode(black_box(&pose_bytes), &PoseBounds::DEFAULT))
    });

    let command =
        ActuatorCommand { sequence: 5, mode: CommandMode::Voltage, values: [1.5, -2.0, 0.3, 4.0, -0.1, 0.0] };
    let mut command_bytes = [0u8; ACTUATOR_COMMAND_LEN];
    command.encode(&mut command_bytes).unwrap();
    group.bench_function("actuator_command_encode", |b| {
        let mut out = [0u8; ACTUATOR_COMMAND_LEN];
        b.iter(|| black_box(&command).encode(&mut out).map(|()| out[67]))
    });
    group.bench_function("actuator_command_decode", |b| {
        b.iter(|| ActuatorCommand::decode(black_box(&command_bytes)))
    });

    let state = ActuatorState { sequence: 5, joint_angles_rad: [0.1; 6], flags: StateFlags::NONE };
    let mut state_bytes = [0u8; ACTUATOR_STATE_LEN];
    state.encode(&mut state_bytes).unwrap();
    group.bench_function("actuator_state_encode", |b| {
        let mut out = [0u8; ACTUATOR_STATE_LEN];
        b.iter(|| black_box(&state).encode(&mut out).map(|()| out[67]))
    });
    group.bench_function("actuator_state_decode", |b| {
        b.iter(|| ActuatorState::decode(black_box(&state_bytes)))
    });
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .configure_from_args();
    bench_protocol(&mut criterion);
    criterion.final_summary();
}
