use super::*;
use crate::pose::Pose;
use crate::protocol::{six_dof_body_names, QtmBodyName};

/// A data packet (with its header) of `bodies` (`None`: untracked, all NaN): each the pose
/// `(x, y, z, α, β, γ)` in m and rad, written in QTM's mm and column-ordered matrix.
fn data_packet(timestamp_us: u64, frame: u32, bodies: &[Option<[f64; 6]>]) -> Vec<u8> {
    let mut six_d = Vec::new();
    six_d.extend_from_slice(&(bodies.len() as u32).to_le_bytes());
    six_d.extend_from_slice(&7u16.to_le_bytes());
    six_d.extend_from_slice(&3u16.to_le_bytes());
    for body in bodies {
        let values: Vec<f32> = match body {
            None => vec![f32::NAN; 12],
            Some(pose) => {
                let p = Pose::from_array(*pose);
                let r = p.rotation();
                let mut v: Vec<f32> = (0..3).map(|i| (pose[i] * 1000.0) as f32).collect();
                v.extend(r.as_slice().iter().map(|&x| x as f32)); // nalgebra: column order
                v
            }
        };
        for v in values {
            six_d.extend_from_slice(&v.to_le_bytes());
        }
    }
    let mut payload = Vec::new();
    payload.extend_from_slice(&timestamp_us.to_le_bytes());
    payload.extend_from_slice(&frame.to_le_bytes());
    payload.extend_from_slice(&1u32.to_le_bytes());
    payload.extend_from_slice(&((six_d.len() + 8) as u32).to_le_bytes());
    payload.extend_from_slice(&QTM_COMPONENT_6D.to_le_bytes());
    payload.extend_from_slice(&six_d);
    packet(QtmPacketType::Data as u32, &payload)
}

fn packet(packet_type: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = ((payload.len() + 8) as u32).to_le_bytes().to_vec();
    bytes.extend_from_slice(&packet_type.to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

fn decode(bytes: &[u8], frame: &mut MocapFrame) -> Result<QtmDataInfo, QtmError> {
    let (packet, len) = split_packet(bytes, 1 << 16).unwrap().unwrap();
    assert_eq!((packet.packet_type, len), (QtmPacketType::Data, bytes.len()));
    decode_data(packet.payload, frame)
}

#[test]
fn a_6d_packet_gives_its_bodies_in_metres_with_their_rotation_and_the_capture_time() {
    let platform = [0.1, -0.2, 0.45, 0.02, -0.03, 0.5];
    let base = [1.5, 2.0, -0.1, 0.0, 0.0, -3.0];
    let bytes = data_packet(1_234_567, 42, &[Some(platform), None, Some(base)]);
    let mut frame = MocapFrame::default();
    let info = decode(&bytes, &mut frame).unwrap();
    assert_eq!(info, QtmDataInfo { drop_rate_2d: 7, out_of_sync_rate_2d: 3, skipped_components: 0 });
    assert_eq!((frame.frame_number, frame.capture_ns), (42, Some(1_234_567_000)));
    let ids: Vec<(i32, bool)> = frame.bodies().iter().map(|b| (b.id, b.tracked)).collect();
    assert_eq!(ids, [(1, true), (2, false), (3, true)]);
    for (id, pose) in [(1, platform), (3, base)] {
        let decoded = frame.body(id).unwrap().pose().unwrap();
        for (a, b) in decoded.iter().zip(&pose) {
            assert!((a - b).abs() < 2e-6, "body {id}: {decoded:?} vs {pose:?}");
        }
    }
}

#[test]
fn other_components_are_skipped_and_the_residual_variant_read() {
    let bytes = data_packet(5, 6, &[Some([0.0; 6])]);
    // Rewrite as 6D with residual, and put a 3D component (type 1, no markers) before it.
    let mut payload = bytes[8..24].to_vec();
    payload[12..16].copy_from_slice(&2u32.to_le_bytes());
    payload.extend_from_slice(&16u32.to_le_bytes());
    payload.extend_from_slice(&1u32.to_le_bytes());
    payload.extend_from_slice(&[0u8; 8]);
    let six_d = &bytes[24 + 8..];
    payload.extend_from_slice(&((six_d.len() + 12) as u32).to_le_bytes());
    payload.extend_from_slice(&QTM_COMPONENT_6D_RESIDUAL.to_le_bytes());
    payload.extend_from_slice(six_d);
    payload.extend_from_slice(&0.5f32.to_le_bytes());
    let mut frame = MocapFrame::default();
    let info = decode_data(&payload, &mut frame).unwrap();
    assert_eq!(info.skipped_components, 1);
    assert_eq!(frame.body(1).unwrap().pose().unwrap(), [0.0; 6]);
}

#[test]
fn damaged_packets_are_refused_with_their_codes_and_leave_no_bodies() {
    let good = data_packet(1, 2, &[Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])]);
    let payload = &good[8..];
    let mut frame = MocapFrame::default();
    let mut code = |bytes: &[u8]| {
        let error = decode_data(bytes, &mut frame).unwrap_err();
        assert!(frame.bodies().is_empty());
        error.code()
    };
    assert_eq!(code(&payload[..10]), "truncated_data");
    assert_eq!(code(&payload[..payload.len() - 1]), "truncated_component");
    let mut extra = payload.to_vec();
    extra.push(0);
    assert_eq!(code(&extra), "trailing_bytes");
    let set = |at: usize, bytes: &[u8]| {
        let mut p = payload.to_vec();
        p[at..at + bytes.len()].copy_from_slice(bytes);
        p
    };
    assert_eq!(code(&set(16, &4u32.to_le_bytes())), "component_too_short");
    assert_eq!(code(&set(24, &2u32.to_le_bytes())), "body_count_mismatch");
    assert_eq!(code(&set(20, &6u32.to_le_bytes())), "no_6d_component");
    assert_eq!(code(&set(0, &u64::MAX.to_le_bytes())), "timestamp_range");
    assert_eq!(code(&set(32, &f32::NAN.to_le_bytes())), "partial_nan");
    assert_eq!(code(&set(32, &f32::INFINITY.to_le_bytes())), "non_finite");
    assert_eq!(code(&set(44, &2.0f32.to_le_bytes())), "not_a_rotation");
    // A reflection: the first column negated.
    let mirrored = set(44, &(-1.0f32).to_le_bytes());
    assert_eq!(code(&mirrored), "not_a_rotation");
    let mut two = payload.to_vec();
    two[12..16].copy_from_slice(&2u32.to_le_bytes());
    two.extend_from_slice(&payload[16..]);
    assert_eq!(code(&two), "duplicate_6d");
}

#[test]
fn framing_waits_for_a_whole_packet_and_refuses_a_header_that_cannot_be_one() {
    let bytes = packet(QtmPacketType::Command as u32, b"QTM RT Interface connected\0");
    for cut in 0..bytes.len() {
        assert_eq!(split_packet(&bytes[..cut], 1024), Ok(None));
    }
    let (packet, len) = split_packet(&bytes, 1024).unwrap().unwrap();
    assert_eq!((packet.packet_type, len), (QtmPacketType::Command, bytes.len()));
    assert_eq!(packet_text(packet.payload), Ok(QTM_WELCOME));
    let code = |bytes: &[u8]| split_packet(bytes, 1024).unwrap_err().code();
    assert_eq!(code(&[4, 0, 0, 0, 1, 0, 0, 0]), "packet_too_short");
    assert_eq!(code(&[0, 0, 1, 0, 3, 0, 0, 0]), "packet_too_long");
    assert_eq!(code(&[8, 0, 0, 0, 10, 0, 0, 0]), "unknown_packet_type");
    // A big-endian stream (port 22224): its type reads as 2²⁴.
    assert_eq!(code(&[0, 0, 0, 35, 0, 0, 0, 1]), "unknown_packet_type");
}

#[test]
fn commands_text_and_events_round_trip() {
    let mut out = [0u8; 32];
    let len = encode_command("Version 1.22", &mut out).unwrap();
    let (packet, used) = split_packet(&out[..len], 64).unwrap().unwrap();
    assert_eq!((used, packet_text(packet.payload)), (len, Ok("Version 1.22")));
    assert_eq!(encode_command(&"x".repeat(30), &mut out).unwrap_err().code(), "command_too_long");
    assert_eq!(packet_text(b"no nul").unwrap_err().code(), "not_text");
    assert_eq!(packet_text(b"\xff\0").unwrap_err().code(), "not_text");
    assert_eq!(decode_event(&[12]), Ok(QtmEvent::QtmShuttingDown));
    assert!(QtmEvent::QtmShuttingDown.invalidates_bodies() && !QtmEvent::CaptureSaved.invalidates_bodies());
    assert_eq!(decode_event(&[0]).unwrap_err().code(), "unknown_event");
    assert_eq!(decode_event(&[1, 2]).unwrap_err().code(), "event_length");
}

#[test]
fn body_names_come_in_order_unescaped() {
    let xml = "<QTM_Parameters_Ver_1.22><The_3D><Label><Name>m1</Name></Label></The_3D>\
               <The_6D><Bodies>3</Bodies><Body><Name>Platform</Name><Enabled>true</Enabled>\
               <Points><Point X=\"1\" Y=\"2\" Z=\"3\"/></Points></Body>\
               <Body><Name>Base &amp; stand &#65;&#x42;</Name></Body><Body></Body></The_6D>\
               </QTM_Parameters_Ver_1.22>";
    let names: Vec<String> = six_dof_body_names(xml).unwrap().map(|n| n.to_string()).collect();
    assert_eq!(names, ["Platform", "Base & stand AB", ""]);
    let odd = QtmBodyName { raw: "a&b;&amp" }.to_string();
    assert_eq!(odd, "a&b;&amp");
    assert_eq!(six_dof_body_names("<QTM/>").unwrap_err().code(), "no_6d_parameters");
    assert_eq!(six_dof_body_names("<The_6D><Bodies>0</Bodies></The_6D>").unwrap().count(), 0);
}

#[test]
fn every_code_is_listed() {
    assert_eq!(QTM_ERROR_CODES.len(), 19);
    assert!(QTM_ERROR_CODES.contains(&"duplicate_6d") && QTM_ERROR_CODES.contains(&"no_6d_parameters"));
    assert_eq!(QtmError::NotText.code(), "not_text");
}
