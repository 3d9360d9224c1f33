//! The view's thread: drains the tap's ring (the tick's second telemetry consumer) and publishes
//! the scene, the transforms and the plots to the Foxglove server's channels. The scene, the
//! transforms and `/plot/*` go out at most at the scene rate (by the records' clock); the
//! `/plot/*/full` topics at every tick, built only while a client subscribes to them.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use foxglove::messages::{FrameTransforms, SceneUpdate};
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use parapose_core::RobotModel;

use super::plots::{self, PlotContext, PLOT_NAMES};
use crate::telemetry::records::{TelemetryItem, TickRecord};
use crate::telemetry::scene::{frame_transforms, scene_update, SceneState, SCENE_TOPIC, TRANSFORMS_TOPIC};

/// A run's records, and the offset that turns their CLOCK_MONOTONIC ns into log time (ns since
/// the epoch).
pub(super) struct TapFeed {
    pub consumer: rtrb::Consumer<TelemetryItem>,
    pub epoch_offset_ns: i128,
}

/// The server's channels (in its own context).
pub(super) struct Channels {
    scene: Channel<SceneUpdate>,
    transforms: Channel<FrameTransforms>,
    plots: Vec<Arc<RawChannel>>,
    plots_full: Vec<Arc<RawChannel>>,
}

impl Channels {
    pub fn new(context: &Arc<Context>) -> Result<Self, foxglove::FoxgloveError> {
        let raw = |topic: String, plot: usize| {
            ChannelBuilder::new(topic)
                .context(context)
                .message_encoding("json")
                .schema(Schema::new(
                    format!("parapose.view.{}", PLOT_NAMES[plot]),
                    "jsonschema",
                    plots::schema(plot).into_bytes(),
                ))
                .build_raw()
        };
        let mut plots = Vec::with_capacity(PLOT_NAMES.len());
        let mut plots_full = Vec::with_capacity(PLOT_NAMES.len());
        for (plot, name) in PLOT_NAMES.iter().enumerate() {
            plots.push(raw(format!("/plot/{name}"), plot)?);
            plots_full.push(raw(format!("/plot/{name}/full"), plot)?);
        }
        Ok(Self {
            scene: ChannelBuilder::new(SCENE_TOPIC).context(context).build(),
            transforms: ChannelBuilder::new(TRANSFORMS_TOPIC).context(context).build(),
            plots,
            plots_full,
        })
    }
}

/// What the view thread counts, shared with the server's handle.
#[derive(Debug, Default)]
pub(super) struct FeedCounters {
    /// Items the tick could not hand to the view (ring full), over every tap.
    pub dropped: Arc<AtomicU64>,
    /// Scenes published.
    pub scenes: AtomicU64,
    /// Tick records the view read.
    pub ticks: AtomicU64,
    /// Set to end the thread (and the replays waiting for room).
    pub stop: Arc<AtomicBool>,
}

/// The view thread's state.
pub(super) struct Feed {
    pub model: RobotModel,
    pub channels: Channels,
    pub scene_period_ns: u64,
    pub counters: Arc<FeedCounters>,
}

/// Sliding one-second window of tracker arrivals, for the rate.
#[derive(Default)]
struct TrackerWindow {
    arrivals_ns: VecDeque<u64>,
    samples: u64,
    latest_pose: Option<[f64; 6]>,
}

impl TrackerWindow {
    fn add(&mut self, arrival_ns: u64, pose: [f64; 6]) {
        self.samples += 1;
        self.latest_pose = Some(pose);
        self.arrivals_ns.push_back(arrival_ns);
        while self.arrivals_ns.front().is_some_and(|first| arrival_ns.saturating_sub(*first) > 1_000_000_000)
        {
            self.arrivals_ns.pop_front();
        }
    }

    /// Samples per second over the window (intervals over its span).
    fn rate_hz(&self) -> f64 {
        match (self.arrivals_ns.front(), self.arrivals_ns.back()) {
            (Some(first), Some(last)) if last > first => {
                (self.arrivals_ns.len() - 1) as f64 / ((last - first) as f64 * 1e-9)
            }
            _ => 0.0,
        }
    }
}

impl Feed {
    /// Serve taps one after the other until the server stops (its sender of taps is dropped).
    pub fn run(mut self, taps: Receiver<TapFeed>) {
        while !self.counters.stop.load(Ordering::Relaxed) {
            match taps.recv_timeout(Duration::from_millis(50)) {
                Ok(tap) => self.drain(tap),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// One run: until its sender is gone and its ring empty (or the server stops).
    fn drain(&mut self, mut tap: TapFeed) {
        let mut tracker = TrackerWindow::default();
        let mut context = PlotContext::default();
        let mut last_scene_ns: Option<u64> = None;
        let mut last_tick: Option<TickRecord> = None;
        let log_time = |monotonic_ns: u64| (i128::from(monotonic_ns) + tap.epoch_offset_ns).max(0) as u64;
        loop {
            let Ok(item) = tap.consumer.pop() else {
                if tap.consumer.is_abandoned() || self.counters.stop.load(Ordering::Relaxed) {
                    // The final state (the stop) is shown whatever the rate.
                    if let Some(record) = last_tick {
                        self.publish_scene(&record, &tracker, &context, log_time(record.monotonic_ns));
                    }
                    return;
                }
                std::thread::sleep(Duration::from_millis(1));
                continue;
            };
            match item {
                TelemetryItem::Tick(record) => {
                    self.counters.ticks.fetch_add(1, Ordering::Relaxed);
                    context.tracker_rate_hz = tracker.rate_hz();
                    context.tracker_samples = tracker.samples;
                    context.view_dropped = self.counters.dropped.load(Ordering::Relaxed);
                    let t = log_time(record.monotonic_ns);
                    for (plot, channel) in self.channels.plots_full.iter().enumerate() {
                        if channel.has_sinks() {
                            log_json(channel, &plots::message(plot, &record, &context, t), t);
                        }
                    }
                    let due =
                        last_scene_ns.is_none_or(|last| record.monotonic_ns >= last + self.scene_period_ns);
                    if due {
                        last_scene_ns = Some(record.monotonic_ns);
                        self.publish_scene(&record, &tracker, &context, t);
                    }
                    last_tick = Some(record);
                }
                TelemetryItem::Tracker(record) => {
                    if record.accepted {
                        tracker.add(record.sample.arrival_ns, record.sample.pose);
                    }
                }
                TelemetryItem::Stop(stop) => context.stop = Some(stop.reason),
                TelemetryItem::Event(_) => {}
            }
        }
    }

    /// The scene, the transforms and the downsampled plots of `record`.
    fn publish_scene(&self, record: &TickRecord, tracker: &TrackerWindow, context: &PlotContext, t: u64) {
        let state = SceneState::of(record, t, tracker.latest_pose);
        if self.channels.scene.has_sinks() {
            self.channels.scene.log_with_time(&scene_update(&self.model, &state), t);
        }
        if self.channels.transforms.has_sinks() {
            self.channels.transforms.log_with_time(&frame_transforms(&state), t);
        }
        for (plot, channel) in self.channels.plots.iter().enumerate() {
            if channel.has_sinks() {
                log_json(channel, &plots::message(plot, record, context, t), t);
            }
        }
        self.counters.scenes.fetch_add(1, Ordering::Relaxed);
    }
}

fn log_json(channel: &RawChannel, message: &serde_json::Value, log_time_ns: u64) {
    if let Ok(bytes) = serde_json::to_vec(message) {
        channel.log_with_meta(&bytes, PartialMetadata::with_log_time(log_time_ns));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tracker_rate_is_counted_over_one_second() {
        let mut window = TrackerWindow::default();
        for k in 0..=300u64 {
            window.add(k * 10_000_000, [0.0; 6]);
        }
        // 3 s at 100 Hz: the window keeps the last second.
        assert!((window.rate_hz() - 100.0).abs() < 1e-9, "{}", window.rate_hz());
        assert_eq!(window.samples, 301);
    }
}
