//! The live view's scene in the run's log: `/scene` (`foxglove.SceneUpdate`) and `/tf`
//! (`foxglove.FrameTransforms`), protobuf with the SDK's schemas (the live view's own), written by
//! the logger thread at most [`SCENE_LOG_RATE_HZ`] (by the ticks' clock) and at the stop, so that
//! Foxglove draws the robot when it opens `run.mcap` (docs/run-log.md).

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use foxglove::messages::{FrameTransforms, SceneUpdate};
use foxglove::Encode;
use parapose_core::RobotModel;

use super::records::{TickRecord, TrackerRecord};
use super::scene::{frame_transforms, scene_update, SceneState, SCENE_TOPIC, TRANSFORMS_TOPIC};

/// The log's scene rate, Hz.
pub const SCENE_LOG_RATE_HZ: f64 = 30.0;

/// The scene's channels in one MCAP file and what the next scene needs.
pub struct SceneLog {
    model: RobotModel,
    scene_channel: u16,
    transforms_channel: u16,
    period_ns: u64,
    last_ns: Option<u64>,
    tracker_pose: Option<[f64; 6]>,
    /// The latest tick not drawn yet (drawn at the stop).
    pending: Option<SceneState>,
    buffer: Vec<u8>,
}

fn add_channel<T: Encode, W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    topic: &str,
) -> Result<u16, mcap::McapError> {
    // Every foxglove message has its schema; without one the channel would be schemaless (id 0).
    let schema_id = match T::get_schema() {
        Some(schema) => writer.add_schema(&schema.name, &schema.encoding, &schema.data)?,
        None => 0,
    };
    writer.add_channel(schema_id, topic, &T::get_message_encoding(), &BTreeMap::new())
}

impl SceneLog {
    /// Add the schemas and channels to `writer` (before its first message).
    pub fn register<W: Write + Seek>(
        writer: &mut mcap::Writer<W>,
        model: RobotModel,
    ) -> Result<Self, mcap::McapError> {
        Ok(Self {
            model,
            scene_channel: add_channel::<SceneUpdate, W>(writer, SCENE_TOPIC)?,
            transforms_channel: add_channel::<FrameTransforms, W>(writer, TRANSFORMS_TOPIC)?,
            period_ns: (1e9 / SCENE_LOG_RATE_HZ) as u64,
            last_ns: None,
            tracker_pose: None,
            pending: None,
            buffer: Vec::with_capacity(4096),
        })
    }

    /// Remember an accepted tracker sample's pose (the ghost).
    pub fn tracker(&mut self, record: &TrackerRecord) {
        if record.accepted {
            self.tracker_pose = Some(record.sample.pose);
        }
    }

    /// The scene and frames of `record` at `log_time_ns` when one is due; the number of messages
    /// written (0 or 2), each with the next of `sequence`.
    pub fn tick<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        record: &TickRecord,
        log_time_ns: u64,
        sequence: &mut u32,
    ) -> Result<u64, mcap::McapError> {
        let state = SceneState::of(record, log_time_ns, self.tracker_pose);
        if self.last_ns.is_some_and(|last| record.monotonic_ns < last + self.period_ns) {
            self.pending = Some(state);
            return Ok(0);
        }
        self.pending = None;
        self.last_ns = Some(record.monotonic_ns);
        self.write(writer, &state, sequence)
    }

    /// The last tick's scene, if it was not drawn (at the stop: the final state is in the log).
    pub fn last<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        sequence: &mut u32,
    ) -> Result<u64, mcap::McapError> {
        match self.pending.take() {
            Some(state) => self.write(writer, &state, sequence),
            None => Ok(0),
        }
    }

    fn write<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        state: &SceneState,
        sequence: &mut u32,
    ) -> Result<u64, mcap::McapError> {
        let log_time_ns = state.log_time_ns;
        let mut write = |channel_id: u16, buffer: &[u8]| {
            *sequence = sequence.wrapping_add(1);
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: *sequence,
                log_time: log_time_ns,
                publish_time: log_time_ns,
            };
            writer.write_to_known_channel(&header, buffer)
        };
        self.buffer.clear();
        // Encoding into a Vec cannot fail (it grows).
        let _ = scene_update(&self.model, state).encode(&mut self.buffer);
        write(self.scene_channel, &self.buffer)?;
        self.buffer.clear();
        let _ = frame_transforms(state).encode(&mut self.buffer);
        write(self.transforms_channel, &self.buffer)?;
        Ok(2)
    }
}
