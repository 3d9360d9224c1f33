//! A streamed-setpoint run on the simulated plant, fed through a real loopback socket by a sender
//! thread that plays a script of datagrams at their times (what the stream tests and its
//! allocation test share).

use std::net::{SocketAddr, UdpSocket};
use std::thread::JoinHandle;
use std::time::Duration;

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::protocol::{PoseBounds, SetpointDatagram, SETPOINT_DATAGRAM_LEN};
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::{Pose, RobotModel};
use parapose_rt::control_loop::setpoint_follow::{FollowLimits, StreamedSetpoints};
use parapose_rt::drivers::setpoint_stream::{SetpointStream, SetpointStreamStats, SetpointStreamTiming};
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{
    Experiment, RealtimeRequest, RunOptions, RunReport, Runtime, RuntimeConfig, SimulatedPlant,
    TrajectoryClock,
};

#[path = "sim_plants.rs"]
#[allow(dead_code)] // the as-built plant is other tests'
mod sim_plants;
pub use sim_plants::TruePoseRecorder;

/// The sender's clock: the loop's plus this (another machine's monotonic clock), ns.
pub const SENDER_CLOCK_AHEAD_NS: u64 = 123_456_789_000;

/// The thesis robot's home pose, m and rad.
pub fn home() -> [f64; 6] {
    RobotModel::new(&thesis_spec()).unwrap().home().to_array()
}

/// One datagram of a script: when to send it (s after the start), and its bytes.
pub type Scripted = (f64, Vec<u8>);

/// A setpoint datagram's bytes.
pub fn setpoint(sequence: u64, sender_time_ns: u64, pose: [f64; 6], velocity: Option<[f64; 6]>) -> Vec<u8> {
    let mut out = [0u8; SETPOINT_DATAGRAM_LEN];
    SetpointDatagram::new(sequence, sender_time_ns, pose, velocity).encode(&mut out).unwrap();
    out.to_vec()
}

/// Plays `script` to `to` from `start_ns` (the loop's clock), each datagram at its time (the
/// thread allocates nothing once started).
pub fn play(script: Vec<Scripted>, to: SocketAddr, start_ns: u64) -> JoinHandle<()> {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    std::thread::spawn(move || {
        for (at_s, bytes) in script {
            let due_ns = start_ns + (at_s * 1e9) as u64;
            let now = monotonic_now_ns();
            if due_ns > now {
                std::thread::sleep(Duration::from_nanos(due_ns - now));
            }
            socket.send_to(&bytes, to).unwrap();
        }
    })
}

/// A path sent at `rate_hz` for `duration_s` from `start_s`: the pose at `t` and its velocity,
/// stamped on the sender's clock (the loop's plus [`SENDER_CLOCK_AHEAD_NS`]) at `t`.
pub fn path_script(
    start_ns: u64,
    start_s: f64,
    duration_s: f64,
    rate_hz: f64,
    first_sequence: u64,
    path: impl Fn(f64) -> ([f64; 6], [f64; 6]),
) -> Vec<Scripted> {
    let count = (duration_s * rate_hz).round() as u64;
    (0..count)
        .map(|k| {
            let t = start_s + k as f64 / rate_hz;
            let (pose, velocity) = path(t);
            let sender_ns = start_ns + (t * 1e9) as u64 + SENDER_CLOCK_AHEAD_NS;
            (t, setpoint(first_sequence + k, sender_ns, pose, Some(velocity)))
        })
        .collect()
}

/// A run of `duration_s` at 1 kHz from the home pose following a stream (limits `limits`) on
/// the simulated plant, with `thesis-pi` in the cascade structure.
pub struct StreamRun {
    pub runtime: Runtime,
    pub io: TruePoseRecorder,
    pub tracker: parapose_rt::SlotTracker,
    pub stream: SetpointStream,
    pub limits: FollowLimits,
}

impl StreamRun {
    pub fn new(duration_s: f64, limits: FollowLimits) -> Self {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let period_s = 1e-3;
        let samples = (duration_s / period_s).round() as usize + 1;
        let experiment = Experiment {
            model: model.clone().into(),
            setpoints: vec![home(); samples],
            controller: controller_preset("thesis-pi").unwrap(),
        };
        let config = RuntimeConfig {
            realtime: RealtimeRequest::NONE,
            trajectory_clock: TrajectoryClock::Deadlines,
            ..RuntimeConfig::default()
        };
        let runtime = Runtime::new(experiment, config).unwrap();
        let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
        let plant = SimulatedPlant::new(
            model.into(),
            &actuators,
            &runtime.feedforward()[0],
            &Pose::from_array(home()),
            period_s,
        )
        .unwrap();
        let (plant, tracker) = plant.with_tracker(TrackerParams::THESIS, 3).unwrap();
        let io = TruePoseRecorder::new(plant, samples + 4096);
        let stream =
            SetpointStream::spawn("127.0.0.1:0", PoseBounds::DEFAULT, SetpointStreamTiming::default())
                .unwrap();
        Self { runtime, io, tracker, stream, limits }
    }

    /// Plays `script` (times from the run's start) and runs; the report and the stream's counts.
    #[allow(dead_code)] // the allocation test counts its runs
    pub fn run(
        self,
        script: impl FnOnce(u64) -> Vec<Scripted>,
    ) -> (RunReport, SetpointStreamStats, Vec<[f64; 6]>) {
        let (report, stats, poses, _) = self.run_counted(script, || 0);
        (report, stats, poses)
    }

    /// [`run`](Self::run), with `count()` read just before the run and after it (the sender
    /// started, the script built): the count's increase over the run.
    pub fn run_counted(
        mut self,
        script: impl FnOnce(u64) -> Vec<Scripted>,
        count: impl Fn() -> u64,
    ) -> (RunReport, SetpointStreamStats, Vec<[f64; 6]>, u64) {
        let start_ns = monotonic_now_ns();
        let sender = play(script(start_ns), self.stream.local_addr(), start_ns);
        let streamed = StreamedSetpoints { source: self.stream.source(), limits: self.limits };
        let options =
            RunOptions { stream: Some(streamed), initial_state_wait_s: 0.0, ..RunOptions::default() };
        let before = count();
        let report = self.runtime.run(&mut self.tracker, &mut self.io, options).unwrap();
        let counted = count() - before;
        sender.join().unwrap();
        (report, self.stream.stop(), self.io.poses, counted)
    }
}
