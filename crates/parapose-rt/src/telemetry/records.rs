//! Telemetry: fixed-size records passed from the loop to the logger through a bounded lock-free
//! single-producer single-consumer ring ([`rtrb`]). The loop never blocks on it: a record that
//! does not fit is dropped and counted. The other way, one flag: the logger's "the log could not be
//! written" ([`TelemetryReceiver::report_log_failure`]), which the tick reads with one atomic load
//! ([`TelemetrySender::log_failed`]) and turns into the stop `log_write_failed`.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use crate::drivers::io::TrackerSample;
use crate::safety::feedback::FeedbackMode;
use crate::safety::stop::StopReason;
use crate::time::timing::TimingSummary;

/// Whether the loop was following the trajectory or stopping.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum LoopPhase {
    /// Following the trajectory.
    Running = 0,
    /// In the controlled stop (hold, then ramp).
    Stopping = 1,
}

impl LoopPhase {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// One tick of the loop (SI units; pose `(x, y, z, α, β, γ)` in m and rad, joints 1…6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickRecord {
    /// Tick number, from 0.
    pub tick: u64,
    /// Trajectory time `tick · period`, s.
    pub time_s: f64,
    /// Wake-up time, CLOCK_MONOTONIC ns.
    pub monotonic_ns: u64,
    /// Running or stopping.
    pub phase: LoopPhase,
    /// The estimator's feedback.
    pub feedback: FeedbackMode,
    /// The pose setpoint, m and rad.
    pub pose_setpoint: [f64; 6],
    /// The pose estimate `a_k + b̂_k` (FK of the angles plus the tracker's offset), m and rad.
    pub pose_estimate: [f64; 6],
    /// The joint setpoints `reference + C` (clamped), rad.
    pub joint_setpoints_rad: [f64; 6],
    /// The measured joint angles the tick used, rad.
    pub joint_angles_rad: [f64; 6],
    /// The voltages commanded (voltage mode) or reported by the actuators (setpoint mode), V.
    pub voltages_v: [f64; 6],
    /// The status bits of the actuators' latest reply ([`crate::drivers::io::STATE_FLAG_AT_LIMIT`] …).
    pub actuator_flags: u16,
    /// Age of the latest tracker sample at this tick, s (infinite before the first).
    pub tracker_age_s: f64,
    /// `|period − nominal|` of this tick, ns.
    pub period_error_ns: u64,
    /// Work of this tick up to the telemetry push, ns.
    pub compute_ns: u64,
}

/// Something that happened once, at a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum EventKind {
    /// The loop started (value: period, s).
    Started = 0,
    /// The tracker went stale: degraded to angle-only feedback (value: tracker age, s).
    DegradedToAngleOnly = 1,
    /// Fresh tracker samples again: back to fused feedback (value: tracker age, s).
    TrackerRecovered = 2,
    /// The actuators missed a reply (value: consecutive misses).
    MissedReply = 3,
    /// A joint setpoint was clamped to its limit (value: the setpoint before clamping, rad).
    SetpointClamped = 4,
    /// The controlled stop began (value: stop code number).
    StopBegan = 5,
    /// The actuators' status bits changed (value: the new bits, e.g. 2 = at a limit).
    ActuatorFlagsChanged = 6,
    /// The tracker repeats one pose while the platform moves: its samples are no longer taken
    /// (value: identical samples in a row; see `frozen_tracker`).
    TrackerFrozen = 7,
}

impl EventKind {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// An event record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventRecord {
    /// What.
    pub kind: EventKind,
    /// At which tick.
    pub tick: u64,
    /// Trajectory time of that tick, s.
    pub time_s: f64,
    /// When, CLOCK_MONOTONIC ns.
    pub monotonic_ns: u64,
    /// The joint or axis concerned, if any.
    pub index: Option<u8>,
    /// A value, unit as the kind says.
    pub value: f64,
}

/// A new tracker sample, as the loop read it (once per sample: the tick where its sequence first
/// appeared). Calibration pairs it with the angles of the log's ticks; the metrics take the
/// measured pose from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerRecord {
    /// The tick that read it.
    pub tick: u64,
    /// The sample: pose (m, rad), arrival (CLOCK_MONOTONIC ns), sequence, the tracker's capture
    /// time if its wire format has one (ns on the tracker's clock).
    pub sample: TrackerSample,
    /// Whether the supervisor accepted it (a rejected sample — a non-finite field — stops the
    /// run at this tick).
    pub accepted: bool,
}

/// The end of a run: always the last item the loop sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopRecord {
    /// Why the run stopped.
    pub reason: StopReason,
    /// When the controlled stop ended, CLOCK_MONOTONIC ns.
    pub monotonic_ns: u64,
    /// The loop's timing over the run.
    pub timing: TimingSummary,
    /// Telemetry items dropped because the ring was full.
    pub telemetry_dropped: u64,
}

/// What goes through the ring.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // fixed-size records by design: no allocation per item
pub enum TelemetryItem {
    /// A tick.
    Tick(TickRecord),
    /// An event.
    Event(EventRecord),
    /// A new tracker sample.
    Tracker(TrackerRecord),
    /// The stop (last).
    Stop(StopRecord),
}

/// The loop's end of the ring.
pub struct TelemetrySender {
    producer: rtrb::Producer<TelemetryItem>,
    dropped: u64,
    log_failed: Arc<AtomicBool>,
    /// The live view's tap, a second consumer (its own ring: the view never delays the log).
    view: Option<TelemetryTap>,
}

/// The logger's end of the ring.
pub struct TelemetryReceiver {
    consumer: rtrb::Consumer<TelemetryItem>,
    log_failed: Arc<AtomicBool>,
}

/// A ring of `capacity` items (allocated here, once).
pub fn telemetry_channel(capacity: usize) -> (TelemetrySender, TelemetryReceiver) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(1));
    let log_failed = Arc::new(AtomicBool::new(false));
    (
        TelemetrySender { producer, dropped: 0, log_failed: log_failed.clone(), view: None },
        TelemetryReceiver { consumer, log_failed },
    )
}

impl TelemetrySender {
    /// Send without blocking; `false` (and counted) when the ring is full.
    #[inline]
    pub fn send(&mut self, item: TelemetryItem) -> bool {
        if let Some(view) = &mut self.view {
            view.offer(item);
        }
        match self.producer.push(item) {
            Ok(()) => true,
            Err(_) => {
                self.dropped += 1;
                false
            }
        }
    }

    /// Also hand every item to the live view (docs/live-view.md), without blocking.
    pub fn attach_view(&mut self, tap: TelemetryTap) {
        self.view = Some(tap);
    }

    /// Items dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Whether the logger could not write the log (one atomic load, for the tick).
    #[inline]
    pub fn log_failed(&self) -> bool {
        self.log_failed.load(Ordering::Relaxed)
    }

    /// Items waiting for the logger, and the ring's capacity.
    pub fn backlog(&self) -> (u64, u64) {
        let capacity = self.producer.buffer().capacity();
        ((capacity - self.producer.slots()) as u64, capacity as u64)
    }

    /// Send, waiting (sleeping 1 ms at a time) up to `timeout_ns` for room: for the stop record,
    /// after the loop's last tick, never inside a tick. `false` when it still did not fit, or when
    /// the receiver is gone.
    pub fn send_waiting(&mut self, item: TelemetryItem, timeout_ns: u64) -> bool {
        if let Some(view) = &mut self.view {
            view.offer(item);
        }
        let start = crate::time::clock::monotonic_now_ns();
        let mut item = item;
        loop {
            match self.producer.push(item) {
                Ok(()) => return true,
                Err(rtrb::PushError::Full(back)) => {
                    if self.producer.is_abandoned()
                        || crate::time::clock::monotonic_now_ns().saturating_sub(start) > timeout_ns
                    {
                        self.dropped += 1;
                        return false;
                    }
                    item = back;
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
        }
    }
}

impl TelemetryReceiver {
    /// The next item, if one is waiting.
    #[inline]
    pub fn try_recv(&mut self) -> Option<TelemetryItem> {
        self.consumer.pop().ok()
    }

    /// True when the sender is gone (the loop ended or died).
    pub fn sender_gone(&self) -> bool {
        self.consumer.is_abandoned()
    }

    /// Tell the loop that the log could not be written (it stops with `log_write_failed`).
    pub fn report_log_failure(&self) {
        self.log_failed.store(true, Ordering::Relaxed);
    }
}

// A second consumer of the telemetry (the live view's, docs/live-view.md): every item the tick
// sends to the log is also offered to a tap's own bounded lock-free SPSC ring — one push, dropped
// and counted when full; the log's ring never waits for it.

/// The tick's end of a tap.
#[derive(Debug)]
pub struct TelemetryTap {
    producer: rtrb::Producer<TelemetryItem>,
    dropped: Arc<AtomicU64>,
    closed: Arc<AtomicBool>,
}

/// A tap of `capacity` items (allocated here, once) and its consumer; a full ring counts into
/// `dropped`; `closed` set by the consumer's side ends [`TelemetryTap::offer_waiting`].
pub fn tap_channel(
    capacity: usize,
    dropped: Arc<AtomicU64>,
    closed: Arc<AtomicBool>,
) -> (TelemetryTap, rtrb::Consumer<TelemetryItem>) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(1));
    (TelemetryTap { producer, dropped, closed }, consumer)
}

impl TelemetryTap {
    /// Offer `item`; dropped (and counted) when the ring is full. Never blocks, never allocates.
    #[inline]
    pub fn offer(&mut self, item: TelemetryItem) {
        if self.producer.push(item).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Offer `item`, waiting for room (1 ms sleeps; never inside a tick: for replays). `false`
    /// when the consumer is gone or closed.
    pub fn offer_waiting(&mut self, item: TelemetryItem) -> bool {
        let mut item = item;
        loop {
            match self.producer.push(item) {
                Ok(()) => return true,
                Err(rtrb::PushError::Full(back)) => {
                    if self.producer.is_abandoned() || self.closed.load(Ordering::Relaxed) {
                        return false;
                    }
                    item = back;
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::stop::StopCode;

    fn event(tick: u64) -> TelemetryItem {
        TelemetryItem::Event(EventRecord {
            kind: EventKind::MissedReply,
            tick,
            time_s: 0.0,
            monotonic_ns: 0,
            index: None,
            value: 1.0,
        })
    }

    #[test]
    fn overflow_is_counted_and_order_kept() {
        let (mut sender, mut receiver) = telemetry_channel(3);
        assert!((0..5).map(|k| sender.send(event(k))).filter(|ok| !ok).count() == 2);
        assert_eq!(sender.dropped(), 2);
        let ticks: Vec<u64> = std::iter::from_fn(|| receiver.try_recv())
            .map(|item| match item {
                TelemetryItem::Event(e) => e.tick,
                _ => u64::MAX,
            })
            .collect();
        assert_eq!(ticks, [0, 1, 2]);
        // The stop waits for room (the receiver drains on another thread).
        for k in 0..3 {
            assert!(sender.send(event(k)));
        }
        let drain = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(5));
            let mut last = None;
            while !receiver.sender_gone() || last.is_none() {
                if let Some(item) = receiver.try_recv() {
                    last = Some(item);
                }
            }
            while let Some(item) = receiver.try_recv() {
                last = Some(item);
            }
            last
        });
        let stop = TelemetryItem::Stop(StopRecord {
            reason: StopReason::new(StopCode::Finished, 3, 0.003),
            monotonic_ns: 0,
            timing: TimingSummary::default(),
            telemetry_dropped: 2,
        });
        assert!(sender.send_waiting(stop, 1_000_000_000));
        drop(sender);
        match drain.join().unwrap() {
            Some(TelemetryItem::Stop(record)) => {
                assert_eq!((record.reason.tick, record.telemetry_dropped), (3, 2))
            }
            other => panic!("the stop must arrive last, got {other:?}"),
        }
    }

    #[test]
    fn a_log_failure_reaches_the_sender() {
        let (sender, receiver) = telemetry_channel(16);
        assert!(!sender.log_failed());
        std::thread::spawn(move || receiver.report_log_failure()).join().unwrap();
        assert!(sender.log_failed());
    }
}
