//! [`SerialTracker`]: the thesis ASCII tracker frame (`docs/wire-formats.md`, "Tracker frame")
//! read from a serial port (the `serialport` crate) by a reader thread that feeds the core's
//! [`CtrackDecoder`] and publishes each accepted frame, with the arrival time of the read that
//! completed it, into a [`LatestSample`] slot that the loop reads through a [`SlotTracker`].
//!
//! The frame carries no capture time (the sample's `capture_ns` is `None`): the runtime
//! compensates the tracker's configured latency from the arrival time. Garbled, truncated and
//! implausible frames are dropped and counted by the decoder ([`CtrackStats`]). A read error
//! other than a timeout (device unplugged, the pty's other end closed) ends the reader and is
//! reported by [`SerialTrackerStats::disconnected`]; the slot then goes stale and the supervisor
//! degrades and stops.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use parapose_core::protocol::{CtrackDecoder, CtrackFormat, CtrackStats, PoseBounds, ProtocolError};

use crate::drivers::io::{counters, Counter, LatestSample, SlotTracker};
use crate::drivers::reader_thread::ReaderThread;
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

/// The read timeout, and so how often the reader checks its stop flag while no byte arrives.
const READ_TIMEOUT: Duration = Duration::from_millis(20);

/// Why a [`SerialTracker`] could not start.
#[derive(Debug, thiserror::Error)]
pub enum SerialTrackerError {
    /// The port could not be opened (missing, busy, not permitted) or configured.
    #[error(
        "cannot open the tracker's serial port {device}: {reason}; check the device path, that no \
         other program holds it and that you may open it (e.g. the dialout group)"
    )]
    Open {
        /// The device path as given.
        device: String,
        /// The OS's or the serialport crate's description.
        reason: String,
    },
    /// The baud rate is too low for 77-byte frames at the tracker's rate, or zero.
    #[error("baud rate {baud} is too low for the tracker's 77-byte frames at 29 Hz; use at least 38400 (115200 default)")]
    Baud {
        /// The rate asked for.
        baud: u32,
    },
    /// The decoder's plausibility bounds are not valid.
    #[error("invalid tracker plausibility bounds: {0}")]
    Bounds(ProtocolError),
    /// The reader thread could not be started.
    #[error("cannot start the serial tracker reader: {0}")]
    Thread(std::io::Error),
}

/// The slowest rate that carries 77-byte frames at 29 Hz (10 bits a byte: 22 330 bit/s).
pub const MIN_BAUD: u32 = 38_400;

/// What the reader has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SerialTrackerStats {
    /// Bytes read from the port.
    pub bytes: u64,
    /// Frames published into the slot.
    pub published: u64,
    /// The decoder's counts: frames accepted, bytes dropped, frames rejected, resyncs.
    pub decoder: CtrackStats,
    /// The port failed (unplugged, closed) and the reader ended.
    pub disconnected: bool,
}

impl SerialTrackerStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        [
            counters!(self; bytes, published),
            counters!(self.decoder; frames, dropped_bytes, rejected_frames, resyncs),
            counters!(self; disconnected),
        ]
        .concat()
    }
}

/// The serial tracker's settings: the registry's `TrackerConfig::Serial`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SerialTrackerConfig {
    /// The port, e.g. `/dev/ttyUSB0`.
    pub device: String,
    /// Bit rate, baud (at least [`MIN_BAUD`]).
    pub baud: u32,
    /// The frame's format (its angle unit).
    pub format: CtrackFormat,
}

impl SerialTrackerConfig {
    /// Open the port and start the reader, with the default plausibility bounds.
    pub fn open(&self) -> Result<SerialTracker, SerialTrackerError> {
        SerialTracker::open(&self.device, self.baud, self.format, PoseBounds::default())
    }
}

#[derive(Debug, Default)]
struct Counters {
    bytes: AtomicU64,
    published: AtomicU64,
    frames: AtomicU64,
    dropped_bytes: AtomicU64,
    rejected_frames: AtomicU64,
    resyncs: AtomicU64,
    disconnected: AtomicBool,
}

impl Counters {
    fn store_decoder(&self, stats: &CtrackStats) {
        self.frames.store(stats.frames, Ordering::Relaxed);
        self.dropped_bytes.store(stats.dropped_bytes, Ordering::Relaxed);
        self.rejected_frames.store(stats.rejected_frames, Ordering::Relaxed);
        self.resyncs.store(stats.resyncs, Ordering::Relaxed);
    }
}

/// The reader thread and its slot; stopped and joined on drop.
#[derive(Debug)]
pub struct SerialTracker {
    slot: Arc<LatestSample>,
    counters: Arc<Counters>,
    device: String,
    thread: ReaderThread,
}

impl SerialTracker {
    /// Open `device` (e.g. `/dev/ttyUSB0`, or a pty's slave) at `baud` (8N1, no flow control,
    /// exclusive) and decode frames of `format` within `bounds`.
    pub fn open(
        device: &str,
        baud: u32,
        format: CtrackFormat,
        bounds: PoseBounds,
    ) -> Result<SerialTracker, SerialTrackerError> {
        if baud < MIN_BAUD {
            return Err(SerialTrackerError::Baud { baud });
        }
        let mut decoder = CtrackDecoder::new(format, bounds).map_err(SerialTrackerError::Bounds)?;
        let open_error = |reason: String| SerialTrackerError::Open { device: device.into(), reason };
        if !std::path::Path::new(device).exists() {
            return Err(open_error("no such device".into()));
        }
        let mut port = serialport::new(device, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(READ_TIMEOUT)
            .open()
            .map_err(|e| open_error(e.to_string()))?;
        let slot = LatestSample::new_shared();
        let counters = Arc::new(Counters::default());
        let thread = {
            let (slot, counters) = (slot.clone(), counters.clone());
            ReaderThread::spawn("parapose-serial-tracker", move |stop| {
                let mut buffer = [0u8; 512];
                while !stop.load(Ordering::Relaxed) {
                    let len = match port.read(&mut buffer) {
                        Ok(0) => continue,
                        Ok(len) => len,
                        Err(e)
                            if matches!(
                                e.kind(),
                                std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                            ) =>
                        {
                            continue
                        }
                        Err(_) => {
                            counters.disconnected.store(true, Ordering::Relaxed);
                            return;
                        }
                    };
                    let arrival_ns = monotonic_now_ns();
                    counters.bytes.fetch_add(len as u64, Ordering::Relaxed);
                    let published = decoder.feed(&buffer[..len], |pose| {
                        slot.publish(&pose, arrival_ns);
                    });
                    counters.published.fetch_add(published as u64, Ordering::Relaxed);
                    counters.store_decoder(&decoder.stats());
                }
            })
            .map_err(SerialTrackerError::Thread)?
        };
        Ok(SerialTracker { slot, counters, device: device.into(), thread })
    }

    /// The device path.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` ([`ReaderThread::set_fifo_priority`]).
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        SlotTracker::new(self.slot.clone())
    }

    /// The counts so far (the decoder's as of the last read).
    pub fn stats(&self) -> SerialTrackerStats {
        let c = &self.counters;
        SerialTrackerStats {
            bytes: c.bytes.load(Ordering::Relaxed),
            published: c.published.load(Ordering::Relaxed),
            decoder: CtrackStats {
                frames: c.frames.load(Ordering::Relaxed),
                dropped_bytes: c.dropped_bytes.load(Ordering::Relaxed),
                rejected_frames: c.rejected_frames.load(Ordering::Relaxed),
                resyncs: c.resyncs.load(Ordering::Relaxed),
            },
            disconnected: c.disconnected.load(Ordering::Relaxed) || self.thread.is_finished(),
        }
    }

    /// Stop the reader (within about 20 ms) and return the final counts.
    pub fn stop(mut self) -> SerialTrackerStats {
        self.thread.stop();
        let mut stats = self.stats();
        stats.disconnected = self.counters.disconnected.load(Ordering::Relaxed);
        stats
    }
}
