//! What the motion-capture tracker drivers (NatNet, VRPN, QTM RT) share: which rigid body is the
//! platform and which, if any, the base reference ([`BodyChoice`], resolved against the names the
//! tracker describes: [`BodyNames`]); what a reader loop hands each decoded frame to
//! ([`FrameSink`]): the run's [`MocapPublisher`], which turns the platform body into the loop's
//! sample, or the probe's [`ProbeRecorder`], which keeps statistics of every body for
//! `parapose tracker probe` ([`ProbeReport`]).
//!
//! With a base reference the published pose is the platform's relative to the base body
//! (`T_base⁻¹ · T_platform`), which removes the motion of the tracker's stand; either way it is in
//! the tracker's frame or the base body's, and the calibration's tracker-to-base frame applies
//! after, as for every tracker.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use parapose_core::protocol::{MocapError, MocapFrame, PoseBounds};

use crate::drivers::io::{counters, Counter, LatestSample, SlotTracker};

/// One rigid body, by the tracker's id or by its name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BodySelector {
    /// The protocol's id (NatNet streaming id, VRPN sensor, QTM 6DOF index).
    Id(i32),
    /// The name the tracker gives it (Motive's and QTM's asset names).
    Name(String),
}

impl std::fmt::Display for BodySelector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BodySelector::Id(id) => write!(f, "id {id}"),
            BodySelector::Name(name) => write!(f, "{name:?}"),
        }
    }
}

/// Which body is the platform and which, if any, the base reference (the run file's
/// `[tracker] body` / `body_id` and `base_body` / `base_body_id`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BodyChoice {
    /// The body on the robot's platform.
    pub platform: BodySelector,
    /// A body fixed to the robot's base: the pose is then the platform relative to it.
    pub base: Option<BodySelector>,
}

/// The chosen bodies' ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResolvedBodies {
    /// The platform body's id.
    pub platform: i32,
    /// The base reference's id, if one was chosen.
    pub base: Option<i32>,
}

/// A body the tracker does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the tracker has no rigid body {wanted} ({role}); it streams: {available}")]
pub struct BodyChoiceError {
    /// The selector as given.
    pub wanted: String,
    /// `"platform"` or `"base reference"`.
    pub role: &'static str,
    /// The bodies it has, `"'Platform' (1), 'Tool' (2)"`, or `"no rigid body"`.
    pub available: String,
}

/// The rigid bodies a tracker describes: `(id, name)` pairs, from its own description (NatNet's
/// model definitions, QTM's 6DOF parameters; VRPN has sensor numbers only: no names).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BodyNames {
    bodies: Vec<(i32, String)>,
}

impl BodyNames {
    /// The description's bodies, in its order.
    pub fn new(bodies: Vec<(i32, String)>) -> Self {
        Self { bodies }
    }

    /// The `(id, name)` pairs.
    pub fn bodies(&self) -> &[(i32, String)] {
        &self.bodies
    }

    /// The name of body `id`, if described.
    pub fn name(&self, id: i32) -> Option<&str> {
        self.bodies.iter().find(|(i, _)| *i == id).map(|(_, name)| name.as_str())
    }

    /// The ids of `choice`'s bodies. An id is taken as it is when the tracker describes no bodies
    /// (VRPN), and must be described otherwise; a name must be described.
    pub fn resolve(&self, choice: &BodyChoice) -> Result<ResolvedBodies, BodyChoiceError> {
        let platform = self.resolve_one(&choice.platform, "platform")?;
        let base = choice.base.as_ref().map(|b| self.resolve_one(b, "base reference")).transpose()?;
        Ok(ResolvedBodies { platform, base })
    }

    fn resolve_one(&self, selector: &BodySelector, role: &'static str) -> Result<i32, BodyChoiceError> {
        let found = match selector {
            BodySelector::Id(id) if self.bodies.is_empty() => Some(*id),
            BodySelector::Id(id) => self.bodies.iter().find(|(i, _)| i == id).map(|(i, _)| *i),
            BodySelector::Name(name) => self.bodies.iter().find(|(_, n)| n == name).map(|(i, _)| *i),
        };
        found.ok_or_else(|| BodyChoiceError { wanted: selector.to_string(), role, available: self.listing() })
    }

    fn listing(&self) -> String {
        if self.bodies.is_empty() {
            return "no rigid body".into();
        }
        let names: Vec<String> = self.bodies.iter().map(|(id, name)| format!("'{name}' ({id})")).collect();
        names.join(", ")
    }
}

/// What a motion-capture reader loop hands every packet to.
pub trait FrameSink: Send + 'static {
    /// A decoded frame, received at `arrival_ns` (CLOCK_MONOTONIC).
    fn frame(&mut self, frame: &MocapFrame, arrival_ns: u64);
    /// A packet the decoder refused (counted, never used).
    fn refused(&mut self);
}

#[derive(Debug, Default)]
struct MocapCounts {
    frames: AtomicU64,
    published: AtomicU64,
    refused: AtomicU64,
    platform_missing: AtomicU64,
    platform_untracked: AtomicU64,
    base_missing: AtomicU64,
    base_untracked: AtomicU64,
    bad_pose: AtomicU64,
    implausible: AtomicU64,
    overflowed_bodies: AtomicU64,
}

/// What a [`MocapPublisher`] has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MocapStats {
    /// Frames decoded.
    pub frames: u64,
    /// Poses published into the slot.
    pub published: u64,
    /// Packets the decoder refused.
    pub refused: u64,
    /// Frames without the platform body.
    pub platform_missing: u64,
    /// Frames where the platform body was not tracked.
    pub platform_untracked: u64,
    /// Frames without the base reference body.
    pub base_missing: u64,
    /// Frames where the base reference body was not tracked.
    pub base_untracked: u64,
    /// Frames whose body poses were not finite or not unit quaternions.
    pub bad_pose: u64,
    /// Poses outside the plausibility bounds.
    pub implausible: u64,
    /// Bodies past the frame's capacity (not stored).
    pub overflowed_bodies: u64,
}

impl MocapStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        counters!(self; frames, published, refused, platform_missing, platform_untracked, base_missing,
            base_untracked, bad_pose, implausible, overflowed_bodies)
    }
}

/// The run's [`FrameSink`]: the platform body's pose (relative to the base reference, if chosen)
/// into the loop's latest-sample slot, with the frame's capture time; anything unusable counted.
#[derive(Debug)]
pub struct MocapPublisher {
    slot: Arc<LatestSample>,
    counts: Arc<MocapCounts>,
    bodies: ResolvedBodies,
    bounds: PoseBounds,
}

/// What the driver keeps of its publisher once the reader owns it: the loop's slot and the counts.
#[derive(Clone, Debug)]
pub struct MocapPublisherHandle {
    slot: Arc<LatestSample>,
    counts: Arc<MocapCounts>,
}

impl MocapPublisher {
    /// A publisher of `bodies`' pose within `bounds` (validated by the caller), and its handle.
    pub fn new(bodies: ResolvedBodies, bounds: PoseBounds) -> (MocapPublisher, MocapPublisherHandle) {
        let slot = LatestSample::new_shared();
        let counts = Arc::new(MocapCounts::default());
        let handle = MocapPublisherHandle { slot: slot.clone(), counts: counts.clone() };
        (MocapPublisher { slot, counts, bodies, bounds }, handle)
    }

    fn pose(&self, frame: &MocapFrame) -> Result<[f64; 6], &AtomicU64> {
        let c = &*self.counts;
        let platform = frame.body(self.bodies.platform).ok_or(&c.platform_missing)?;
        if !platform.tracked {
            return Err(&c.platform_untracked);
        }
        let pose = match self.bodies.base {
            None => platform.pose(),
            Some(id) => {
                let base = frame.body(id).ok_or(&c.base_missing)?;
                if !base.tracked {
                    return Err(&c.base_untracked);
                }
                platform.pose_relative_to(base)
            }
        };
        let pose = pose.map_err(|_: MocapError| &c.bad_pose)?;
        self.bounds.check(&pose).map_err(|_| &c.implausible)?;
        Ok(pose)
    }
}

impl FrameSink for MocapPublisher {
    fn frame(&mut self, frame: &MocapFrame, arrival_ns: u64) {
        let c = &*self.counts;
        c.frames.fetch_add(1, Ordering::Relaxed);
        c.overflowed_bodies.fetch_add(u64::from(frame.overflowed), Ordering::Relaxed);
        match self.pose(frame) {
            Ok(pose) => {
                match frame.capture_ns {
                    Some(capture_ns) => self.slot.publish_captured(&pose, arrival_ns, capture_ns),
                    None => self.slot.publish(&pose, arrival_ns),
                };
                c.published.fetch_add(1, Ordering::Relaxed);
            }
            Err(counter) => {
                counter.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    fn refused(&mut self) {
        self.counts.refused.fetch_add(1, Ordering::Relaxed);
    }
}

impl MocapPublisherHandle {
    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        SlotTracker::new(self.slot.clone())
    }

    /// The counts so far.
    pub fn stats(&self) -> MocapStats {
        let c = &*self.counts;
        let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
        MocapStats {
            frames: load(&c.frames),
            published: load(&c.published),
            refused: load(&c.refused),
            platform_missing: load(&c.platform_missing),
            platform_untracked: load(&c.platform_untracked),
            base_missing: load(&c.base_missing),
            base_untracked: load(&c.base_untracked),
            bad_pose: load(&c.bad_pose),
            implausible: load(&c.implausible),
            overflowed_bodies: load(&c.overflowed_bodies),
        }
    }
}

/// One body's statistics over a probe.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyReport {
    /// The protocol's id.
    pub id: i32,
    /// Its name, when the tracker describes one.
    pub name: Option<String>,
    /// Frames that carried it.
    pub frames_seen: u64,
    /// Frames where it was tracked (with a usable pose).
    pub frames_tracked: u64,
    /// Tracked samples per second of arrival time, Hz (NaN below two).
    pub rate_hz: f64,
    /// Standard deviation of the arrival interval between tracked samples, s (NaN below three).
    pub interval_jitter_s: f64,
    /// Mean capture → transmit latency the protocol reported, s (`None` when it has none).
    pub latency_s: Option<f64>,
    /// The pose of its last tracked sample, `(x, y, z, α, β, γ)` m and rad.
    pub last_pose: Option<[f64; 6]>,
}

/// What `parapose tracker probe` found.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeReport {
    /// The protocol, as the run file's `kind`.
    pub protocol: &'static str,
    /// The version spoken (e.g. NatNet `"4.1.0.0"`), as the tracker reported it.
    pub version: String,
    /// Frames decoded.
    pub frames: u64,
    /// Packets refused by the decoder.
    pub refused: u64,
    /// Frame numbers skipped between consecutive frames (frames lost on the way).
    pub frame_gaps: u64,
    /// Every body seen or described, by id.
    pub bodies: Vec<BodyReport>,
    /// Set-up faults found, each a sentence saying what to change.
    pub diagnoses: Vec<String>,
}

#[derive(Debug, Default)]
struct BodyTally {
    seen: u64,
    tracked: u64,
    first_arrival_ns: u64,
    last_arrival_ns: u64,
    interval_count: u64,
    interval_mean_s: f64,
    interval_m2_s2: f64,
    last_pose: Option<[f64; 6]>,
}

#[derive(Debug, Default)]
struct ProbeTally {
    frames: u64,
    refused: u64,
    frame_gaps: u64,
    last_frame_number: Option<u64>,
    latency_sum_s: f64,
    latency_count: u64,
    bodies: Vec<(i32, BodyTally)>,
}

/// The probe's [`FrameSink`]: statistics of every body (not a real-time path: it locks and
/// allocates for a new body).
#[derive(Clone, Debug, Default)]
pub struct ProbeRecorder {
    tally: Arc<Mutex<ProbeTally>>,
}

impl FrameSink for ProbeRecorder {
    fn frame(&mut self, frame: &MocapFrame, arrival_ns: u64) {
        let Ok(mut tally) = self.tally.lock() else { return };
        tally.frames += 1;
        if let Some(last) = tally.last_frame_number {
            let gap = frame.frame_number.wrapping_sub(last).wrapping_sub(1);
            if gap < u64::MAX / 2 {
                tally.frame_gaps += gap;
            }
        }
        tally.last_frame_number = Some(frame.frame_number);
        if let Some(latency_ns) = frame.latency_ns {
            tally.latency_sum_s += latency_ns as f64 * 1e-9;
            tally.latency_count += 1;
        }
        for body in frame.bodies() {
            let index = match tally.bodies.iter().position(|(id, _)| *id == body.id) {
                Some(index) => index,
                None => {
                    tally.bodies.push((body.id, BodyTally::default()));
                    tally.bodies.len() - 1
                }
            };
            let entry = &mut tally.bodies[index].1;
            entry.seen += 1;
            let Ok(pose) = body.pose() else { continue };
            if entry.tracked > 0 {
                let interval_s = arrival_ns.saturating_sub(entry.last_arrival_ns) as f64 * 1e-9;
                entry.interval_count += 1;
                let delta = interval_s - entry.interval_mean_s;
                entry.interval_mean_s += delta / entry.interval_count as f64;
                entry.interval_m2_s2 += delta * (interval_s - entry.interval_mean_s);
            } else {
                entry.first_arrival_ns = arrival_ns;
            }
            entry.tracked += 1;
            entry.last_arrival_ns = arrival_ns;
            entry.last_pose = Some(pose);
        }
    }

    fn refused(&mut self) {
        if let Ok(mut tally) = self.tally.lock() {
            tally.refused += 1;
        }
    }
}

impl ProbeRecorder {
    /// The report so far: every body seen, and every body `names` describes (seen or not).
    pub fn report(&self, protocol: &'static str, version: String, names: &BodyNames) -> ProbeReport {
        let empty = ProbeTally::default();
        let guard = self.tally.lock();
        let tally = guard.as_deref().unwrap_or(&empty);
        let latency_s = (tally.latency_count > 0).then(|| tally.latency_sum_s / tally.latency_count as f64);
        let mut ids: Vec<i32> = names.bodies().iter().map(|(id, _)| *id).collect();
        ids.extend(tally.bodies.iter().map(|(id, _)| *id).filter(|id| names.name(*id).is_none()));
        let bodies = ids
            .into_iter()
            .map(|id| {
                let none = BodyTally::default();
                let t = tally.bodies.iter().find(|(i, _)| *i == id).map_or(&none, |(_, t)| t);
                let span_s = t.last_arrival_ns.saturating_sub(t.first_arrival_ns) as f64 * 1e-9;
                BodyReport {
                    id,
                    name: names.name(id).map(str::to_owned),
                    frames_seen: t.seen,
                    frames_tracked: t.tracked,
                    rate_hz: if t.tracked >= 2 && span_s > 0.0 {
                        (t.tracked - 1) as f64 / span_s
                    } else {
                        f64::NAN
                    },
                    interval_jitter_s: if t.interval_count >= 2 {
                        (t.interval_m2_s2 / (t.interval_count - 1) as f64).sqrt()
                    } else {
                        f64::NAN
                    },
                    latency_s: if t.seen > 0 { latency_s } else { None },
                    last_pose: t.last_pose,
                }
            })
            .collect();
        ProbeReport {
            protocol,
            version,
            frames: tally.frames,
            refused: tally.refused,
            frame_gaps: tally.frame_gaps,
            bodies,
            diagnoses: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::io::TrackerSource;
    use parapose_core::protocol::MocapBody;

    fn frame(number: u64, bodies: &[MocapBody]) -> MocapFrame {
        let mut frame = MocapFrame::default();
        frame.frame_number = number;
        frame.capture_ns = Some(number * 1000);
        for body in bodies {
            frame.push(*body);
        }
        frame
    }

    fn at(id: i32, x: f64) -> MocapBody {
        MocapBody { id, position_m: [x, 0.0, 0.0], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0], tracked: true }
    }

    #[test]
    fn bodies_resolve_by_name_or_id_and_a_missing_one_names_those_that_exist() {
        let names = BodyNames::new(vec![(1, "Platform".into()), (2, "Base".into())]);
        let choice =
            BodyChoice { platform: BodySelector::Name("Platform".into()), base: Some(BodySelector::Id(2)) };
        assert_eq!(names.resolve(&choice).unwrap(), ResolvedBodies { platform: 1, base: Some(2) });
        let wrong = BodyChoice { platform: BodySelector::Name("Plat".into()), base: None };
        let message = names.resolve(&wrong).unwrap_err().to_string();
        assert_eq!(
            message,
            "the tracker has no rigid body \"Plat\" (platform); it streams: 'Platform' (1), 'Base' (2)"
        );
        let missing_id = BodyChoice { platform: BodySelector::Id(1), base: Some(BodySelector::Id(7)) };
        assert!(names.resolve(&missing_id).unwrap_err().to_string().contains("id 7 (base reference)"));
        // No description (VRPN): ids are taken as they are, names cannot be.
        let bare = BodyNames::default();
        assert_eq!(bare.resolve(&missing_id).unwrap(), ResolvedBodies { platform: 1, base: Some(7) });
        assert!(bare.resolve(&choice).unwrap_err().to_string().ends_with("it streams: no rigid body"));
    }

    #[test]
    fn the_publisher_publishes_the_platform_relative_to_the_base_and_counts_the_rest() {
        let bodies = ResolvedBodies { platform: 1, base: Some(2) };
        let (mut publisher, handle) = MocapPublisher::new(bodies, PoseBounds::DEFAULT);
        let mut source = handle.source();
        publisher.frame(&frame(1, &[at(1, 0.5), at(2, 0.2)]), 10);
        let sample = source.latest().unwrap();
        assert!((sample.pose[0] - 0.3).abs() < 1e-15);
        assert_eq!((sample.arrival_ns, sample.capture_ns), (10, Some(1000)));
        publisher.frame(&frame(2, &[at(2, 0.2)]), 20);
        publisher.frame(&frame(3, &[MocapBody { tracked: false, ..at(1, 0.5) }, at(2, 0.2)]), 30);
        publisher.frame(&frame(4, &[at(1, 0.5)]), 40);
        publisher.frame(&frame(5, &[at(1, 0.5), MocapBody { tracked: false, ..at(2, 0.2) }]), 50);
        publisher.frame(&frame(6, &[at(1, 9.0), at(2, 0.2)]), 60);
        publisher.frame(
            &frame(7, &[MocapBody { quaternion_wxyz: [2.0, 0.0, 0.0, 0.0], ..at(1, 0.5) }, at(2, 0.0)]),
            70,
        );
        publisher.refused();
        assert_eq!(source.latest().unwrap().sequence, 1, "nothing else was published");
        let stats = handle.stats();
        let expected = MocapStats {
            frames: 7,
            published: 1,
            refused: 1,
            platform_missing: 1,
            platform_untracked: 1,
            base_missing: 1,
            base_untracked: 1,
            bad_pose: 1,
            implausible: 1,
            overflowed_bodies: 0,
        };
        assert_eq!(stats, expected);
        assert_eq!(stats.counters().len(), 10);
    }

    #[test]
    fn the_probe_reports_every_body_with_its_rate_and_the_described_ones_unseen() {
        let mut recorder = ProbeRecorder::default();
        for k in 0..11u64 {
            let mut f = frame(k, &[at(1, 0.1), MocapBody { tracked: k % 2 == 0, ..at(5, 0.2) }]);
            f.latency_ns = Some(2_000_000);
            recorder.frame(&f, k * 10_000_000);
        }
        recorder.frame(&frame(13, &[at(1, 0.1)]), 120_000_000);
        recorder.refused();
        let names = BodyNames::new(vec![(1, "Platform".into()), (3, "Tool".into())]);
        let report = recorder.report("natnet", "4.1".into(), &names);
        assert_eq!((report.frames, report.refused, report.frame_gaps), (12, 1, 2));
        let ids: Vec<i32> = report.bodies.iter().map(|b| b.id).collect();
        assert_eq!(ids, [1, 3, 5]);
        let platform = &report.bodies[0];
        assert_eq!((platform.frames_seen, platform.frames_tracked), (12, 12));
        assert!((platform.rate_hz - 11.0 / 0.12).abs() < 1e-9, "{}", platform.rate_hz);
        assert!(platform.interval_jitter_s > 0.0);
        assert!((platform.latency_s.unwrap() - 2e-3).abs() < 1e-12);
        let tool = &report.bodies[1];
        assert_eq!((tool.name.as_deref(), tool.frames_seen, tool.latency_s), (Some("Tool"), 0, None));
        assert!(tool.rate_hz.is_nan());
        let unnamed = &report.bodies[2];
        assert_eq!((unnamed.name.as_deref(), unnamed.frames_seen, unnamed.frames_tracked), (None, 11, 6));
        assert!((unnamed.rate_hz - 50.0).abs() < 1e-9);
    }
}
