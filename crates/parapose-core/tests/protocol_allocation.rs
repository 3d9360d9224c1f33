//! The codecs allocate nothing: encoding and decoding frames (accepted, refused and resynchronised
//! ones) and datagrams (valid and corrupted) make no heap allocation, so the real-time loop and
//! its reader threads can call them.

use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, CommandMode, CtrackDecoder, CtrackEncoder, PoseBounds, PoseDatagram,
    SetpointDatagram, StateFlags, TrackerStatus, ACTUATOR_COMMAND_LEN, ACTUATOR_STATE_LEN, CTRACK_FRAME_LEN,
    POSE_DATAGRAM_LEN, SETPOINT_DATAGRAM_LEN,
};

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::allocations_during;

#[test]
fn frames_encode_and_decode_without_allocating() {
    let pose = [0.0087, -0.0049, 0.2072, 0.0151, -0.0088, 0.0151];
    let encoder = CtrackEncoder::default();
    let mut frame = [0u8; CTRACK_FRAME_LEN];
    encoder.encode(&pose, &mut frame).unwrap();
    // Garbage, a truncated frame, a frame with a NaN field, then good frames.
    let mut stream = b"\x00junk000".to_vec();
    stream.extend_from_slice(&frame[..40]);
    let mut nan = frame;
    nan[11..21].copy_from_slice(b"       nan");
    stream.extend_from_slice(&nan);
    for _ in 0..50 {
        stream.extend_from_slice(&frame);
    }
    let mut decoder = CtrackDecoder::new(Default::default(), PoseBounds::DEFAULT).unwrap();
    let mut accepted = 0;
    let count = allocations_during(|| {
        for _ in 0..20 {
            let mut out = [0u8; CTRACK_FRAME_LEN];
            encoder.encode(&pose, &mut out).unwrap();
            assert!(encoder.encode(&[f64::NAN; 6], &mut out).is_err());
        }
        for chunk in stream.chunks(13) {
            decoder.feed(chunk, |_| accepted += 1);
        }
    });
    assert_eq!(accepted, 50);
    assert_eq!(decoder.stats().rejected_frames, 2);
    assert_eq!(count, 0, "{count} allocations");
}

#[test]
fn datagrams_encode_and_decode_without_allocating() {
    let datagram =
        PoseDatagram { sequence: 3, capture_time_ns: 10, status: TrackerStatus::Ok, pose: [0.01; 6] };
    let command = ActuatorCommand { sequence: 4, mode: CommandMode::Setpoint, values: [0.2; 6] };
    let state = ActuatorState { sequence: 4, joint_angles_rad: [0.3; 6], flags: StateFlags::AT_LIMIT };
    let setpoint = SetpointDatagram::new(5, 20, [0.01; 6], Some([0.001; 6]));
    let count = allocations_during(|| {
        for flip in 0..100usize {
            let mut pose_bytes = [0u8; POSE_DATAGRAM_LEN];
            datagram.encode(&mut pose_bytes).unwrap();
            assert!(PoseDatagram::decode(&pose_bytes, &PoseBounds::DEFAULT).is_ok());
            pose_bytes[flip % POSE_DATAGRAM_LEN] ^= 1;
            assert!(PoseDatagram::decode(&pose_bytes, &PoseBounds::DEFAULT).is_err());
            let mut command_bytes = [0u8; ACTUATOR_COMMAND_LEN];
            command.encode(&mut command_bytes).unwrap();
            assert!(ActuatorCommand::decode(&command_bytes).is_ok());
            assert!(ActuatorCommand::decode(&command_bytes[..flip % ACTUATOR_COMMAND_LEN]).is_err());
            let mut state_bytes = [0u8; ACTUATOR_STATE_LEN];
            state.encode(&mut state_bytes).unwrap();
            assert!(ActuatorState::decode(&state_bytes).is_ok());
            let mut setpoint_bytes = [0u8; SETPOINT_DATAGRAM_LEN];
            setpoint.encode(&mut setpoint_bytes).unwrap();
            assert!(SetpointDatagram::decode(&setpoint_bytes, &PoseBounds::DEFAULT).is_ok());
            setpoint_bytes[flip % SETPOINT_DATAGRAM_LEN] ^= 4;
            assert!(SetpointDatagram::decode(&setpoint_bytes, &PoseBounds::DEFAULT).is_err());
        }
    });
    assert_eq!(count, 0, "{count} allocations");
}
