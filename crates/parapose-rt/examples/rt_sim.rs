//! Run the `thesis-experiment` trajectory at 1 kHz against the in-process simulated plant (the
//! digital twin's nonlinear actuators with a 3 % spread, and its 29 Hz tracker model) for N
//! seconds, write an MCAP log and print the loop timing, what SCHED_FIFO/mlockall gave, and the
//! stop reason. Ctrl-C stops in a controlled way.
//!
//! ```text
//! cargo run --release -p parapose-rt --example rt_sim -- --seconds 60 --log /tmp/rt_sim.mcap
//! options: --seconds S (20)  --controller NAME (thesis-pi; open-loop, thesis-pid, parapose-ff …)
//!          --mode setpoint|voltage (setpoint)  --log PATH (rt_sim.mcap)  --decimate N (1: every tick)
//!          --structure cascade|tracker_pose (cascade: the joint loop on the angles towards
//!          IK(setpoint − offset); tracker_pose: the thesis's, on IK(tracker pose))
//!          --no-realtime (do not ask for SCHED_FIFO and mlockall)
//!          --spin-us US (0: wake this long before each deadline and spin to it)
//! ```
//!
//! The logger writes ~5 MB/s of JSON at full rate; on a virtual machine whose disk is virtio, the
//! writeback can delay the loop's wake-ups by milliseconds even under SCHED_FIFO: for timing
//! measurements log to a tmpfs (`--log /dev/shm/run.mcap`) or decimate (`--decimate 10`).

use std::path::PathBuf;
use std::process::ExitCode;

use parapose_core::actuator::MotorModel;
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{controller_preset, model_based_preset};
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::{
    install_stop_signals, CommandMode, Experiment, LoggerOptions, RealtimeRequest, RunOptions, Runtime,
    RuntimeConfig, SimulatedPlant, StopCode, TrajectoryClock,
};

struct Args {
    seconds: f64,
    controller: String,
    mode: CommandMode,
    log: PathBuf,
    decimate: u32,
    structure: ControlStructure,
    realtime: bool,
    spin_us: f64,
}

fn parse() -> Result<Args, String> {
    let mut args = Args {
        seconds: 20.0,
        controller: "thesis-pi".into(),
        mode: CommandMode::Setpoint,
        log: PathBuf::from("rt_sim.mcap"),
        decimate: 1,
        structure: ControlStructure::Cascade,
        realtime: true,
        spin_us: 0.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--seconds" => {
                args.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?;
                if !(args.seconds > 0.0 && args.seconds.is_finite()) {
                    return Err("--seconds must be > 0".into());
                }
            }
            "--controller" => args.controller = value()?,
            "--mode" => {
                args.mode = match value()?.as_str() {
                    "setpoint" => CommandMode::Setpoint,
                    "voltage" => CommandMode::Voltage,
                    other => return Err(format!("--mode must be setpoint or voltage, got {other}")),
                }
            }
            "--log" => args.log = PathBuf::from(value()?),
            "--decimate" => args.decimate = value()?.parse().map_err(|e| format!("--decimate: {e}"))?,
            "--structure" => {
                args.structure = match value()?.as_str() {
                    "cascade" => ControlStructure::Cascade,
                    "tracker_pose" => ControlStructure::TrackerPose,
                    other => return Err(format!("--structure must be cascade or tracker_pose, got {other}")),
                }
            }
            "--no-realtime" => args.realtime = false,
            "--spin-us" => args.spin_us = value()?.parse().map_err(|e| format!("--spin-us: {e}"))?,
            "--help" | "-h" => {
                return Err("usage: rt_sim [--seconds S] [--controller NAME] [--mode setpoint|voltage] \
                            [--log PATH] [--decimate N] [--structure cascade|tracker_pose] [--no-realtime] \
                            [--spin-us US]"
                    .into())
            }
            other => return Err(format!("unknown option {other}; see --help")),
        }
    }
    Ok(args)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(args) => args,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(StopCode::Finished) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<StopCode, String> {
    let model = RobotModel::new(&thesis_spec()).map_err(|e| e.to_string())?;
    let period_s = 1e-3;
    let samples = (args.seconds / period_s).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * period_s).to_array()).collect();
    let nominal = MotorModel::nominal_nonlinear();
    let controller = controller_preset(&args.controller)
        .or_else(|| model_based_preset(&args.controller, [nominal; 6]))
        .ok_or(format!("unknown controller {:?}", args.controller))?;
    let experiment = Experiment { model: model.clone().into(), setpoints, controller };
    let realtime = if args.realtime { RealtimeRequest::default() } else { RealtimeRequest::NONE };
    // The simulated plant advances one period per exchange: the trajectory follows the ticks.
    let trajectory_clock = TrajectoryClock::Ticks;
    let config = RuntimeConfig {
        period_s,
        mode: args.mode,
        realtime,
        trajectory_clock,
        structure: args.structure,
        wake_spin_s: args.spin_us * 1e-6,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).map_err(|e| e.to_string())?;

    let actuators = PlantActuators::spread(nominal, 0.03, 1);
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let plant = SimulatedPlant::new(model.into(), &actuators, &runtime.feedforward()[0], &start, period_s)
        .map_err(|e| e.to_string())?;
    let (mut plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 2).map_err(|e| e.to_string())?;

    println!(
        "running thesis-experiment for {} s at 1 kHz, controller {}, {} mode, {} structure, log {}",
        args.seconds,
        args.controller,
        args.mode.name(),
        args.structure.name(),
        args.log.display()
    );
    let options = RunOptions {
        log_path: Some(&args.log),
        logger: LoggerOptions { tick_decimation: args.decimate.max(1), ..LoggerOptions::default() },
        stop_request: Some(install_stop_signals()),
        metadata: [("example".to_string(), "rt_sim".to_string())].into(),
        ..RunOptions::default()
    };
    let report = runtime.run(&mut tracker, &mut plant, options).map_err(|e| e.to_string())?;
    let t = &report.timing;
    let us = |ns: u64| ns as f64 / 1e3;
    println!("SCHED_FIFO (priority {:?}): {}", report.realtime.fifo_priority, report.realtime.fifo);
    println!("mlockall: {}", report.realtime.memory_lock);
    println!(
        "period error: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs over {} ticks",
        us(t.period_error.p50_ns),
        us(t.period_error.p99_ns),
        us(t.period_error.max_ns),
        t.ticks
    );
    println!(
        "wake-up lateness: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        us(t.lateness.p50_ns),
        us(t.lateness.p99_ns),
        us(t.lateness.max_ns)
    );
    println!(
        "compute per tick: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        us(t.compute.p50_ns),
        us(t.compute.p99_ns),
        us(t.compute.max_ns)
    );
    println!(
        "overruns: {} (max {:.1} µs), deadlines skipped: {}",
        t.overruns,
        us(t.max_overrun_ns),
        t.skipped_deadlines
    );
    println!(
        "tracker samples used: {}, angle-only ticks: {}, telemetry dropped: {}",
        report.tracker_samples_used, report.angle_only_ticks, report.telemetry_dropped
    );
    if let Some(log) = &report.log {
        println!("log: {} ({} messages)", log.path.display(), log.messages);
    }
    println!("stop: {}", report.stop);
    Ok(report.stop.code)
}
