//! An oracle of the ASCII frame stream: the format's rules (`docs/wire-formats.md`) written
//! independently of `CtrackDecoder`, as a greedy scan with string methods and no state machine.
//! It says which windows a decoder fed the stream must judge, each one's verdict, and the
//! counts it must end with. Used by `protocol_props.rs` and the fuzz harness; include it with
//! `#[path = "support/ctrack_oracle.rs"] mod ctrack_oracle;`.
//!
//! The scan: at each offset, a window that starts with the header and is complete (77 bytes)
//! is judged; an accepted one moves the scan past it, anything else by one byte. A window's
//! verdict is the first check that fails in frame order: line by line its newline then its
//! field, then the plausibility bounds.

use parapose_core::protocol::{
    AngleUnit, CtrackFormat, PoseBounds, ProtocolError, CTRACK_FRAME_LEN, CTRACK_HEADER,
};

/// A line: a field and its newline, bytes.
const LINE_LEN: usize = 11;

/// A complete window that starts with the header, and its verdict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// Offset of its first byte in the stream.
    pub start: usize,
    /// The pose (m, rad), or why it is refused.
    pub verdict: Result<[f64; 6], ProtocolError>,
}

/// What a decoder fed a whole stream must have done.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scan {
    /// Every window judged, in stream order.
    pub windows: Vec<Window>,
    /// Headers found after bytes were skipped (a window's or the buffered tail's).
    pub resyncs: u64,
    /// Bytes held at the end: a partial header, or a header and a partial frame.
    pub buffered: usize,
}

impl Scan {
    /// The accepted poses, in order.
    pub fn poses(&self) -> Vec<[f64; 6]> {
        self.windows.iter().filter_map(|window| window.verdict.ok()).collect()
    }

    /// Windows accepted.
    pub fn frames(&self) -> u64 {
        self.windows.iter().filter(|window| window.verdict.is_ok()).count() as u64
    }

    /// Windows refused.
    pub fn rejected_frames(&self) -> u64 {
        self.windows.len() as u64 - self.frames()
    }

    /// Bytes dropped out of `stream_len`: neither in an accepted frame nor held.
    pub fn dropped_bytes(&self, stream_len: usize) -> u64 {
        (stream_len - CTRACK_FRAME_LEN * self.frames() as usize - self.buffered) as u64
    }
}

/// The wire value of a 10-character field, or `None` when it is not fixed-point text.
pub fn field(text: &[u8]) -> Option<f64> {
    let text = std::str::from_utf8(text).ok()?;
    let number = text.trim_start_matches(' ');
    let unsigned = number.strip_prefix(['+', '-']).unwrap_or(number);
    let well_formed = unsigned.matches('.').count() == 1
        && unsigned.chars().any(|c| c.is_ascii_digit())
        && unsigned.chars().all(|c| c.is_ascii_digit() || c == '.');
    if !well_formed {
        return None;
    }
    number.parse().ok()
}

/// The verdict on a 77-byte window that starts with the header.
pub fn frame(window: &[u8], format: CtrackFormat, bounds: &PoseBounds) -> Result<[f64; 6], ProtocolError> {
    let mut pose = [0.0; 6];
    for (index, line) in window[LINE_LEN..CTRACK_FRAME_LEN].chunks(LINE_LEN).enumerate() {
        let newline = LINE_LEN * (index + 1) + LINE_LEN - 1;
        if line[LINE_LEN - 1] != b'\n' {
            return Err(ProtocolError::MissingNewline { offset: newline as u8, found: line[LINE_LEN - 1] });
        }
        let wire =
            field(&line[..LINE_LEN - 1]).ok_or(ProtocolError::MalformedField { index: index as u8 })?;
        pose[index] = match (index, format.angle_unit) {
            (0..=2, _) => wire / 1000.0,
            (_, AngleUnit::Rad) => wire,
            (_, AngleUnit::Deg) => wire.to_radians(),
        };
    }
    bounds.check(&pose)?;
    Ok(pose)
}

/// The scan of a whole stream.
pub fn scan(stream: &[u8], format: CtrackFormat, bounds: &PoseBounds) -> Scan {
    let mut result = Scan::default();
    let mut start = 0;
    // Where the bytes not yet in an accepted frame begin: a header found elsewhere is a resync.
    let mut unconsumed = 0;
    while start + CTRACK_FRAME_LEN <= stream.len() {
        if stream[start..start + LINE_LEN] != CTRACK_HEADER {
            start += 1;
            continue;
        }
        result.resyncs += u64::from(start != unconsumed);
        let verdict = frame(&stream[start..start + CTRACK_FRAME_LEN], format, bounds);
        result.windows.push(Window { start, verdict });
        if verdict.is_ok() {
            start += CTRACK_FRAME_LEN;
            unconsumed = start;
        } else {
            start += 1;
        }
    }
    // The tail held: from the first offset whose bytes could begin a header.
    let tail = (start..stream.len()).find(|&at| {
        let end = stream.len().min(at + LINE_LEN);
        stream[at..end] == CTRACK_HEADER[..end - at]
    });
    if let Some(at) = tail {
        result.buffered = stream.len() - at;
        result.resyncs += u64::from(at + LINE_LEN <= stream.len() && at != unconsumed);
    }
    result
}
