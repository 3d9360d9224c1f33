//! Criterion benchmarks of the closed-loop simulator (issue 3's speed target).
//!
//! The scenario is `thesis-nonlinear` as the Python API runs it: plant and model the `thesis`
//! preset, the `thesis-nonlinear` trajectory for 10 s at 1 kHz (10 001 samples), controller
//! `thesis-ga-pid`, six nonlinear motors spread 3 % with actuator seed 7, nominal servo, ideal
//! sensor and pose feedback (`SimConfig::default()`).
//!
//! - `simulation/thesis_nonlinear_10s`: one run (no signals recorded), single thread. Real-time
//!   factor = 10 s / the time of one run.
//! - `simulation/batch64_sequential` and `simulation/batch64_rayon`: 64 variants (the GA-PID gains
//!   scaled by 0.8 … 1.2, as `tests/sim_closed_loop.rs` prints them) one after the other on the
//!   calling thread, and through `simulate_batch` on rayon's global pool (all cores).
//!
//! Before criterion runs (only under `cargo bench`), a plain-text block prints the median of
//! repeated timings: ms per run, the real-time factor, and the batch speed-up (sequential /
//! rayon) with the thread count; the batch results are checked to equal the sequential ones.
//!
//! `simulation --once` (the bench binary, e.g. `target/release/deps/simulation-* --once`) builds
//! the simulation and runs it once, for instruction counts under
//! `valgrind --tool=callgrind --toggle-collect='*Simulation::run_variant*'`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode};

use parapose_core::actuator::MotorModel;
use parapose_core::control::{controller_preset, ControllerSpec, PidGains, PidSpec, THESIS_GA_PID_GAINS};
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{simulate_batch, PlantActuators, SimConfig, SimSetup, Simulation, Variant};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;

/// Simulation step, s (1 kHz).
const DT_S: f64 = 1e-3;
/// Simulated duration of one run, s.
const DURATION_S: f64 = 10.0;
/// Runs in the batch.
const BATCH_RUNS: usize = 64;
/// Repetitions of the plain-text timings (their median is printed).
const REPEATS: usize = 15;
/// Repetitions of the plain-text batch timings.
const BATCH_REPEATS: usize = 5;

/// The `thesis-nonlinear` simulation with `thesis-ga-pid`, validated.
fn thesis_nonlinear() -> Simulation {
    let robot = RobotModel::new(&thesis_spec()).expect("the thesis preset is valid");
    let steps = (DURATION_S / DT_S).round() as usize;
    let setpoints =
        (0..=steps).map(|k| ThesisTrajectory::Nonlinear.pose_at(k as f64 * DT_S).to_array()).collect();
    let setup = SimSetup {
        plant: robot.clone().into(),
        model: robot.into(),
        setpoints,
        controller: controller_preset("thesis-ga-pid").expect("a built-in preset"),
        actuators: PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 7),
        config: SimConfig::default(),
    };
    Simulation::new(setup).expect("the thesis-nonlinear scenario is feasible")
}

/// 64 variants: the GA-PID gains with Kp, Kd × f and Ki / f, f = 0.8 … 1.2.
fn variants() -> Vec<Variant> {
    (0..BATCH_RUNS)
        .map(|i| {
            let f = 0.8 + 0.4 * i as f64 / (BATCH_RUNS - 1) as f64;
            let g = THESIS_GA_PID_GAINS;
            let gains = PidGains { kp: g.kp * f, ki: g.ki / f, kd: g.kd * f };
            Variant { controller: Some(ControllerSpec::Pid(PidSpec::new(gains))), ..Variant::default() }
        })
        .collect()
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Median wall time of `repeats` calls of `work`, s.
fn median_time(repeats: usize, mut work: impl FnMut()) -> f64 {
    median(
        (0..repeats)
            .map(|_| {
                let start = Instant::now();
                work();
                start.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn print_statistics(simulation: &Simulation, variants: &[Variant]) {
    let summary = simulation.run(None).expect("the setup is valid");
    assert!(summary.status.is_completed(), "{}", summary.status);
    let single_s = median_time(REPEATS, || {
        black_box(simulation.run(None).expect("valid"));
    });
    let sequential: Vec<_> =
        variants.iter().map(|v| simulation.run_variant(v, None).expect("valid")).collect();
    let batch: Vec<_> = simulate_batch(simulation, variants).into_iter().map(|r| r.expect("valid")).collect();
    assert_eq!(format!("{sequential:?}"), format!("{batch:?}"), "the batch must equal the sequential runs");
    let sequential_s = median_time(BATCH_REPEATS, || {
        for variant in variants {
            black_box(simulation.run_variant(variant, None).expect("valid"));
        }
    });
    let batch_s = median_time(BATCH_REPEATS, || {
        black_box(simulate_batch(simulation, variants));
    });
    let completed = batch.iter().filter(|s| s.status.is_completed()).count();
    println!("parapose simulation statistics (thesis-nonlinear, thesis-ga-pid, nonlinear motors 3 % seed 7)");
    println!(
        "  one {DURATION_S:.0} s run at 1 kHz, single thread (median of {REPEATS}): {:.2} ms, {:.0}x real time \
         (max FK iterations {})",
        single_s * 1e3,
        DURATION_S / single_s,
        summary.max_fk_iterations
    );
    println!(
        "  {BATCH_RUNS} variants (median of {BATCH_REPEATS}): {:.0} ms one after the other, {:.0} ms with \
         simulate_batch on {} threads: speed-up {:.2}x ({completed} of {BATCH_RUNS} completed)",
        sequential_s * 1e3,
        batch_s * 1e3,
        rayon::current_num_threads(),
        sequential_s / batch_s
    );
    println!();
}

fn bench_simulation(criterion: &mut Criterion, simulation: &Simulation, variants: &[Variant]) {
    let mut group = criterion.benchmark_group("simulation");
    group.sampling_mode(SamplingMode::Flat).sample_size(20);
    group.bench_function("thesis_nonlinear_10s", |b| b.iter(|| simulation.run(black_box(None))));
    group.sample_size(10).measurement_time(Duration::from_secs(15));
    group.bench_function("batch64_sequential", |b| {
        b.iter(|| {
            for variant in variants {
                black_box(simulation.run_variant(black_box(variant), None).expect("valid"));
            }
        })
    });
    group.bench_function("batch64_rayon", |b| b.iter(|| simulate_batch(simulation, black_box(variants))));
    group.finish();
}

fn main() {
    let simulation = thesis_nonlinear();
    let arguments: Vec<String> = std::env::args().collect();
    if arguments.iter().any(|a| a == "--once") {
        let start = Instant::now();
        let summary = black_box(&simulation).run(None).expect("the setup is valid");
        println!("{} in {:.2} ms", summary.status, start.elapsed().as_secs_f64() * 1e3);
        return;
    }
    let variants = variants();
    // `cargo bench` passes `--bench`; `cargo test --benches` and `--list` do not need the block.
    if arguments.iter().any(|a| a == "--bench") && !arguments.iter().any(|a| a == "--list") {
        print_statistics(&simulation, &variants);
    }
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    bench_simulation(&mut criterion, &simulation, &variants);
    criterion.final_summary();
}
