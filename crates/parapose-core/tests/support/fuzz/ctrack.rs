//! The ASCII frame stream decoder's target ([`CtrackStreamTarget`]).
//!
//! An input is a stream of up to 12 pieces — intact frames (edge values among their fields),
//! frames with up to three mutations (bit flip, byte replacement, truncation, extension, a splice
//! with another frame, a field set to an edge text or to random text of the frame's alphabet, a
//! line deleted or repeated, a carriage return), splices of two frames, garbage (uniform or of the
//! frame's alphabet) and header lines — in radians or degrees, under the default or narrow
//! bounds, fed in chunks of random sizes or one byte at a time ([`CtrackDecoder::push`]).
//!
//! Checked against the oracle ([`super::ctrack_oracle`]): byte-wise, every event is the oracle's
//! window (its offset and its verdict, the error's fields included); chunk-wise, after every
//! chunk the poses so far, `frames`, `rejected_frames` and `last_error` are the oracle's and
//! every byte fed is in a frame, dropped or buffered; at the end all four counts and the
//! buffered bytes are the oracle's. Every intact frame is decoded, and re-encodes to its own
//! bytes. Every accepted pose is finite and within the bounds, and its re-encoding is a fixed
//! point within half a quantisation step.

use arbitrary::{Result, Unstructured};
use parapose_core::protocol::{
    AngleUnit, CtrackDecoder, CtrackEncoder, CtrackEvent, CtrackFormat, CtrackStats, PoseBounds,
    ProtocolError, CTRACK_FRAME_LEN, CTRACK_HEADER,
};

use super::ctrack_oracle::{self, Scan};
use super::mutate::{f64_value, garbage, mutate_bytes, MAX_INPUT_LEN};
use super::{counted, ensure, FuzzTarget, Tally, Violation};

/// A line: a field and its newline, bytes.
const LINE_LEN: usize = 11;
/// Stop adding pieces past this many bytes.
const STREAM_TARGET_LEN: usize = 1200;

/// Narrow bounds, a robot's workspace and a margin: more frames are implausible.
const NARROW_BOUNDS: PoseBounds =
    PoseBounds { position_min_m: [-0.2, -0.2, 0.0], position_max_m: [0.2, 0.2, 0.4], max_abs_angle_rad: 0.5 };

/// Fields that reach the parser's edges: NaN, infinities, exponents, signs and points in odd
/// places, the header's zeros, blanks, the largest values, and text the decoder reads although
/// the encoder never writes it.
const EDGE_FIELDS: [&[u8; 10]; 20] = [
    b"       nan",
    b"       NaN",
    b"       inf",
    b"      -inf",
    b"    1.0e-3",
    b"0000000000",
    b"          ",
    b"         .",
    b"        +.",
    b"   +-1.000",
    b"  1.000.00",
    b"99999.9999",
    b"-9999.9999",
    b"9999999999",
    b"      -0.0",
    b"        .5",
    b"        5.",
    b"   +1.5000",
    b"0.00000001",
    b"  5000.000",
];

/// The bytes of a frame.
const ALPHABET: &[u8] = b"0000000000 \n\n.-+0123456789";

/// The fuzz target of [`CtrackDecoder`].
pub struct CtrackStreamTarget {
    stream: Vec<u8>,
    /// Offsets of the intact frames the oracle accepts on their own.
    intact: Vec<usize>,
    /// What the decoder did, recorded without allocating (the buffers are reserved).
    events: Vec<(usize, CtrackEvent)>,
    poses: Vec<[f64; 6]>,
    snapshots: Vec<Snapshot>,
}

/// The decoder after one chunk.
#[derive(Clone, Copy, Debug)]
struct Snapshot {
    fed: usize,
    poses: usize,
    stats: CtrackStats,
    buffered: usize,
    last_error: Option<ProtocolError>,
}

impl Default for CtrackStreamTarget {
    fn default() -> Self {
        Self {
            stream: Vec::with_capacity(MAX_INPUT_LEN),
            intact: Vec::with_capacity(MAX_INPUT_LEN / CTRACK_FRAME_LEN + 1),
            events: Vec::with_capacity(MAX_INPUT_LEN),
            poses: Vec::with_capacity(MAX_INPUT_LEN / CTRACK_FRAME_LEN + 1),
            snapshots: Vec::with_capacity(MAX_INPUT_LEN),
        }
    }
}

/// A pose to encode: plausible components, edge values among them; `None` when the encoder
/// refuses it (NaN, or too wide for the field).
fn frame_of(u: &mut Unstructured<'_>, format: CtrackFormat) -> Result<Option<[u8; CTRACK_FRAME_LEN]>> {
    let mut pose = [0.0; 6];
    for (index, value) in pose.iter_mut().enumerate() {
        *value = f64_value(u, if index < 3 { 0.3 } else { 0.6 })?;
    }
    let mut frame = [0u8; CTRACK_FRAME_LEN];
    Ok(CtrackEncoder::new(format).encode(&pose, &mut frame).ok().map(|()| frame))
}

/// One mutation of a frame's bytes.
fn mutate_frame(u: &mut Unstructured<'_>, frame: &mut Vec<u8>, other: &[u8]) -> Result<()> {
    let lines = frame.len() / LINE_LEN;
    match u.int_in_range(0u8..=4)? {
        0 if lines > 1 => {
            let start = LINE_LEN * u.int_in_range(1..=lines - 1)?;
            let mut text = **u.choose(&EDGE_FIELDS)?;
            if u.ratio(1u8, 2)? {
                for byte in &mut text {
                    *byte = *u.choose(b" +-.0123456789")?;
                }
            }
            frame[start..start + LINE_LEN - 1].copy_from_slice(&text);
        }
        1 if lines > 0 => {
            // Delete a line, or repeat it: the frame's syntax cannot see either.
            let start = LINE_LEN * u.choose_index(lines)?;
            let line: Vec<u8> = frame[start..start + LINE_LEN].to_vec();
            if u.ratio(1u8, 2)? {
                frame.drain(start..start + LINE_LEN);
            } else {
                frame.splice(start..start, line);
            }
        }
        2 if lines > 0 => {
            let newline = LINE_LEN * u.choose_index(lines)? + LINE_LEN - 1;
            frame.insert(newline, b'\r');
        }
        _ => mutate_bytes(u, frame, other)?,
    }
    Ok(())
}

/// The input stream, into `target.stream`; the intact frames' offsets into `target.intact`.
fn stream_input(
    u: &mut Unstructured<'_>,
    format: CtrackFormat,
    bounds: &PoseBounds,
    target: &mut CtrackStreamTarget,
) -> Result<()> {
    let (stream, intact) = (&mut target.stream, &mut target.intact);
    for _ in 0..u.int_in_range(1u8..=12)? {
        if stream.len() > STREAM_TARGET_LEN {
            break;
        }
        match u.int_in_range(0u8..=9)? {
            0..=3 => {
                if let Some(frame) = frame_of(u, format)? {
                    if ctrack_oracle::frame(&frame, format, bounds).is_ok() {
                        intact.push(stream.len());
                    }
                    stream.extend_from_slice(&frame);
                }
            }
            4..=5 => {
                if let (Some(frame), Some(other)) = (frame_of(u, format)?, frame_of(u, format)?) {
                    let mut bytes = frame.to_vec();
                    for _ in 0..u.int_in_range(1u8..=3)? {
                        mutate_frame(u, &mut bytes, &other)?;
                    }
                    stream.extend_from_slice(&bytes);
                }
            }
            6 => {
                if let (Some(head), Some(tail)) = (frame_of(u, format)?, frame_of(u, format)?) {
                    stream.extend_from_slice(&head[..u.int_in_range(0..=CTRACK_FRAME_LEN)?]);
                    stream.extend_from_slice(&tail[u.int_in_range(0..=CTRACK_FRAME_LEN)?..]);
                }
            }
            7..=8 => garbage(u, ALPHABET, 120, stream)?,
            _ => stream.extend_from_slice(&CTRACK_HEADER),
        }
    }
    Ok(())
}

impl CtrackStreamTarget {
    /// Feeds the stream in chunks of random sizes (`chunked`) or byte by byte, recording.
    fn decode(&mut self, decoder: &mut CtrackDecoder, chunk_sizes: &[usize; 8], chunked: bool) {
        let stream = &self.stream;
        let (events, poses, snapshots) = (&mut self.events, &mut self.poses, &mut self.snapshots);
        if !chunked {
            for (offset, &byte) in stream.iter().enumerate() {
                if let Some(event) = decoder.push(byte) {
                    events.push((offset, event));
                }
            }
            return;
        }
        let mut fed = 0;
        for &size in chunk_sizes.iter().cycle() {
            if fed == stream.len() {
                break;
            }
            let end = stream.len().min(fed + size);
            decoder.feed(&stream[fed..end], |pose| poses.push(pose));
            fed = end;
            snapshots.push(Snapshot {
                fed,
                poses: poses.len(),
                stats: decoder.stats(),
                buffered: decoder.buffered(),
                last_error: decoder.last_error(),
            });
        }
    }

    /// Byte-wise: each event is the oracle's window, in order.
    fn check_events(&self, scan: &Scan, tally: &mut Tally) -> std::result::Result<(), Violation> {
        ensure(self.events.len() == scan.windows.len(), || {
            format!("{} events, the oracle judges {} windows", self.events.len(), scan.windows.len())
        })?;
        for ((offset, event), window) in self.events.iter().zip(&scan.windows) {
            let start = offset + 1 - CTRACK_FRAME_LEN;
            ensure(start == window.start && same_verdict(event, &window.verdict), || {
                format!("event {event:?} of the window at {start}; the oracle: {window:?}")
            })?;
            if let Err(error) = event {
                tally.refuse(error);
            }
        }
        Ok(())
    }

    /// Chunk-wise: after each chunk, what the oracle says of the bytes fed so far.
    fn check_snapshots(&self, scan: &Scan, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let poses = scan.poses();
        ensure(
            self.poses.len() == poses.len() && self.poses.iter().zip(&poses).all(|(a, b)| same_pose(a, b)),
            || format!("decoded {:?}; the oracle: {poses:?}", self.poses),
        )?;
        // The windows complete within the bytes fed so far, counted as the snapshots advance.
        let (mut done, mut frames, mut last_error) = (0, 0, None);
        for snapshot in &self.snapshots {
            while let Some(window) =
                scan.windows.get(done).filter(|w| w.start + CTRACK_FRAME_LEN <= snapshot.fed)
            {
                match window.verdict {
                    Ok(_) => frames += 1,
                    Err(error) => last_error = Some(error),
                }
                done += 1;
            }
            let stats = snapshot.stats;
            let accounted =
                CTRACK_FRAME_LEN as u64 * stats.frames + stats.dropped_bytes + snapshot.buffered as u64;
            ensure(
                snapshot.poses == frames
                    && stats.frames == frames as u64
                    && stats.rejected_frames == (done - frames) as u64
                    && snapshot.last_error == last_error
                    && accounted == snapshot.fed as u64
                    && snapshot.buffered < CTRACK_FRAME_LEN,
                || {
                    format!(
                        "after {} bytes: {snapshot:?}; the oracle: {frames} frames of {done} windows",
                        snapshot.fed
                    )
                },
            )?;
        }
        for window in &scan.windows {
            if let Err(error) = &window.verdict {
                tally.refuse(error);
            }
        }
        Ok(())
    }

    /// What comes out: finite, within the bounds, its re-encoding a fixed point; every intact
    /// frame decoded to its own bytes.
    fn check_poses(
        &self,
        scan: &Scan,
        format: CtrackFormat,
        bounds: &PoseBounds,
    ) -> std::result::Result<(), Violation> {
        let encoder = CtrackEncoder::new(format);
        let mut canonical = [0u8; CTRACK_FRAME_LEN];
        let mut again = [0u8; CTRACK_FRAME_LEN];
        for window in &scan.windows {
            let Ok(pose) = window.verdict else { continue };
            ensure(within(&pose, bounds), || format!("accepted {pose:?}, outside {bounds:?} or not finite"))?;
            encoder
                .encode(&pose, &mut canonical)
                .map_err(|error| format!("{pose:?} does not re-encode: {error}"))?;
            let decoded = ctrack_oracle::frame(&canonical, format, bounds);
            let close = decoded.is_ok_and(|decoded| {
                (0..6).all(|i| (decoded[i] - pose[i]).abs() <= 0.5 * format.step_si(i) * (1.0 + 1e-9) + 1e-15)
                    && encoder.encode(&decoded, &mut again).is_ok()
                    && again == canonical
            });
            ensure(close, || format!("{pose:?} re-encodes to {canonical:?}, which is not a fixed point"))?;
            if self.intact.contains(&window.start) {
                let original = &self.stream[window.start..window.start + CTRACK_FRAME_LEN];
                ensure(canonical[..] == *original, || {
                    format!("intact frame at {} re-encodes otherwise", window.start)
                })?;
            }
        }
        for &start in &self.intact {
            ensure(scan.windows.iter().any(|w| w.start == start && w.verdict.is_ok()), || {
                format!("the intact frame at {start} was not decoded")
            })?;
        }
        Ok(())
    }
}

/// Whether every component is finite and within `bounds`, by direct comparison.
fn within(pose: &[f64; 6], bounds: &PoseBounds) -> bool {
    pose.iter().enumerate().all(|(index, &value)| {
        let (min, max) = if index < 3 {
            (bounds.position_min_m[index], bounds.position_max_m[index])
        } else {
            (-bounds.max_abs_angle_rad, bounds.max_abs_angle_rad)
        };
        value.is_finite() && min <= value && value <= max
    })
}

fn same_pose(a: &[f64; 6], b: &[f64; 6]) -> bool {
    a.map(f64::to_bits) == b.map(f64::to_bits)
}

fn same_verdict(a: &CtrackEvent, b: &CtrackEvent) -> bool {
    match (a, b) {
        (Ok(a), Ok(b)) => same_pose(a, b),
        (Err(a), Err(b)) => a == b,
        _ => false,
    }
}

impl FuzzTarget for CtrackStreamTarget {
    fn name(&self) -> &'static str {
        "ctrack_stream"
    }
    fn input_bytes(&self) -> usize {
        4096
    }
    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let angle_unit = if u.ratio(1u8, 3).unwrap_or(false) { AngleUnit::Deg } else { AngleUnit::Rad };
        let format = CtrackFormat { angle_unit };
        let bounds = if u.ratio(1u8, 3).unwrap_or(false) { NARROW_BOUNDS } else { PoseBounds::DEFAULT };
        let chunked = u.ratio(1u8, 2).unwrap_or(true);
        let chunk_sizes: [usize; 8] = std::array::from_fn(|_| {
            let size = u.int_in_range(0u8..=2).unwrap_or(0);
            let range = [1..=1, 1..=11, 1..=200][usize::from(size)].clone();
            u.int_in_range(range).unwrap_or(1)
        });
        self.events.clear();
        self.poses.clear();
        self.snapshots.clear();
        self.stream.clear();
        self.intact.clear();
        // Bytes that ran out while the stream was built leave it as built so far.
        let _ = stream_input(u, format, &bounds, self);

        let mut decoder =
            CtrackDecoder::new(format, bounds).map_err(|error| format!("bounds refused: {error}"))?;
        counted(tally, || self.decode(&mut decoder, &chunk_sizes, chunked));
        tally.bytes += self.stream.len() as u64;

        let scan = ctrack_oracle::scan(&self.stream, format, &bounds);
        tally.accepted += scan.frames();
        if chunked {
            self.check_snapshots(&scan, tally)?;
        } else {
            self.check_events(&scan, tally)?;
        }
        let stats = decoder.stats();
        let expected = CtrackStats {
            frames: scan.frames(),
            dropped_bytes: scan.dropped_bytes(self.stream.len()),
            rejected_frames: scan.rejected_frames(),
            resyncs: scan.resyncs,
        };
        ensure(stats == expected && decoder.buffered() == scan.buffered, || {
            format!(
                "ended with {stats:?}, {} buffered; the oracle: {expected:?}, {}",
                decoder.buffered(),
                scan.buffered
            )
        })?;
        self.check_poses(&scan, format, &bounds)
    }
}
