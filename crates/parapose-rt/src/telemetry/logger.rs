//! The logger thread: drains the telemetry ring into one MCAP file per run, with JSON messages
//! described by JSON Schemas that Foxglove understands, and finalises the file (summary and
//! footer, readable to its end) on every stop path — also when the loop thread dies, since the
//! ring's sender is then dropped.
//!
//! **A hard kill loses at most [`LoggerOptions::flush_interval_ms`]**: the messages go into MCAP
//! chunks (CRC-checked), and the thread closes the chunk and hands it to the OS (`write`, no
//! `fsync`) at least that often, so the file on disk is a readable MCAP prefix up to the last
//! closed chunk whatever kills the process (a reader of a cut file stops at its last whole
//! chunk). The header, schemas and metadata are written before the loop starts, so a path that
//! cannot be written is refused before any motion.
//!
//! **A write that fails** (disk full, quota, I/O error, file too large) is reported to the loop
//! through the ring's flag ([`TelemetryReceiver::report_log_failure`]): the loop stops with
//! `log_write_failed`, and [`LogSummary::error`] carries the OS error. Nothing more is written
//! after it; the thread keeps draining the ring so that the loop never waits for it.
//!
//! Topics (log time = wall clock of the tick, ns since the Unix epoch):
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/platform/pose` | `foxglove.FrameTransform` | the pose estimate, `base` → `platform`, m, quaternion |
//! | `/platform/setpoint` | `foxglove.FrameTransform` | the pose setpoint, `base` → `platform_setpoint` |
//! | `/control/setpoints` | `parapose.Setpoints` | pose setpoint (m, rad) and joint setpoints (rad) |
//! | `/actuators/state` | `parapose.ActuatorState` | measured joint angles (rad), voltages (V), the status bits of the reply (`flags`: 1 fault, 2 at a limit, 4 stopped) |
//! | `/loop/timing` | `parapose.LoopTiming` | period error, compute time (ns), tracker age (s), feedback, phase |
//! | `/tracker/pose` | `parapose.TrackerSample` | every new tracker sample the loop read, once: `{"tick", "sequence", "arrival_ns", "capture_ns" (or null), "accepted", "pose" (m, rad)}`; log time = its arrival |
//! | `/events` | `foxglove.Log` | events (started, degraded, missed reply, clamped, stop began) |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf) | the live view's scene of the robot (docs/live-view.md), at most 30 Hz and at the stop; runs started by `Runtime::run` |
//! | `/tf` | `foxglove.FrameTransforms` (protobuf) | `base` → `platform`, `tracker`, `setpoint`, with each scene |
//! | `/stop` | `parapose.StopReason` | code, name, message, tick, time, timing summary; always the last message |
//!
//! The metadata record `parapose.run` (strings) holds the caller's entries and the runtime's:
//! `period_s`, `mode`, `samples`, `controller`, `structure` (`cascade` or `tracker_pose`) and the
//! estimator's `tracker_latency_s` (what `/tracker/pose`'s arrival times are corrected by), and the
//! logger's `epoch_offset_ns` (wall clock − CLOCK_MONOTONIC, ns: log time = monotonic + offset).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use crate::safety::stop::{StopCode, StopReason};
use crate::telemetry::log_scene::SceneLog;
use crate::telemetry::records::{
    EventRecord, StopRecord, TelemetryItem, TelemetryReceiver, TickRecord, TrackerRecord,
};
use crate::time::clock::monotonic_now_ns;
use crate::time::timing::TimingSummary;
use parapose_core::RobotModel;

use super::log_json::{
    array, frame_transform, json_string, number, object_schema, timestamp, timing_json,
    FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA, SIX, TRACKER_SAMPLE_SCHEMA,
};

/// Why the log could not be written.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be created or written.
    #[error("cannot write the MCAP log {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP writer failed (the message ends with the OS error, e.g. "No space left on device
    /// (os error 28)").
    #[error("MCAP writer failed on {path}: {}", with_cause(source))]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// The logger thread panicked.
    #[error("the logger thread panicked")]
    Panicked,
}

/// An error's text followed by its causes' (the MCAP writer's I/O error wraps the OS error).
fn with_cause(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(inner) = cause {
        let _ = write!(text, ": {inner}");
        cause = inner.source();
    }
    text
}

/// Logger settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoggerOptions {
    /// Log every `n`-th tick's samples (`>= 1`); tracker samples, events and the stop are always
    /// logged.
    pub tick_decimation: u32,
    /// Close the current MCAP chunk and write it to the file at least this often, ms (`>= 1`):
    /// what a hard kill of the process can lose.
    pub flush_interval_ms: u32,
}

impl Default for LoggerOptions {
    /// Every tick, written out every [`DEFAULT_FLUSH_INTERVAL_MS`].
    fn default() -> Self {
        Self { tick_decimation: 1, flush_interval_ms: DEFAULT_FLUSH_INTERVAL_MS }
    }
}

/// The default [`LoggerOptions::flush_interval_ms`]: a quarter of the 1 s a killed run may lose
/// (issue 12), so that a logger thread that is late by a few hundred ms still meets it.
pub const DEFAULT_FLUSH_INTERVAL_MS: u32 = 250;

/// What the logger wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct LogSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages written.
    pub messages: u64,
    /// Tick records received (logged or decimated).
    pub ticks_received: u64,
    /// The stop written last.
    pub stop: StopReason,
    /// The first write that failed, with the OS error (`None`: the log is complete). After it
    /// nothing more was written: the file holds what was written before (a reader finds its
    /// readable prefix).
    pub error: Option<String>,
}
struct Channels {
    pose: u16,
    setpoint_transform: u16,
    setpoints: u16,
    actuators: u16,
    timing: u16,
    tracker: u16,
    events: u16,
    stop: u16,
}

struct LogWriter {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: Channels,
    sequence: u32,
    messages: u64,
    /// Wall-clock ns since the epoch minus CLOCK_MONOTONIC ns, taken at the start.
    epoch_offset_ns: i128,
    buffer: String,
    /// `/scene` and `/tf` of the live view (`log_scene`), when a model was given.
    scene: Option<SceneLog>,
}

impl LogWriter {
    fn create(
        path: &Path,
        metadata: &BTreeMap<String, String>,
        model: Option<RobotModel>,
    ) -> Result<Self, LogError> {
        let mcap_error = |source| LogError::Mcap { path: path.to_path_buf(), source };
        let file = File::create(path).map_err(|source| LogError::Io { path: path.to_path_buf(), source })?;
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("parapose-rt/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_error)?;
        let json = "jsonschema";
        let frame = writer
            .add_schema("foxglove.FrameTransform", json, FRAME_TRANSFORM_SCHEMA.as_bytes())
            .map_err(mcap_error)?;
        let log = writer.add_schema("foxglove.Log", json, LOG_SCHEMA.as_bytes()).map_err(mcap_error)?;
        let setpoints_schema = object_schema(
            "parapose.Setpoints",
            &[
                ("tick", r#"{"type":"integer"}"#),
                ("time_s", r#"{"type":"number"}"#),
                ("pose_setpoint", SIX),
                ("joint_setpoints_rad", SIX),
            ],
        );
        let setpoints =
            writer.add_schema("parapose.Setpoints", json, setpoints_schema.as_bytes()).map_err(mcap_error)?;
        let actuator_schema = object_schema(
            "parapose.ActuatorState",
            &[
                ("tick", r#"{"type":"integer"}"#),
                ("joint_angles_rad", SIX),
                ("voltages_v", SIX),
                ("flags", r#"{"type":"integer"}"#),
            ],
        );
        let actuators = writer
            .add_schema("parapose.ActuatorState", json, actuator_schema.as_bytes())
            .map_err(mcap_error)?;
        let timing_schema = object_schema(
            "parapose.LoopTiming",
            &[
                ("tick", r#"{"type":"integer"}"#),
                ("period_error_ns", r#"{"type":"integer"}"#),
                ("compute_ns", r#"{"type":"integer"}"#),
                ("tracker_age_s", r#"{"type":["number","null"]}"#),
                ("feedback", r#"{"type":"string","enum":["fused","angle_only"]}"#),
                ("phase", r#"{"type":"string","enum":["running","stopping"]}"#),
            ],
        );
        let timing =
            writer.add_schema("parapose.LoopTiming", json, timing_schema.as_bytes()).map_err(mcap_error)?;
        let stop_schema = object_schema(
            "parapose.StopReason",
            &[
                ("code", r#"{"type":"integer"}"#),
                ("name", r#"{"type":"string"}"#),
                ("message", r#"{"type":"string"}"#),
                ("tick", r#"{"type":"integer"}"#),
                ("time_s", r#"{"type":"number"}"#),
                ("index", r#"{"type":["integer","null"]}"#),
                ("value", r#"{"type":["number","null"]}"#),
                ("timing", r#"{"type":"object"}"#),
                ("telemetry_dropped", r#"{"type":"integer"}"#),
            ],
        );
        let stop =
            writer.add_schema("parapose.StopReason", json, stop_schema.as_bytes()).map_err(mcap_error)?;
        let tracker = writer
            .add_schema("parapose.TrackerSample", json, TRACKER_SAMPLE_SCHEMA.as_bytes())
            .map_err(mcap_error)?;
        let none = BTreeMap::new();
        let mut channel =
            |schema, topic: &str| writer.add_channel(schema, topic, "json", &none).map_err(mcap_error);
        let channels = Channels {
            pose: channel(frame, "/platform/pose")?,
            setpoint_transform: channel(frame, "/platform/setpoint")?,
            setpoints: channel(setpoints, "/control/setpoints")?,
            actuators: channel(actuators, "/actuators/state")?,
            timing: channel(timing, "/loop/timing")?,
            tracker: channel(tracker, "/tracker/pose")?,
            events: channel(log, "/events")?,
            stop: channel(stop, "/stop")?,
        };
        let scene =
            model.map(|model| SceneLog::register(&mut writer, model)).transpose().map_err(mcap_error)?;
        let wall_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as i128)
            .unwrap_or(0);
        let epoch_offset_ns = wall_ns - i128::from(monotonic_now_ns());
        // The offset every log time is made with: a reader puts the ticks back on CLOCK_MONOTONIC
        // (to join the tracker's arrival times, or an emulator's truth recording) exactly.
        let mut metadata = metadata.clone();
        metadata.insert("epoch_offset_ns".into(), epoch_offset_ns.to_string());
        writer
            .write_metadata(&mcap::records::Metadata { name: "parapose.run".into(), metadata })
            .map_err(mcap_error)?;
        // On disk before the loop starts: a file that cannot be written is refused before motion.
        writer.flush().map_err(mcap_error)?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            channels,
            sequence: 0,
            messages: 0,
            epoch_offset_ns,
            buffer: String::with_capacity(1024),
            scene,
        })
    }

    fn log_time(&self, monotonic_ns: u64) -> u64 {
        (i128::from(monotonic_ns) + self.epoch_offset_ns).max(0) as u64
    }

    fn emit(&mut self, channel_id: u16, log_time_ns: u64) -> Result<(), LogError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, self.buffer.as_bytes())
            .map_err(|source| LogError::Mcap { path: self.path.clone(), source })?;
        self.messages += 1;
        Ok(())
    }

    fn tick(&mut self, r: &TickRecord) -> Result<(), LogError> {
        let t = self.log_time(r.monotonic_ns);
        self.buffer.clear();
        frame_transform(&mut self.buffer, t, "platform", &r.pose_estimate);
        self.emit(self.channels.pose, t)?;
        self.buffer.clear();
        frame_transform(&mut self.buffer, t, "platform_setpoint", &r.pose_setpoint);
        self.emit(self.channels.setpoint_transform, t)?;

        let b = &mut self.buffer;
        b.clear();
        b.push('{');
        timestamp(b, t);
        let _ = write!(b, r#","tick":{},"time_s":"#, r.tick);
        number(b, r.time_s);
        b.push_str(",\"pose_setpoint\":");
        array(b, &r.pose_setpoint);
        b.push_str(",\"joint_setpoints_rad\":");
        array(b, &r.joint_setpoints_rad);
        b.push('}');
        self.emit(self.channels.setpoints, t)?;

        let b = &mut self.buffer;
        b.clear();
        b.push('{');
        timestamp(b, t);
        let _ = write!(b, r#","tick":{},"joint_angles_rad":"#, r.tick);
        array(b, &r.joint_angles_rad);
        b.push_str(",\"voltages_v\":");
        array(b, &r.voltages_v);
        let _ = write!(b, r#","flags":{}}}"#, r.actuator_flags);
        self.emit(self.channels.actuators, t)?;

        let b = &mut self.buffer;
        b.clear();
        b.push('{');
        timestamp(b, t);
        let _ = write!(
            b,
            r#","tick":{},"period_error_ns":{},"compute_ns":{},"tracker_age_s":"#,
            r.tick, r.period_error_ns, r.compute_ns
        );
        number(b, r.tracker_age_s);
        let _ = write!(b, r#","feedback":"{}","phase":"{}"}}"#, r.feedback.name(), r.phase.name());
        self.emit(self.channels.timing, t)?;
        if let Some(scene) = &mut self.scene {
            let written = scene.tick(&mut self.writer, r, t, &mut self.sequence);
            self.messages += written.map_err(|source| LogError::Mcap { path: self.path.clone(), source })?;
        }
        Ok(())
    }

    fn tracker(&mut self, r: &TrackerRecord) -> Result<(), LogError> {
        if let Some(scene) = &mut self.scene {
            scene.tracker(r);
        }
        let t = self.log_time(r.sample.arrival_ns);
        let b = &mut self.buffer;
        b.clear();
        let _ = write!(
            b,
            r#"{{"tick":{},"sequence":{},"arrival_ns":{},"capture_ns":"#,
            r.tick, r.sample.sequence, r.sample.arrival_ns
        );
        match r.sample.capture_ns {
            Some(capture_ns) => {
                let _ = write!(b, "{capture_ns}");
            }
            None => b.push_str("null"),
        }
        let _ = write!(b, r#","accepted":{},"pose":"#, r.accepted);
        array(b, &r.sample.pose);
        b.push('}');
        self.emit(self.channels.tracker, t)
    }

    fn event(&mut self, e: &EventRecord) -> Result<(), LogError> {
        let t = self.log_time(e.monotonic_ns);
        let b = &mut self.buffer;
        b.clear();
        b.push('{');
        timestamp(b, t);
        let level = match e.kind {
            crate::telemetry::records::EventKind::Started
            | crate::telemetry::records::EventKind::TrackerRecovered => 2,
            _ => 3,
        };
        let mut message = format!("{} at tick {} (t = {:.3} s)", e.kind.name(), e.tick, e.time_s);
        if let Some(index) = e.index {
            let _ = write!(message, ", index {index}");
        }
        if e.value.is_finite() {
            let _ = write!(message, ", value {}", e.value);
        }
        let _ = write!(b, r#","level":{level},"message":"#);
        json_string(b, &message);
        b.push_str(r#","name":"#);
        json_string(b, e.kind.name());
        b.push_str(r#","file":"","line":0}"#);
        self.emit(self.channels.events, t)
    }

    fn stop(&mut self, s: &StopRecord) -> Result<(), LogError> {
        if let Some(scene) = &mut self.scene {
            let written = scene.last(&mut self.writer, &mut self.sequence);
            self.messages += written.map_err(|source| LogError::Mcap { path: self.path.clone(), source })?;
        }
        let t = self.log_time(s.monotonic_ns);
        let r = &s.reason;
        let b = &mut self.buffer;
        b.clear();
        b.push('{');
        timestamp(b, t);
        let _ = write!(b, r#","code":{},"name":"{}","message":"#, r.code.number(), r.code.name());
        json_string(b, r.code.message());
        let _ = write!(b, r#","tick":{},"time_s":"#, r.tick);
        number(b, r.time_s);
        b.push_str(",\"index\":");
        match r.index {
            Some(i) => {
                let _ = write!(b, "{i}");
            }
            None => b.push_str("null"),
        }
        b.push_str(",\"value\":");
        number(b, r.value);
        b.push_str(",\"timing\":");
        timing_json(b, &s.timing);
        let _ = write!(b, r#","telemetry_dropped":{}}}"#, s.telemetry_dropped);
        self.emit(self.channels.stop, t)
    }

    /// Close the current chunk and write it to the file (the readable prefix after a kill).
    fn flush(&mut self) -> Result<(), LogError> {
        self.writer.flush().map_err(|source| LogError::Mcap { path: self.path.clone(), source })
    }

    fn finish(mut self) -> Result<u64, LogError> {
        self.writer.finish().map_err(|source| LogError::Mcap { path: self.path.clone(), source })?;
        Ok(self.messages)
    }
}

/// A running logger thread.
pub struct McapLogger {
    handle: JoinHandle<LogSummary>,
}

/// Create the MCAP file at `path` (errors here, before any motion) and start the thread that
/// drains `receiver` into it. `metadata` is written as the MCAP metadata record `parapose.run`.
pub fn start_logger(
    path: &Path,
    receiver: TelemetryReceiver,
    options: LoggerOptions,
    metadata: BTreeMap<String, String>,
) -> Result<McapLogger, LogError> {
    start_logger_with_scene(path, receiver, options, metadata, None)
}

/// [`start_logger`], and with `model` the live view's scene and frames in the log (`/scene`,
/// `/tf`, at most `log_scene::SCENE_LOG_RATE_HZ`).
pub fn start_logger_with_scene(
    path: &Path,
    mut receiver: TelemetryReceiver,
    options: LoggerOptions,
    metadata: BTreeMap<String, String>,
    model: Option<RobotModel>,
) -> Result<McapLogger, LogError> {
    let mut log = LogWriter::create(path, &metadata, model)?;
    let mut state = Drain {
        decimation: u64::from(options.tick_decimation.max(1)),
        flush_interval_ns: u64::from(options.flush_interval_ms.max(1)) * 1_000_000,
        last_flush_ns: monotonic_now_ns(),
        unflushed: false,
        stop: None,
        ticks_received: 0,
        error: None,
    };
    let handle = std::thread::Builder::new()
        .name("parapose-logger".into())
        .spawn(move || {
            loop {
                match receiver.try_recv() {
                    Some(item) => state.handle(&mut log, &receiver, item),
                    // Drain what arrived between the check and the drop, then end.
                    None if receiver.sender_gone() => match receiver.try_recv() {
                        Some(item) => state.handle(&mut log, &receiver, item),
                        None => break,
                    },
                    None => {
                        state.flush_if_due(&mut log, &receiver);
                        std::thread::sleep(std::time::Duration::from_millis(2));
                    }
                }
            }
            let stop = match state.stop {
                Some(record) => record,
                None => {
                    // The loop ended without a stop record: say so, as the last message.
                    let record = StopRecord {
                        reason: StopReason::new(StopCode::Aborted, state.ticks_received, f64::NAN),
                        monotonic_ns: monotonic_now_ns(),
                        timing: TimingSummary::default(),
                        telemetry_dropped: 0,
                    };
                    if state.error.is_none() {
                        state.written(&receiver, log.stop(&record));
                    }
                    record
                }
            };
            let path = log.path.clone();
            let messages = log.messages;
            if state.error.is_none() {
                state.written(&receiver, log.finish().map(|_| ()));
            }
            LogSummary {
                path,
                messages,
                ticks_received: state.ticks_received,
                stop: stop.reason,
                error: state.error.map(|e| e.to_string()),
            }
        })
        .map_err(|source| LogError::Io { path: path.to_path_buf(), source })?;
    Ok(McapLogger { handle })
}

/// The logger thread's bookkeeping.
struct Drain {
    decimation: u64,
    flush_interval_ns: u64,
    last_flush_ns: u64,
    /// Messages written since the last flush.
    unflushed: bool,
    stop: Option<StopRecord>,
    ticks_received: u64,
    /// The first failed write; nothing is written after it.
    error: Option<LogError>,
}

impl Drain {
    fn handle(&mut self, log: &mut LogWriter, receiver: &TelemetryReceiver, item: TelemetryItem) {
        if let TelemetryItem::Tick(_) = item {
            self.ticks_received += 1;
        }
        if self.stop.is_some() || self.error.is_some() {
            return; // nothing is logged after the stop, or after a failed write
        }
        let written = match item {
            TelemetryItem::Tick(record) if record.tick % self.decimation == 0 => log.tick(&record),
            TelemetryItem::Tick(_) => Ok(()),
            TelemetryItem::Event(record) => log.event(&record),
            TelemetryItem::Tracker(record) => log.tracker(&record),
            TelemetryItem::Stop(record) => {
                self.stop = Some(record);
                log.stop(&record)
            }
        };
        self.unflushed = true;
        self.written(receiver, written);
        self.flush_if_due(log, receiver);
    }

    /// Close the chunk when the interval has passed since the last flush.
    fn flush_if_due(&mut self, log: &mut LogWriter, receiver: &TelemetryReceiver) {
        if !self.unflushed || self.error.is_some() {
            return;
        }
        let now_ns = monotonic_now_ns();
        if now_ns.saturating_sub(self.last_flush_ns) >= self.flush_interval_ns {
            self.last_flush_ns = now_ns;
            self.unflushed = false;
            self.written(receiver, log.flush());
        }
    }

    /// Keep the first error and tell the loop.
    fn written(&mut self, receiver: &TelemetryReceiver, result: Result<(), LogError>) {
        if let Err(error) = result {
            if self.error.is_none() {
                receiver.report_log_failure();
                self.error = Some(error);
            }
        }
    }
}

impl McapLogger {
    /// Wait for the thread to write the stop and finalise the file (the ring's sender must have
    /// been dropped, or the stop record sent). A failed write is in [`LogSummary::error`]; `Err`
    /// only when the thread panicked.
    pub fn finish(self) -> Result<LogSummary, LogError> {
        self.handle.join().map_err(|_| LogError::Panicked)
    }
}
