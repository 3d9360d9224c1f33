//! How a run's log ends: the file on disk is a readable MCAP prefix at most the flush interval
//! behind the loop while the run goes on (what a `kill -9` leaves), a path that cannot be written
//! is refused before any motion, and a write that fails mid-run (here: the file-size limit,
//! `EFBIG`, in a child process) stops the run with `log_write_failed` and the OS error.

use std::path::Path;
use std::time::{Duration, Instant};

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::RobotModel;
use parapose_rt::{
    Experiment, NoTracker, RealtimeRequest, RunOptions, RunReport, Runtime, RuntimeConfig, RuntimeError,
    SimulatedPlant, StopCode, TrajectoryClock,
};

/// A hold of the home pose for `duration_s` at `rate_hz`, against the simulated plant, logging to
/// `path`. No tracker: the stale-tracker limits are put out of the way.
fn hold_run(path: &Path, duration_s: f64, rate_hz: f64) -> Result<RunReport, RuntimeError> {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let home = model.home().to_array();
    let period_s = 1.0 / rate_hz;
    let samples = (duration_s * rate_hz).round() as usize + 1;
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints: vec![home; samples],
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let mut config = RuntimeConfig {
        period_s,
        exchange_timeout_s: period_s / 2.0,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    };
    config.limits.tracker_degrade_after_s = f64::INFINITY;
    config.limits.tracker_stop_after_s = f64::INFINITY;
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.0, 1);
    let mut plant = SimulatedPlant::new(
        model.clone().into(),
        &actuators,
        &runtime.feedforward()[0],
        &model.home(),
        period_s,
    )
    .unwrap();
    let options = RunOptions { log_path: Some(path), ..RunOptions::default() };
    runtime.run(&mut NoTracker, &mut plant, options)
}

/// The messages of an MCAP prefix up to its first unreadable record: (topic, log time ns).
fn readable_prefix(bytes: &[u8]) -> Vec<(String, u64)> {
    let Ok(stream) = mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
    else {
        return Vec::new();
    };
    stream.map_while(Result::ok).map(|m| (m.channel.topic.clone(), m.log_time)).collect()
}

fn wall_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64
}

/// While the loop runs, the file holds every message up to at most the flush interval (250 ms;
/// the bound asked is 1 s) before now, at 1 kHz and at 100 Hz.
#[test]
fn the_file_on_disk_trails_the_loop_by_at_most_the_flush_interval() {
    for rate_hz in [1000.0, 100.0] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let lags_s = std::thread::scope(|scope| {
            let run = scope.spawn(|| hold_run(&path, 3.0, rate_hz));
            let start = Instant::now();
            let mut lags_s = Vec::new();
            for snapshot_at_s in [0.7, 1.3, 2.1] {
                std::thread::sleep(Duration::from_secs_f64(snapshot_at_s).saturating_sub(start.elapsed()));
                // What a kill -9 at this instant leaves on disk.
                let now_ns = wall_ns();
                let bytes = std::fs::read(&path).unwrap();
                let messages = readable_prefix(&bytes);
                let last_ns = messages.iter().map(|(_, t)| *t).max().expect("messages on disk");
                lags_s.push(now_ns.saturating_sub(last_ns) as f64 * 1e-9);
            }
            let report = run.join().unwrap().unwrap();
            assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
            lags_s
        });
        eprintln!("{rate_hz} Hz: the file trails the loop by {lags_s:?} s");
        assert!(lags_s.iter().all(|lag| *lag <= 1.0), "{rate_hz} Hz: {lags_s:?}");
        // And the finished file reads to its /stop.
        let bytes = std::fs::read(&path).unwrap();
        let messages: Vec<_> = mcap::MessageStream::new(&bytes).unwrap().map(|m| m.unwrap()).collect();
        assert_eq!(messages.last().unwrap().channel.topic, "/stop");
    }
}

#[test]
fn a_log_path_that_cannot_be_written_is_refused_before_motion() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    std::os::unix::fs::symlink("/dev/full", &path).unwrap();
    match hold_run(&path, 1.0, 100.0) {
        Err(RuntimeError::Log(error)) => {
            let text = error.to_string();
            assert!(text.contains("No space left on device") && text.contains("run.mcap"), "{text}");
        }
        other => panic!("expected a log error before the run, got {other:?}"),
    }
}

const CHILD: &str = "PARAPOSE_LOG_ENDS_CHILD";
/// The child's file-size limit, bytes: the header and a few chunks (~0.25 s each) of a 1 kHz log fit.
const FILE_SIZE_LIMIT: u64 = 1_000_000;

/// In a child process (the limit is per process): `RLIMIT_FSIZE` with `SIGXFSZ` ignored, so a
/// write past the limit fails with `EFBIG` as a full disk fails with `ENOSPC`.
#[test]
fn a_write_that_fails_mid_run_stops_with_log_write_failed() {
    let dir = std::env::var_os(CHILD);
    if let Some(dir) = dir {
        let limit = libc::rlimit { rlim_cur: FILE_SIZE_LIMIT, rlim_max: FILE_SIZE_LIMIT };
        // SAFETY: plain system calls on this (child) process.
        unsafe {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &limit), 0);
        }
        let path = Path::new(&dir).join("run.mcap");
        let report = hold_run(&path, 5.0, 1000.0).unwrap();
        let log = report.log.as_ref().unwrap();
        println!("CHILD stop={} tick={} error={:?}", report.stop.code.name(), report.stop.tick, log.error);
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let output = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "a_write_that_fails_mid_run_stops_with_log_write_failed", "--nocapture"])
        .env(CHILD, dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&output.stderr));
    let line = stdout.lines().find(|l| l.starts_with("CHILD ")).unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("stop=log_write_failed"), "{line}");
    assert!(line.contains("File too large"), "the OS error is named: {line}");
    let tick: u64 = line.split("tick=").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(tick < 5000, "the run stopped early: {line}");
    // What was written before the failure reads.
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    assert!(bytes.len() as u64 <= FILE_SIZE_LIMIT);
    assert!(readable_prefix(&bytes).iter().any(|(topic, _)| topic == "/control/setpoints"));
}
