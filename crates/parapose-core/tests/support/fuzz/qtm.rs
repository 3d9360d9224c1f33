//! The QTM RT decoder's target ([`QtmStreamTarget`]).
//!
//! An input is a TCP stream of up to 10 packets — data packets with a 6D (or 6D-with-residual)
//! component among other components, bodies tracked (a random rotation, edge positions),
//! untracked (all NaN) or damaged (one value NaN, infinite, the matrix scaled or mirrored);
//! command, error and XML text; events; "no more data" — each with up to three mutations (a
//! header's size or type, a component's size or type, the body count, the timestamp, the
//! component count, or a byte-level one), and half of the time the 6D parameters' XML built
//! from random names and entities. The stream is split into packets fed in chunks of random
//! sizes, as the reader does ([`split_packet`] on a growing buffer), and every packet decoded.
//!
//! Checked against an oracle written from the layout (`qtm.rs`'s module doc): the chunked split
//! gives the whole stream's packets and its framing error; each packet's verdict (its bodies,
//! frame number and capture time, or its error code) is the oracle's; an accepted frame's
//! bodies are finite with a unit quaternion whose matrix is the packet's within f32 rounding.
//! The XML's names are the generated ones, unescaped.

use std::fmt::Write as _;

use arbitrary::{Result, Unstructured};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion};
use parapose_core::protocol::{
    decode_data, decode_event, packet_text, six_dof_body_names, split_packet, MocapFrame, QtmError,
    QtmPacketType, MOCAP_MAX_BODIES,
};

use super::mutate::mutate_bytes;
use super::{counted, ensure, FuzzTarget, Tally, Violation};

/// The reader's limit in this target (small, so that sizes past it are drawn).
const MAX_PACKET: usize = 4096;

/// The decoder's target, with buffers reused across inputs.
#[derive(Default)]
pub struct QtmStreamTarget {
    stream: Vec<u8>,
    buffer: Vec<u8>,
    /// The chunked split's packets: (type, payload).
    packets: Vec<(QtmPacketType, Vec<u8>)>,
}

fn le32(v: u32) -> [u8; 4] {
    v.to_le_bytes()
}

fn header(size: usize, packet_type: u32) -> Vec<u8> {
    [le32(size as u32), le32(packet_type)].concat()
}

/// 12 values of one body.
fn body_values(u: &mut Unstructured<'_>) -> Result<[f32; 12]> {
    let kind = u.int_in_range(0u8..=9)?;
    if kind == 0 {
        return Ok([f32::NAN; 12]);
    }
    let q = Quaternion::new(
        u.int_in_range(-100i32..=100)? as f64,
        u.int_in_range(-100i32..=100)? as f64,
        u.int_in_range(-100i32..=100)? as f64,
        u.int_in_range(-100i32..=100)? as f64 + 0.5,
    );
    let r = UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner();
    let edges = [0.0f32, -0.0, 1e-30, f32::MAX, f32::MIN, 4999.0, -12345.5];
    let mut values = [0f32; 12];
    for value in &mut values[..3] {
        *value = if u.ratio(1u8, 4)? {
            *u.choose(&edges)?
        } else {
            u.int_in_range(-5_000_000i32..=5_000_000)? as f32 / 1e3
        };
    }
    for (i, value) in r.as_slice().iter().enumerate() {
        values[3 + i] = *value as f32;
    }
    match kind {
        1 => values[u.choose_index(12)?] = f32::NAN,
        2 => values[u.choose_index(12)?] = if u.ratio(1u8, 2)? { f32::INFINITY } else { f32::NEG_INFINITY },
        3 => values[3 + u.choose_index(9)?] *= 1.01,
        4 => {
            for value in &mut values[3..6] {
                *value = -*value;
            }
        }
        _ => {}
    }
    Ok(values)
}

fn component(component_type: u32, data: &[u8]) -> Vec<u8> {
    [header(data.len() + 8, component_type), data.to_vec()].concat()
}

fn data_payload(u: &mut Unstructured<'_>) -> Result<Vec<u8>> {
    let residual = u.ratio(1u8, 4)?;
    let bodies = u.int_in_range(0usize..=5)?;
    let mut six_d = [le32(bodies as u32).to_vec(), u.arbitrary::<[u8; 4]>()?.to_vec()].concat();
    for _ in 0..bodies {
        for v in body_values(u)? {
            six_d.extend_from_slice(&v.to_le_bytes());
        }
        if residual {
            six_d.extend_from_slice(&1.5f32.to_le_bytes());
        }
    }
    let mut components = vec![component(if residual { 11 } else { 5 }, &six_d)];
    for _ in 0..u.int_in_range(0u8..=2)? {
        let other = component(*u.choose(&[1u32, 2, 3, 6, 7, 17, 5])?, &[0u8; 12][..u.int_in_range(0..=12)?]);
        let at = u.int_in_range(0..=components.len())?;
        components.insert(at, other);
    }
    let timestamp: u64 = match u.int_in_range(0u8..=5)? {
        0 => u64::MAX / 1000 + u.int_in_range(0u64..=1)?,
        1 => u.arbitrary()?,
        _ => u.int_in_range(0u64..=1 << 40)?,
    };
    let mut payload = [timestamp.to_le_bytes().to_vec(), le32(u.arbitrary()?).to_vec()].concat();
    payload.extend_from_slice(&le32(components.len() as u32));
    payload.extend(components.concat());
    Ok(payload)
}

/// One packet (before mutations).
fn packet_of(u: &mut Unstructured<'_>) -> Result<Vec<u8>> {
    let (packet_type, payload) = match u.int_in_range(0u8..=9)? {
        0 => (1u32, b"Version set to 1.22\0".to_vec()),
        1 => (0, b"Parse error\0".to_vec()),
        2 => (6, vec![u.int_in_range(0u8..=18)?]),
        3 => (4, Vec::new()),
        4 => (2, b"<The_6D><Body><Name>P</Name></Body></The_6D>\0".to_vec()),
        _ => (3, data_payload(u)?),
    };
    Ok([header(payload.len() + 8, packet_type), payload].concat())
}

/// A mutation of a packet's structure (offsets of the data layout), or a byte-level one.
fn mutate(u: &mut Unstructured<'_>, packet: &mut Vec<u8>, other: &[u8]) -> Result<()> {
    let set = |packet: &mut Vec<u8>, at: usize, value: u32| {
        if let Some(field) = packet.get_mut(at..at + 4) {
            field.copy_from_slice(&value.to_le_bytes());
        }
    };
    let len = packet.len() as u32;
    match u.int_in_range(0u8..=7)? {
        0 => set(
            packet,
            0,
            *u.choose(&[0, 7, 8, len.saturating_sub(1), len + 1, MAX_PACKET as u32 + 1, u32::MAX])?,
        ),
        1 => set(packet, 4, *u.choose(&[0, 2, 3, 5, 9, 10, 1 << 24])?),
        2 => set(packet, 24, u.int_in_range(0u32..=12)?), // the first component's size
        3 => set(packet, 28, *u.choose(&[1u32, 5, 6, 11])?), // its type
        4 => set(packet, 32, u.int_in_range(0u32..=7)?),  // its body count (a 6D first)
        5 => set(packet, 20, u.int_in_range(0u32..=3)?),  // the component count
        _ => mutate_bytes(u, packet, other)?,
    }
    Ok(())
}

/// What the oracle says of a data payload: the bodies (id, tracked, x, y, z m, column-ordered
/// matrix) with the frame number and capture time, or the error code.
type DataVerdict = std::result::Result<(u64, u64, Vec<(i32, bool, [f64; 3], Matrix3<f64>)>), &'static str>;

fn oracle_data(p: &[u8]) -> DataVerdict {
    let u32_at = |at: usize| p.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().unwrap()));
    if p.len() < 16 {
        return Err("truncated_data");
    }
    let timestamp = u64::from_le_bytes(p[..8].try_into().unwrap());
    let capture = timestamp.checked_mul(1000).ok_or("timestamp_range")?;
    let (frame, count) = (u32_at(8).unwrap(), u32_at(12).unwrap());
    let mut bodies = None;
    let mut at = 16usize;
    for _ in 0..count {
        let (Some(size), Some(kind)) = (u32_at(at), u32_at(at + 4)) else {
            return Err("truncated_component");
        };
        if size < 8 {
            return Err("component_too_short");
        }
        let end = at + size as usize;
        if end > p.len() {
            return Err("truncated_component");
        }
        if kind == 5 || kind == 11 {
            if bodies.is_some() {
                return Err("duplicate_6d");
            }
            let stride = if kind == 5 { 48 } else { 52 };
            let data = &p[at + 8..end];
            let n = if data.len() >= 8 {
                u32::from_le_bytes(data[..4].try_into().unwrap()) as u64
            } else {
                u64::MAX
            };
            if n == u64::MAX || n * stride as u64 + 8 != data.len() as u64 {
                return Err("body_count_mismatch");
            }
            let mut list = Vec::new();
            for (i, body) in data[8..].chunks(stride).enumerate() {
                let v: Vec<f64> = (0..12)
                    .map(|k| f32::from_le_bytes(body[4 * k..4 * k + 4].try_into().unwrap()) as f64)
                    .collect();
                let id = i as i32 + 1;
                let nans = v.iter().filter(|x| x.is_nan()).count();
                if nans == 12 {
                    list.push((id, false, [0.0; 3], Matrix3::identity()));
                    continue;
                }
                if nans > 0 {
                    return Err("partial_nan");
                }
                if v.iter().any(|x| x.is_infinite()) {
                    return Err("non_finite");
                }
                let m = Matrix3::new(v[3], v[6], v[9], v[4], v[7], v[10], v[5], v[8], v[11]);
                let off = (m.transpose() * m - Matrix3::identity()).abs().max();
                if off > 1e-3 || m.determinant() <= 0.0 {
                    return Err("not_a_rotation");
                }
                list.push((id, true, [v[0] / 1000.0, v[1] / 1000.0, v[2] / 1000.0], m));
            }
            bodies = Some(list);
        }
        at = end;
    }
    if at < p.len() {
        return Err("trailing_bytes");
    }
    Ok((u64::from(frame), capture, bodies.ok_or("no_6d_component")?))
}

/// The whole stream's packets and its framing error, by the layout.
fn oracle_split(stream: &[u8]) -> (Vec<(u32, &[u8])>, Option<&'static str>) {
    let mut packets = Vec::new();
    let mut at = 0;
    while stream.len() - at >= 8 {
        let size = u32::from_le_bytes(stream[at..at + 4].try_into().unwrap()) as usize;
        let kind = u32::from_le_bytes(stream[at + 4..at + 8].try_into().unwrap());
        if size < 8 {
            return (packets, Some("packet_too_short"));
        }
        if kind > 9 {
            return (packets, Some("unknown_packet_type"));
        }
        if size > MAX_PACKET {
            return (packets, Some("packet_too_long"));
        }
        if stream.len() - at < size {
            break;
        }
        packets.push((kind, &stream[at + 8..at + size]));
        at += size;
    }
    (packets, None)
}

/// The names' XML: `<The_6D>` with bodies named from random pieces, and the names expected.
fn xml_of(u: &mut Unstructured<'_>) -> Result<(String, Vec<String>)> {
    const PIECES: [(&str, &str); 8] = [
        ("a", "a"),
        ("Plat", "Plat"),
        ("&amp;", "&"),
        ("&lt;", "<"),
        ("&#65;", "A"),
        ("&#x263a;", "☺"),
        ("&bad;", "&bad;"),
        (" ", " "),
    ];
    let mut xml =
        String::from("<QTM_Parameters_Ver_1.22><The_3D><Name>x</Name></The_3D><The_6D><Bodies>9</Bodies>");
    let mut names = Vec::new();
    for _ in 0..u.int_in_range(0u8..=4)? {
        let (mut raw, mut name) = (String::new(), String::new());
        for _ in 0..u.int_in_range(0u8..=4)? {
            let (r, n) = u.choose(&PIECES)?;
            raw.push_str(r);
            name.push_str(n);
        }
        let _ = write!(xml, "<Body><Name>{raw}</Name><Points><Point X=\"1\"/></Points></Body>");
        names.push(name);
    }
    xml.push_str("</The_6D></QTM_Parameters_Ver_1.22>");
    Ok((xml, names))
}

/// A `fmt::Write` into a fixed buffer (displaying a name must not allocate).
struct Fixed {
    bytes: [u8; 256],
    len: usize,
}

impl std::fmt::Write for Fixed {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        self.bytes.get_mut(self.len..end).ok_or(std::fmt::Error)?.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

fn code(error: QtmError) -> &'static str {
    error.code()
}

impl QtmStreamTarget {
    /// Split the stream as the reader does, in chunks; the framing error, if any.
    fn split(&mut self, chunks: &[usize; 6]) -> Option<QtmError> {
        let (stream, buffer, packets) = (&self.stream, &mut self.buffer, &mut self.packets);
        let mut fed = 0;
        for &size in chunks.iter().cycle() {
            let end = stream.len().min(fed + size);
            buffer.extend_from_slice(&stream[fed..end]);
            fed = end;
            loop {
                match split_packet(buffer, MAX_PACKET) {
                    Ok(Some((packet, len))) => {
                        packets.push((packet.packet_type, packet.payload.to_vec()));
                        buffer.drain(..len);
                    }
                    Ok(None) => break,
                    Err(error) => return Some(error),
                }
            }
            if fed == stream.len() {
                return None;
            }
        }
        None
    }

    fn check_packet(
        packet_type: QtmPacketType,
        payload: &[u8],
        frame: &mut MocapFrame,
        tally: &mut Tally,
    ) -> std::result::Result<(), Violation> {
        match packet_type {
            QtmPacketType::Data => {
                let got = counted(tally, || decode_data(payload, frame)).map_err(code);
                let want = oracle_data(payload);
                match (&got, &want) {
                    (Err(g), Err(w)) => {
                        ensure(g == w, || format!("refused {g}, the oracle {w}"))?;
                        tally.refuse_code(g);
                    }
                    (Ok(_), Ok((number, capture, bodies))) => {
                        tally.accepted += 1;
                        ensure(frame.frame_number == *number && frame.capture_ns == Some(*capture), || {
                            format!(
                                "frame {} at {:?}, the oracle {number} at {capture}",
                                frame.frame_number, frame.capture_ns
                            )
                        })?;
                        let kept = bodies.len().min(MOCAP_MAX_BODIES);
                        ensure(frame.bodies().len() == kept, || {
                            format!("{} bodies, the oracle {kept}", frame.bodies().len())
                        })?;
                        for (body, (id, tracked, position, matrix)) in frame.bodies().iter().zip(bodies) {
                            ensure(body.id == *id && body.tracked == *tracked, || {
                                format!("{body:?}, the oracle id {id}")
                            })?;
                            if !tracked {
                                continue;
                            }
                            let [w, x, y, z] = body.quaternion_wxyz;
                            let q = Quaternion::new(w, x, y, z);
                            let rotation =
                                UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner();
                            ensure(
                                body.position_m == *position
                                    && (q.norm() - 1.0).abs() < 1e-12
                                    && (rotation - matrix).abs().max() < 2e-3,
                                || format!("{body:?} is not the packet's {position:?} {matrix}"),
                            )?;
                        }
                    }
                    _ => return Err(format!("decoded {got:?}, the oracle {want:?}")),
                }
            }
            QtmPacketType::Event => match counted(tally, || decode_event(payload)) {
                Ok(event) => ensure(payload == [event as u8], || format!("event {event:?} of {payload:?}"))?,
                Err(error) => {
                    let want = if payload.len() != 1 { "event_length" } else { "unknown_event" };
                    ensure(error.code() == want, || format!("event refused {error}, expected {want}"))?;
                    tally.refuse_code(error.code());
                }
            },
            QtmPacketType::Command | QtmPacketType::Error | QtmPacketType::Xml => {
                let text = counted(tally, || packet_text(payload).map(str::len));
                let want = payload
                    .split_last()
                    .filter(|(last, _)| **last == 0)
                    .and_then(|(_, t)| std::str::from_utf8(t).ok());
                ensure(text.ok() == want.map(str::len), || format!("text {text:?} of {payload:?}"))?;
                if let Err(error) = text {
                    tally.refuse_code(error.code());
                }
            }
            _ => {}
        }
        Ok(())
    }
}

impl FuzzTarget for QtmStreamTarget {
    fn name(&self) -> &'static str {
        "qtm_stream"
    }
    fn input_bytes(&self) -> usize {
        4096
    }
    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let chunks: [usize; 6] = std::array::from_fn(|_| u.int_in_range(1usize..=300).unwrap_or(1));
        self.stream.clear();
        self.buffer.clear();
        self.packets.clear();
        let _ = (|| -> Result<()> {
            for _ in 0..u.int_in_range(1u8..=10)? {
                let (mut packet, other) = (packet_of(u)?, packet_of(u)?);
                for _ in 0..u.int_in_range(0u8..=3)? {
                    mutate(u, &mut packet, &other)?;
                }
                self.stream.extend(packet);
            }
            Ok(())
        })();
        tally.bytes += self.stream.len() as u64;
        let framing = self.split(&chunks);
        let (expected, expected_error) = oracle_split(&self.stream);
        ensure(framing.map(code) == expected_error, || {
            format!("framing {framing:?}, the oracle {expected_error:?}")
        })?;
        if let Some(error) = framing {
            tally.refuse_code(error.code());
        }
        ensure(
            self.packets.len() == expected.len()
                && self.packets.iter().zip(&expected).all(|((t, p), (k, q))| *t as u32 == *k && p == q),
            || format!("split {} packets, the oracle {}", self.packets.len(), expected.len()),
        )?;
        let mut frame = MocapFrame::default();
        for (packet_type, payload) in std::mem::take(&mut self.packets) {
            Self::check_packet(packet_type, &payload, &mut frame, tally)?;
        }
        if u.ratio(1u8, 2).unwrap_or(false) {
            let (xml, names) = xml_of(u).unwrap_or_default();
            let mut fixed = Fixed { bytes: [0; 256], len: 0 };
            let mut seen = 0;
            for (i, name) in six_dof_body_names(&xml).map_err(|e| e.to_string())?.enumerate() {
                fixed.len = 0;
                let shown = counted(tally, || write!(fixed, "{name}").is_ok());
                let text = std::str::from_utf8(&fixed.bytes[..fixed.len]).unwrap_or("?");
                ensure(shown && names.get(i).is_some_and(|n| n == text), || {
                    format!("name {text:?}, expected {names:?}")
                })?;
                seen += 1;
            }
            ensure(seen == names.len(), || format!("{seen} names of {names:?}"))?;
        }
        Ok(())
    }
}
