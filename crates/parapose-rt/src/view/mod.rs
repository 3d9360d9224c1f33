//! The live view (docs/live-view.md): a Foxglove WebSocket server (the `foxglove` SDK's, on its
//! own threads) fed by a second consumer of the tick's telemetry: the tick hands every item to a
//! [`ViewTap`] (one push into a bounded lock-free ring, dropped and counted when full — the
//! log's ring and rate are untouched), and the view's thread (`parapose-view`) turns them into
//! the robot's scene, its frames and plot topics for the clients that subscribe.
//!
//! Topics: `/scene` (`foxglove.SceneUpdate`), `/tf` (`foxglove.FrameTransforms`), `/plot/NAME`
//! (JSON, at most the scene rate) and `/plot/NAME/full` (every tick) for NAME in
//! [`PLOT_NAMES`]. A slow client loses messages in its own backlog
//! ([`ViewOptions::client_backlog`]); the tick and the log never wait for a client.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

mod feed;
mod plots;

use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;

use parapose_core::RobotModel;

pub use crate::telemetry::scene::{SCENE_TOPIC, TRANSFORMS_TOPIC};
pub use plots::PLOT_NAMES;

use crate::telemetry::records::{tap_channel, TelemetryItem, TelemetryTap};
use crate::time::clock::monotonic_now_ns;
use feed::{Channels, Feed, FeedCounters, TapFeed};

/// The view's settings (the run file's `[view]` table).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// Address to listen on (`127.0.0.1`: this machine only; `0.0.0.0`: every interface).
    pub host: String,
    /// TCP port (`0`: any free port, see [`ViewServer::port`]).
    pub port: u16,
    /// The scene's (and the `/plot/*` topics') highest rate, Hz (`(0, 60]`).
    pub scene_rate_hz: f64,
    /// Items the tick's ring to the view holds (`[16, 1048576]`): what the view's thread may be
    /// behind before the tick drops items for it.
    pub ring_capacity: usize,
    /// Messages queued per client before the oldest are dropped for that client (`>= 1`).
    pub client_backlog: usize,
}

impl Default for ViewOptions {
    /// `127.0.0.1:8765` (Foxglove's default), 30 Hz, 8192 items, 1024 messages.
    fn default() -> Self {
        Self {
            host: "127.0.0.1".into(),
            port: 8765,
            scene_rate_hz: 30.0,
            ring_capacity: 8192,
            client_backlog: 1024,
        }
    }
}

/// Why the view could not start (before motion).
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The port is taken (or the address is not this machine's).
    #[error("the live view cannot listen on {address}: {reason}; choose another port (the run file's [view] address, or --address / --live HOST:PORT) or stop what uses it")]
    Bind {
        /// `host:port`.
        address: String,
        /// The OS's reason.
        reason: String,
    },
    /// A setting is out of range.
    #[error("[view] {key} = {value} is out of range: expected {expected}")]
    InvalidSetting {
        /// The run file's key.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The server failed otherwise.
    #[error("the live view's server failed: {0}")]
    Server(String),
}

/// The tick's end of the view ([`TelemetryTap`]): pushes without blocking, never allocates.
pub type ViewTap = TelemetryTap;

/// What the view has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewStats {
    /// Tick records the view read.
    pub ticks: u64,
    /// Scenes built (at most the scene rate).
    pub scenes: u64,
    /// Items the tick dropped for the view (its ring full): never the log's.
    pub dropped: u64,
    /// Clients connected now.
    pub clients: u64,
}

/// A running view: the Foxglove server and the view's thread. Stops when dropped.
pub struct ViewServer {
    /// The SDK's context of the channels and the server: they hold it weakly, so it lives here.
    context: Arc<foxglove::Context>,
    handle: Option<foxglove::WebSocketServerHandle>,
    taps: Option<Sender<TapFeed>>,
    thread: Option<JoinHandle<()>>,
    counters: Arc<FeedCounters>,
    options: ViewOptions,
}

impl std::fmt::Debug for ViewServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ViewServer")
            .field("port", &self.port())
            .field("channels", &self.context.get_channel_by_topic(SCENE_TOPIC).is_some())
            .field("options", &self.options)
            .finish()
    }
}

fn check(options: &ViewOptions) -> Result<(), ViewError> {
    let invalid = |key, value, expected| Err(ViewError::InvalidSetting { key, value, expected });
    if !(options.scene_rate_hz > 0.0 && options.scene_rate_hz <= 60.0) {
        return invalid("scene_rate_hz", options.scene_rate_hz, "in (0, 60] Hz");
    }
    if !(16..=1_048_576).contains(&options.ring_capacity) {
        return invalid("ring_capacity", options.ring_capacity as f64, "in [16, 1048576] items");
    }
    if options.client_backlog == 0 {
        return invalid("client_backlog", 0.0, ">= 1 messages");
    }
    Ok(())
}

impl ViewServer {
    /// Listen on `options.host:options.port` and start the view's thread drawing `model`.
    /// Refused (before any motion) when the port is taken or a setting is out of range.
    pub fn start(model: RobotModel, options: ViewOptions) -> Result<Self, ViewError> {
        check(&options)?;
        let context = foxglove::Context::new();
        let channels = Channels::new(&context).map_err(|e| ViewError::Server(e.to_string()))?;
        let address = format!("{}:{}", options.host, options.port);
        let handle = context
            .websocket_server()
            .name("parapose")
            .bind(options.host.clone(), options.port)
            .message_backlog_size(options.client_backlog)
            .start_blocking()
            .map_err(|error| match error {
                foxglove::FoxgloveError::Bind(io) => ViewError::Bind { address, reason: io.to_string() },
                other => ViewError::Server(other.to_string()),
            })?;
        let counters = Arc::new(FeedCounters::default());
        let (taps, receiver) = mpsc::channel();
        let scene_period_ns = (1e9 / options.scene_rate_hz) as u64;
        let feed = Feed { model, channels, scene_period_ns, counters: counters.clone() };
        let thread = std::thread::Builder::new()
            .name("parapose-view".into())
            .spawn(move || feed.run(receiver))
            .map_err(|e| ViewError::Server(e.to_string()))?;
        Ok(Self { context, handle: Some(handle), taps: Some(taps), thread: Some(thread), counters, options })
    }

    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, |h| h.port())
    }

    /// The settings.
    pub fn options(&self) -> &ViewOptions {
        &self.options
    }

    /// A new tap for one run (allocates its ring here, before the run): the view shows it once
    /// the previous one has ended. `epoch_offset_ns` turns the records' CLOCK_MONOTONIC ns into
    /// log time (ns since the epoch); [`ViewServer::live_tap`] takes the machine's.
    pub fn tap(&self, epoch_offset_ns: i128) -> ViewTap {
        let counters = &self.counters;
        let (tap, consumer) =
            tap_channel(self.options.ring_capacity, counters.dropped.clone(), counters.stop.clone());
        if let Some(taps) = &self.taps {
            // A view thread that is gone abandons the consumer: the tap then drops everything.
            let _ = taps.send(TapFeed { consumer, epoch_offset_ns });
        }
        tap
    }

    /// A tap for a run on this machine's clock.
    pub fn live_tap(&self) -> ViewTap {
        let wall_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i128);
        self.tap(wall_ns - i128::from(monotonic_now_ns()))
    }

    /// Replay `items` (their `monotonic_ns` already log time, ns since the epoch) at `speed` × real
    /// time (by the ticks' `time_s`), on the calling thread; returns when the last was handed
    /// over or the server stopped. For logs and simulations.
    pub fn replay(&self, items: &[TelemetryItem], speed: f64) -> Result<(), ViewError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(ViewError::InvalidSetting { key: "speed", value: speed, expected: "> 0" });
        }
        let mut tap = self.tap(0);
        let start_ns = monotonic_now_ns();
        let mut first_time_s = None;
        for item in items {
            if let TelemetryItem::Tick(record) = item {
                let first = *first_time_s.get_or_insert(record.time_s);
                let due_ns = start_ns + ((record.time_s - first).max(0.0) / speed * 1e9) as u64;
                let now_ns = monotonic_now_ns();
                if due_ns > now_ns {
                    std::thread::sleep(std::time::Duration::from_nanos(due_ns - now_ns));
                }
            }
            if !tap.offer_waiting(*item) {
                break;
            }
        }
        Ok(())
    }

    /// What the view has done.
    pub fn stats(&self) -> ViewStats {
        ViewStats {
            ticks: self.counters.ticks.load(Ordering::Relaxed),
            scenes: self.counters.scenes.load(Ordering::Relaxed),
            dropped: self.counters.dropped.load(Ordering::Relaxed),
            clients: self.handle.as_ref().map_or(0, |h| h.client_count() as u64),
        }
    }

    /// Stop the server and the view's thread (the current tap's remaining items are dropped).
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.counters.stop.store(true, Ordering::Relaxed);
        self.taps = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        if let Some(handle) = self.handle.take() {
            handle.stop().wait_blocking();
        }
    }

    /// Wait until the view's thread has shown every tap handed out so far (for replays), then
    /// stop; what it did.
    pub fn finish(mut self) -> ViewStats {
        self.taps = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        let stats = self.stats();
        self.shutdown();
        stats
    }
}

impl Drop for ViewServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}
