//! The thesis's ASCII tracker frame (thesis §5.2.2, docs/design.md §8): [`CtrackEncoder`] writes one
//! frame into a caller's `[u8; 77]`; [`CtrackDecoder`] is a byte-stream parser with a fixed
//! 77-byte buffer that resynchronises on the header, refuses malformed and implausible frames,
//! never panics and counts what it dropped ([`CtrackStats`]).
//!
//! A frame is the header `0000000000\n` and six lines, x, y, z (mm), alpha, beta, gamma (rad, or
//! degrees with [`AngleUnit::Deg`]), each exactly 10 characters of right-aligned fixed-point text
//! and `\n`. The API speaks SI (m, rad); the conversion to the wire's units is here. Fields carry
//! [`CtrackFormat::POSITION_DECIMALS`] decimals for mm and [`CtrackFormat::angle_decimals`] for
//! angles; the decoder reads any number of decimals.

use super::bounds::PoseBounds;
use super::ctrack_field::{field_range, format_field, parse_field, FieldFormatError, FIELD_WIDTH};
use super::error::ProtocolError;

/// Length of a frame, bytes: the header and six fields, each 11 bytes with its newline.
pub const CTRACK_FRAME_LEN: usize = 77;
/// The header line that starts every frame.
pub const CTRACK_HEADER: [u8; LINE_LEN] = *b"0000000000\n";
/// A field and its newline, bytes.
const LINE_LEN: usize = FIELD_WIDTH + 1;

/// Unit of the three angle fields on the wire (positions are always mm).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AngleUnit {
    /// Radians, 7 decimals (` 0.0174533`): the thesis's and the default.
    #[default]
    Rad,
    /// Degrees, 5 decimals (`   1.00000`).
    Deg,
}

/// The wire units of a frame. Both ends of a link must agree on it: nothing in the frame says
/// which unit its angles are in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CtrackFormat {
    /// Unit of alpha, beta, gamma.
    pub angle_unit: AngleUnit,
}

impl CtrackFormat {
    /// Decimals of the position fields (mm): a step of 0.1 µm.
    pub const POSITION_DECIMALS: u32 = 4;

    /// Decimals of the angle fields: 7 in rad (0.1 µrad), 5 in degrees (0.17 µrad).
    pub fn angle_decimals(self) -> u32 {
        match self.angle_unit {
            AngleUnit::Rad => 7,
            AngleUnit::Deg => 5,
        }
    }

    /// Decimals of field `index` (0-based, x … gamma).
    fn decimals(self, index: usize) -> u32 {
        if index < 3 {
            Self::POSITION_DECIMALS
        } else {
            self.angle_decimals()
        }
    }

    /// Wire units per SI unit of field `index`: 1000 mm/m, 1 or 180/π.
    fn wire_per_si(self, index: usize) -> f64 {
        match (index < 3, self.angle_unit) {
            (true, _) => 1000.0,
            (false, AngleUnit::Rad) => 1.0,
            (false, AngleUnit::Deg) => 180.0 / std::f64::consts::PI,
        }
    }

    /// The SI value of field `index` from its wire value (divides, so that mm → m is exact to
    /// the rounding of one division).
    fn to_si(self, index: usize, wire: f64) -> f64 {
        match (index < 3, self.angle_unit) {
            (true, _) => wire / 1000.0,
            (false, AngleUnit::Rad) => wire,
            (false, AngleUnit::Deg) => wire.to_radians(),
        }
    }

    /// Quantisation step of field `index` in SI units (m or rad): the round trip through a
    /// frame is exact to half of it.
    pub fn step_si(self, index: usize) -> f64 {
        10f64.powi(-(self.decimals(index) as i32)) / self.wire_per_si(index)
    }

    /// The representable range `(min, max)` of field `index`, SI (m or rad).
    pub fn range_si(self, index: usize) -> (f64, f64) {
        let (min, max) = field_range(self.decimals(index));
        (min / self.wire_per_si(index), max / self.wire_per_si(index))
    }
}

/// Writes poses as ASCII frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CtrackEncoder {
    format: CtrackFormat,
}

impl CtrackEncoder {
    /// An encoder for `format`.
    pub fn new(format: CtrackFormat) -> Self {
        Self { format }
    }

    /// The wire units.
    pub fn format(&self) -> CtrackFormat {
        self.format
    }

    /// Writes `pose` (x, y, z in m; alpha, beta, gamma in rad) as one frame into `out`.
    ///
    /// Errors: a NaN or infinite component ([`ProtocolError::NonFinite`]), or one too large for
    /// its 10 characters ([`ProtocolError::Unrepresentable`], with the range). `out` is left
    /// untouched on error. No allocation.
    pub fn encode(&self, pose: &[f64; 6], out: &mut [u8; CTRACK_FRAME_LEN]) -> Result<(), ProtocolError> {
        let mut frame = [b'\n'; CTRACK_FRAME_LEN];
        frame[..LINE_LEN].copy_from_slice(&CTRACK_HEADER);
        for (index, &value) in pose.iter().enumerate() {
            let start = LINE_LEN * (index + 1);
            let mut field = [0u8; FIELD_WIDTH];
            let wire = value * self.format.wire_per_si(index);
            format_field(wire, self.format.decimals(index), &mut field).map_err(|error| match error {
                FieldFormatError::NonFinite => ProtocolError::NonFinite { index: index as u8 },
                FieldFormatError::TooWide => {
                    let (min, max) = self.format.range_si(index);
                    let unit = if index < 3 { "m" } else { "rad" };
                    ProtocolError::Unrepresentable { index: index as u8, value, min, max, unit }
                }
            })?;
            frame[start..start + FIELD_WIDTH].copy_from_slice(&field);
        }
        *out = frame;
        Ok(())
    }
}

/// Counts of a decoder since it was made. Every byte fed is in exactly one of: an accepted frame
/// (`77 · frames`), `dropped_bytes`, or the buffer ([`CtrackDecoder::buffered`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CtrackStats {
    /// Frames accepted.
    pub frames: u64,
    /// Bytes discarded: garbage before a header, and the bytes of refused frames that did not
    /// turn out to start another frame.
    pub dropped_bytes: u64,
    /// Complete 77-byte frames refused (malformed, non-finite or implausible).
    pub rejected_frames: u64,
    /// Headers found after bytes had been discarded (including at the start of a stream joined
    /// mid-frame).
    pub resyncs: u64,
}

/// What one byte completed.
pub type CtrackEvent = Result<[f64; 6], ProtocolError>;

/// A streaming parser of ASCII frames with a fixed 77-byte buffer.
///
/// Feed it bytes in chunks of any size, as they arrive. It looks for the header; once it has one
/// it takes the next 66 bytes as the six fields and checks every newline, every field's syntax
/// and the plausibility bounds. A refused frame is counted and its bytes after the first are
/// searched again for a header, so a frame that starts inside a truncated or garbled one is
/// still found: no intact frame is ever lost, and decoding resumes with the first intact frame
/// after any garbage. No allocation, no panic, bounded work per byte (the header search shifts
/// an 11-byte prefix at most 11 times; a refused frame costs one pass over its 76 bytes).
#[derive(Clone, Debug)]
pub struct CtrackDecoder {
    format: CtrackFormat,
    bounds: PoseBounds,
    buffer: [u8; CTRACK_FRAME_LEN],
    len: usize,
    out_of_sync: bool,
    stats: CtrackStats,
    last_error: Option<ProtocolError>,
}

impl CtrackDecoder {
    /// A decoder of `format` that refuses poses outside `bounds` (refused when not valid).
    pub fn new(format: CtrackFormat, bounds: PoseBounds) -> Result<Self, ProtocolError> {
        Ok(Self::with_valid_bounds(format, bounds.validate()?))
    }

    /// A decoder with bounds already validated.
    const fn with_valid_bounds(format: CtrackFormat, bounds: PoseBounds) -> Self {
        Self {
            format,
            bounds,
            buffer: [0; CTRACK_FRAME_LEN],
            len: 0,
            out_of_sync: false,
            stats: CtrackStats { frames: 0, dropped_bytes: 0, rejected_frames: 0, resyncs: 0 },
            last_error: None,
        }
    }

    /// The wire units.
    pub fn format(&self) -> CtrackFormat {
        self.format
    }

    /// The plausibility bounds.
    pub fn bounds(&self) -> PoseBounds {
        self.bounds
    }

    /// The counts since the decoder was made.
    pub fn stats(&self) -> CtrackStats {
        self.stats
    }

    /// Bytes held: a partial header or a partial frame.
    pub fn buffered(&self) -> usize {
        self.len
    }

    /// Why the last refused frame was refused (`None` until one is).
    pub fn last_error(&self) -> Option<ProtocolError> {
        self.last_error
    }

    /// Forgets the buffered bytes (counted as dropped), e.g. after a port was reopened.
    pub fn clear(&mut self) {
        self.stats.dropped_bytes += self.len as u64;
        self.out_of_sync |= self.len > 0;
        self.len = 0;
    }

    /// Feeds `data`, calling `on_frame` with each accepted pose (m, rad) in order. Refused frames
    /// are counted in [`stats`](Self::stats) and the last one's reason kept in
    /// [`last_error`](Self::last_error). Returns the number of frames accepted.
    pub fn feed(&mut self, data: &[u8], mut on_frame: impl FnMut([f64; 6])) -> usize {
        let mut accepted = 0;
        for &byte in data {
            if let Some(Ok(pose)) = self.push(byte) {
                on_frame(pose);
                accepted += 1;
            }
        }
        accepted
    }

    /// Feeds one byte: `Some(Ok(pose))` when it completes an accepted frame, `Some(Err(why))`
    /// when it completes a refused one, `None` otherwise.
    pub fn push(&mut self, byte: u8) -> Option<CtrackEvent> {
        if self.len < LINE_LEN {
            self.push_header_byte(byte);
            return None;
        }
        self.buffer[self.len] = byte;
        self.len += 1;
        if self.len < CTRACK_FRAME_LEN {
            return None;
        }
        let frame = self.buffer;
        self.len = 0;
        match self.parse(&frame) {
            Ok(pose) => {
                self.stats.frames += 1;
                Some(Ok(pose))
            }
            Err(error) => {
                self.stats.rejected_frames += 1;
                self.last_error = Some(error);
                // The first byte goes; the other 76 may hold the start of the next frame. They
                // cannot complete a frame (that needs 77), so this does not recurse further.
                self.stats.dropped_bytes += 1;
                self.out_of_sync = true;
                for &replayed in &frame[1..] {
                    if self.len < LINE_LEN {
                        self.push_header_byte(replayed);
                    } else {
                        self.buffer[self.len] = replayed;
                        self.len += 1;
                    }
                }
                Some(Err(error))
            }
        }
    }

    /// Appends a byte while looking for the header, keeping the longest buffered suffix that is
    /// a prefix of the header (so a header is never missed, however the garbage before it ends).
    fn push_header_byte(&mut self, byte: u8) {
        self.buffer[self.len] = byte;
        self.len += 1;
        while self.len > 0 && self.buffer[..self.len] != CTRACK_HEADER[..self.len] {
            self.buffer.copy_within(1..self.len, 0);
            self.len -= 1;
            self.stats.dropped_bytes += 1;
            self.out_of_sync = true;
        }
        if self.len == LINE_LEN && self.out_of_sync {
            self.stats.resyncs += 1;
            self.out_of_sync = false;
        }
    }

    /// The pose of a complete frame whose header has been matched.
    fn parse(&self, frame: &[u8; CTRACK_FRAME_LEN]) -> Result<[f64; 6], ProtocolError> {
        let mut pose = [0.0; 6];
        for (index, value) in pose.iter_mut().enumerate() {
            let start = LINE_LEN * (index + 1);
            let newline = start + FIELD_WIDTH;
            if frame[newline] != b'\n' {
                return Err(ProtocolError::MissingNewline { offset: newline as u8, found: frame[newline] });
            }
            let mut field = [0u8; FIELD_WIDTH];
            field.copy_from_slice(&frame[start..newline]);
            let wire = parse_field(&field).ok_or(ProtocolError::MalformedField { index: index as u8 })?;
            *value = self.format.to_si(index, wire);
        }
        self.bounds.check(&pose)?;
        Ok(pose)
    }
}

impl Default for CtrackDecoder {
    /// Radians, default bounds.
    fn default() -> Self {
        Self::with_valid_bounds(CtrackFormat { angle_unit: AngleUnit::Rad }, PoseBounds::DEFAULT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frame of docs/design.md §8's rules written by hand (gamma is π to 7 decimals, on purpose).
    const KNOWN_FRAME: &[u8; CTRACK_FRAME_LEN] =
        b"0000000000\n  -12.3456\n    7.8901\n  198.5000\n 0.0174533\n-0.0175000\n 3.1415927\n";
    #[allow(clippy::approx_constant)]
    const KNOWN_POSE: [f64; 6] = [-0.0123456, 0.0078901, 0.1985, 0.0174533, -0.0175, 3.1415927];

    fn encode(pose: &[f64; 6]) -> [u8; CTRACK_FRAME_LEN] {
        let mut out = [0; CTRACK_FRAME_LEN];
        CtrackEncoder::default().encode(pose, &mut out).unwrap();
        out
    }

    fn decode_all(decoder: &mut CtrackDecoder, data: &[u8]) -> Vec<[f64; 6]> {
        let mut poses = Vec::new();
        decoder.feed(data, |pose| poses.push(pose));
        poses
    }

    #[test]
    fn the_encoder_writes_the_hand_written_frame() {
        assert_eq!(&encode(&KNOWN_POSE), KNOWN_FRAME);
    }

    #[test]
    fn degrees_use_five_decimals() {
        let mut out = [0; CTRACK_FRAME_LEN];
        let format = CtrackFormat { angle_unit: AngleUnit::Deg };
        CtrackEncoder::new(format).encode(&[0.0, 0.0, 0.0, 1f64.to_radians(), -0.5, 0.0], &mut out).unwrap();
        assert_eq!(&out[44..77], b"   1.00000\n -28.64789\n   0.00000\n");
        let mut decoder = CtrackDecoder::new(format, PoseBounds::DEFAULT).unwrap();
        let poses = decode_all(&mut decoder, &out);
        assert!((poses[0][4] + 0.5).abs() < format.step_si(4));
    }

    #[test]
    fn the_decoder_reads_the_known_frame_in_any_chunking() {
        let mut decoder = CtrackDecoder::default();
        let mut poses = Vec::new();
        for chunk in KNOWN_FRAME.chunks(5) {
            decoder.feed(chunk, |pose| poses.push(pose));
        }
        assert_eq!(poses.len(), 1);
        for (got, want) in poses[0].iter().zip(KNOWN_POSE) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!(decoder.stats(), CtrackStats { frames: 1, ..CtrackStats::default() });
    }

    #[test]
    fn garbage_before_a_frame_is_dropped_and_counted_once() {
        let mut decoder = CtrackDecoder::default();
        let mut stream = b"00000\n12 000000000".to_vec();
        stream.extend_from_slice(KNOWN_FRAME);
        assert_eq!(decode_all(&mut decoder, &stream).len(), 1);
        let stats = decoder.stats();
        assert_eq!(stats.dropped_bytes, 18);
        assert_eq!(stats.resyncs, 1);
        assert_eq!(stats.rejected_frames, 0);
    }

    #[test]
    fn a_truncated_frame_is_refused_and_the_next_one_found_inside_it() {
        let mut decoder = CtrackDecoder::default();
        let mut stream = KNOWN_FRAME[..40].to_vec();
        stream.extend_from_slice(KNOWN_FRAME);
        stream.extend_from_slice(KNOWN_FRAME);
        assert_eq!(decode_all(&mut decoder, &stream).len(), 2);
        let stats = decoder.stats();
        assert_eq!(stats, CtrackStats { frames: 2, dropped_bytes: 40, rejected_frames: 1, resyncs: 1 });
        assert_eq!(decoder.last_error().unwrap().code(), "missing_newline");
    }

    #[test]
    fn nan_and_implausible_fields_are_refused_with_their_codes() {
        let mut decoder = CtrackDecoder::default();
        let mut nan = *KNOWN_FRAME;
        nan[22..32].copy_from_slice(b"       nan");
        assert_eq!(decode_all(&mut decoder, &nan).len(), 0);
        assert_eq!(decoder.last_error(), Some(ProtocolError::MalformedField { index: 1 }));
        let absurd = encode(&[0.0, 0.0, 9.0, 0.0, 0.0, 0.0]);
        assert_eq!(decode_all(&mut decoder, &absurd).len(), 0);
        assert_eq!(decoder.last_error().unwrap().code(), "implausible_field");
        assert_eq!(decoder.stats().rejected_frames, 2);
        assert_eq!(decode_all(&mut decoder, KNOWN_FRAME).len(), 1);
    }

    #[test]
    fn the_encoder_refuses_what_the_field_cannot_hold() {
        let mut out = [7; CTRACK_FRAME_LEN];
        let encoder = CtrackEncoder::default();
        let error = encoder.encode(&[0.0, -10.0, 0.0, 0.0, 0.0, 0.0], &mut out).unwrap_err();
        assert_eq!(error.code(), "unrepresentable");
        assert_eq!(error.index(), Some(1));
        let error = encoder.encode(&[0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0], &mut out).unwrap_err();
        assert_eq!(error, ProtocolError::NonFinite { index: 4 });
        assert_eq!(out, [7; CTRACK_FRAME_LEN]);
    }

    #[test]
    fn the_simulated_tracker_quantises_as_the_wire_does() {
        use crate::sim::{WIRE_ANGLE_STEP_RAD, WIRE_POSITION_STEP_M};
        let format = CtrackFormat::default();
        for index in 0..6 {
            let step = if index < 3 { WIRE_POSITION_STEP_M } else { WIRE_ANGLE_STEP_RAD };
            assert!((format.step_si(index) - step).abs() <= 1e-12 * step, "component {index}");
        }
    }

    #[test]
    fn clearing_counts_the_buffered_bytes() {
        let mut decoder = CtrackDecoder::default();
        decoder.feed(&KNOWN_FRAME[..30], |_| {});
        decoder.clear();
        assert_eq!(decoder.stats().dropped_bytes, 30);
        assert_eq!(decode_all(&mut decoder, KNOWN_FRAME).len(), 1);
        assert_eq!(decoder.stats().resyncs, 1);
        // Garbage, then a clear with nothing buffered: the next header is still a resync.
        decoder.feed(b"xyz", |_| {});
        decoder.clear();
        assert_eq!(decode_all(&mut decoder, KNOWN_FRAME).len(), 1);
        assert_eq!(decoder.stats().resyncs, 2);
    }
}
