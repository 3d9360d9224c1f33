//! One VRPN connection's decoding, sans-io: the receive buffer ([`Inbox`]) and the
//! [`Assembler`] that keeps the server's names and turns Pos_Quat messages into frames for a
//! [`FrameSink`] (the run's platform with its base reference, or every body for the probe). Used by
//! [`vrpn_session`](crate::drivers::vrpn_session) (set-up, probe) and
//! [`vrpn_tracker`](crate::drivers::vrpn_tracker) (the reader thread).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::io::{ErrorKind, Read};
use std::sync::atomic::{AtomicU64, Ordering};

use parapose_core::protocol::{
    check_time, decode_pos_quat, split_message, MocapBody, MocapFrame, VrpnError, VrpnHeader, VrpnNames,
    MOCAP_MAX_BODIES, VRPN_DISCONNECT_MESSAGE, VRPN_HEADER_LEN, VRPN_MAX_BODY_LEN,
};

use crate::drivers::mocap::FrameSink;
use crate::time::clock::monotonic_now_ns;

/// The receive buffer: several messages (a Pos_Quat message is 88 bytes) and the longest body.
pub(crate) const BUFFER_LEN: usize = 2 * (VRPN_HEADER_LEN + VRPN_MAX_BODY_LEN);
/// Frame slot of the platform and of the base reference in the run's frames.
pub(crate) const PLATFORM_SLOT: i32 = 0;
pub(crate) const BASE_SLOT: i32 = 1;

#[derive(Debug, Default)]
pub(crate) struct ConnectionCounts {
    pub(crate) messages: AtomicU64,
    pub(crate) connections: AtomicU64,
    pub(crate) disconnects: AtomicU64,
}

/// Which messages become frames, and with which bodies.
#[derive(Clone, Debug)]
pub(crate) enum Selection {
    /// The run: the platform's message makes a frame (slot 0), with the base reference's last
    /// pose (slot 1) when one is chosen.
    Run { platform: (String, i32), base: Option<(String, i32)>, stale_ns: u64 },
    /// The probe: every pose is a frame of its one body, whose id is its index in
    /// [`Assembler::seen`].
    Every,
}

/// One connection's decoding state: the server's names, the `(sender, sensor)` pairs seen, the
/// bodies being assembled. Sans-io (the reader and the no-allocation test feed it messages).
#[derive(Debug)]
pub(crate) struct Assembler {
    pub(crate) names: VrpnNames,
    pub(crate) selection: Selection,
    /// Sender ids of the platform and base devices, once described.
    ids: [Option<i32>; 2],
    seen: [(i32, i32); MOCAP_MAX_BODIES],
    seen_count: usize,
    base: Option<(MocapBody, u64)>,
    frame: MocapFrame,
    /// The latest server timestamp, ns of its wall clock.
    pub(crate) last_time_ns: Option<u64>,
}

/// What a message meant for the connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Step {
    /// Go on reading.
    Continue,
    /// The server said it disconnects.
    Disconnect,
}

impl Assembler {
    pub(crate) fn new(selection: Selection) -> Self {
        Assembler {
            names: VrpnNames::default(),
            selection,
            ids: [None; 2],
            seen: [(0, 0); MOCAP_MAX_BODIES],
            seen_count: 0,
            base: None,
            frame: MocapFrame::default(),
            last_time_ns: None,
        }
    }

    /// Forget the connection's names (ids are the server's, and change when it restarts).
    pub(crate) fn reset(&mut self) {
        self.names.clear();
        self.ids = [None; 2];
        self.base = None;
    }

    /// The `(sender, sensor)` pairs seen, in order.
    pub(crate) fn seen(&self) -> &[(i32, i32)] {
        &self.seen[..self.seen_count]
    }

    fn note_seen(&mut self, pair: (i32, i32)) -> Option<usize> {
        if let Some(index) = self.seen().iter().position(|p| *p == pair) {
            return Some(index);
        }
        let slot = self.seen.get_mut(self.seen_count)?;
        *slot = pair;
        self.seen_count += 1;
        Some(self.seen_count - 1)
    }

    fn resolve_ids(&mut self) {
        if let Selection::Run { platform, base, .. } = &self.selection {
            self.ids[0] = self.names.sender_id(platform.0.as_bytes());
            self.ids[1] = base.as_ref().and_then(|b| self.names.sender_id(b.0.as_bytes()));
        }
    }

    /// Take one message in; a refused one is `Err` (the caller counts it).
    pub(crate) fn message(
        &mut self,
        header: &VrpnHeader,
        body: &[u8],
        arrival_ns: u64,
        sink: &mut impl FrameSink,
    ) -> Result<Step, VrpnError> {
        if header.kind < 0 {
            if header.kind == VRPN_DISCONNECT_MESSAGE {
                return Ok(Step::Disconnect);
            }
            self.names.describe(header, body)?;
            self.resolve_ids();
            return Ok(Step::Continue);
        }
        if Some(header.kind) != self.names.pos_quat_type {
            return Ok(Step::Continue);
        }
        check_time(header)?;
        let value = decode_pos_quat(body)?;
        self.last_time_ns = Some(header.time_ns());
        let index = self.note_seen((header.sender, value.sensor));
        let mut body = MocapBody {
            id: PLATFORM_SLOT,
            position_m: value.position_m,
            quaternion_wxyz: value.quaternion_wxyz(),
            tracked: true,
        };
        let is = |slot: usize, wanted: &(String, i32)| {
            self.ids[slot] == Some(header.sender) && wanted.1 == value.sensor
        };
        match &self.selection {
            Selection::Every => {
                // Past the frame's capacity of pairs: counted as an overflow.
                self.frame.clear();
                self.frame.frame_number = u64::from(header.sequence);
                self.frame.capture_ns = Some(header.time_ns());
                match index {
                    Some(index) => {
                        body.id = index as i32;
                        self.frame.push(body);
                    }
                    None => self.frame.overflowed = 1,
                }
                sink.frame(&self.frame, arrival_ns);
            }
            Selection::Run { base: Some(base), .. } if is(1, base) => {
                body.id = BASE_SLOT;
                self.base = Some((body, arrival_ns));
            }
            Selection::Run { platform, base, stale_ns } if is(0, platform) => {
                self.frame.clear();
                self.frame.frame_number = u64::from(header.sequence);
                self.frame.capture_ns = Some(header.time_ns());
                self.frame.push(body);
                if let (Some(_), Some((mut reference, at_ns))) = (base, self.base) {
                    reference.tracked = arrival_ns.saturating_sub(at_ns) <= *stale_ns;
                    self.frame.push(reference);
                }
                sink.frame(&self.frame, arrival_ns);
            }
            Selection::Run { .. } => {}
        }
        Ok(Step::Continue)
    }
}

/// A connection's receive buffer: bytes are read into its tail and whole messages taken off its
/// front.
#[derive(Debug)]
pub(crate) struct Inbox {
    buffer: Box<[u8; BUFFER_LEN]>,
    filled: usize,
}

impl Inbox {
    pub(crate) fn new() -> Self {
        Inbox { buffer: Box::new([0; BUFFER_LEN]), filled: 0 }
    }

    /// Read once from `stream` (its read timeout bounds the wait) and hand every whole message to
    /// `assembler`. `Ok(false)`: the connection is over (EOF, the server's disconnect, a stream
    /// that cannot be framed); a read timeout is `Ok(true)`.
    pub(crate) fn read_from(
        &mut self,
        stream: &mut impl Read,
        assembler: &mut Assembler,
        sink: &mut impl FrameSink,
        counts: &ConnectionCounts,
    ) -> std::io::Result<bool> {
        let len = match stream.read(&mut self.buffer[self.filled..]) {
            Ok(0) => return Ok(false),
            Ok(len) => len,
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) =>
            {
                return Ok(true)
            }
            Err(e) => return Err(e),
        };
        let arrival_ns = monotonic_now_ns();
        self.filled += len;
        let mut start = 0;
        let mut open = true;
        while open {
            match split_message(&self.buffer[start..self.filled]) {
                Ok(Some((header, body, used))) => {
                    counts.messages.fetch_add(1, Ordering::Relaxed);
                    match assembler.message(&header, body, arrival_ns, sink) {
                        Ok(Step::Continue) => {}
                        Ok(Step::Disconnect) => open = false,
                        Err(_) => sink.refused(),
                    }
                    start += used;
                }
                Ok(None) => break,
                Err(_) => {
                    sink.refused();
                    open = false;
                }
            }
        }
        self.buffer.copy_within(start..self.filled, 0);
        self.filled -= start;
        Ok(open)
    }

    /// Forget the bytes of an ended connection.
    pub(crate) fn clear(&mut self) {
        self.filled = 0;
    }
}
