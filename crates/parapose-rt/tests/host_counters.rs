//! The overruns' accounting reads the loop thread's counters once a tick: what that costs, and that
//! an overrun caused by a driver burning or sleeping 4 ms in the exchange is recorded with the cause
//! its counters give.

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::time::host_counters::ThreadCounterReader;
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, Experiment, IoFault, NoTracker, OverrunCause,
    RealtimeRequest, RunOptions, Runtime, RuntimeConfig, SimulatedPlant, StopCode,
};

#[test]
fn reading_the_counters_costs_microseconds() {
    let reader = ThreadCounterReader::for_this_thread();
    let reads = 20_000;
    let start = std::time::Instant::now();
    let mut last = reader.read();
    for _ in 0..reads {
        last = std::hint::black_box(reader.read());
    }
    let per_read_us = start.elapsed().as_secs_f64() * 1e6 / reads as f64;
    eprintln!("ThreadCounterReader::read: {per_read_us:.2} µs a read ({last:?})");
    assert!(per_read_us < 50.0, "{per_read_us} µs");
}

/// Burns CPU (`burn`) or sleeps (not) for 4 ms in the exchanges in `at`.
struct SlowIo {
    inner: SimulatedPlant,
    exchanges: usize,
    at: std::ops::Range<usize>,
    burn: bool,
}

impl ActuatorIo for SlowIo {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.inner.read_state(timeout_ns)
    }
    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.exchanges += 1;
        if self.at.contains(&self.exchanges) {
            let start = std::time::Instant::now();
            let pause = std::time::Duration::from_millis(4);
            if self.burn {
                while start.elapsed() < pause {
                    std::hint::spin_loop();
                }
            } else {
                std::thread::sleep(pause);
            }
        }
        self.inner.exchange(command, timeout_ns)
    }
}

#[test]
fn a_slow_exchange_is_explained_by_the_ticks_own_work() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let setpoints =
        (0..=300).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let config = RuntimeConfig { realtime: RealtimeRequest::NONE, ..RuntimeConfig::default() };
    let runtime = Runtime::new(experiment, config).unwrap();
    for burn in [true, false] {
        let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
        let start = Pose::from_array(runtime.experiment().setpoints[0]);
        let plant =
            SimulatedPlant::new(model.clone().into(), &actuators, &runtime.feedforward()[0], &start, 1e-3)
                .unwrap();
        let mut io = SlowIo { inner: plant, exchanges: 0, at: 100..103, burn };
        let report = runtime.run(&mut NoTracker, &mut io, RunOptions::default()).unwrap();
        assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
        let o = report.overruns;
        eprintln!("burn {burn}: {} explained overruns, by cause {:?}", o.count, o.by_cause);
        assert!(o.count >= 3 && o.count <= report.timing.overruns, "{o:?}");
        assert_eq!(o.by_cause.iter().sum::<u64>(), o.count);
        // The 4 ms exchanges (their ticks are the deadlines', skipped ones counted).
        let slow: Vec<_> =
            o.largest.iter().flatten().filter(|r| r.compute_ns + r.run_delay_ns >= 3_500_000).collect();
        assert!(slow.len() >= 3, "{o:?}");
        for r in slow {
            assert!(r.overrun_ns > 2_000_000, "{r:?}");
            // Its own work (burning, or sleeping in the driver: waiting for the actuators), unless
            // another thread had the CPU for longer meanwhile (a loaded machine).
            let cause =
                if r.compute_ns >= r.run_delay_ns { OverrunCause::Compute } else { OverrunCause::Preempted };
            assert_eq!(r.cause, cause, "{r:?}");
            assert!(r.host_ns < r.compute_ns.max(r.run_delay_ns), "{r:?}");
            if !burn {
                assert!(r.voluntary_switches >= 1, "{r:?}");
            }
        }
    }
}
