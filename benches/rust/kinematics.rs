//! Criterion benchmarks of the kinematics of the `thesis` preset.
//!
//! - `ik/single_pose`: one closed-form IK.
//! - `ik/batch_100k`: IK of 100 000 workspace poses (rayon path), reported per element.
//! - `ik/lanes_10k/<level>`: IK of 10 000 of them on one thread with each kernel of the SIMD batch
//!   IK the CPU runs (`scalar` is the scalar IK pose by pose), per element.
//! - `fk/warm_1ms`: FK warm-started from the pose 1 ms earlier on `thesis-nonlinear` (cycles over
//!   precomputed `(angles, previous pose)` pairs of a 10 s run at 1 kHz).
//! - `fk/cold_from_home`: FK from home over a fixed set of seeded random workspace poses.
//! - `jacobian/condition_number`: `condition_number` over the same poses.
//!
//! Before criterion runs (only under `cargo bench`, i.e. with `--bench`), a plain-text block
//! prints the solver statistics the targets are about: warm-start iterations over each thesis
//! trajectory at 1 kHz, and cold-start convergence from home over 20 000 seeded workspace poses.
//!
//! Workspace poses are drawn uniformly from the box of the property tests
//! (`crates/parapose-core/tests/kinematics_properties.rs`): `|x|, |y| ≤ 25 mm`, `z` within home
//! ± 15 mm, `|alpha|, |beta|, |gamma| ≤ 0.06 rad`, kept when every leg's IK is ok.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, SamplingMode, Throughput};

use parapose_core::kinematics::{
    condition_number, forward_kinematics, inverse_kinematics, inverse_kinematics_batch,
    inverse_kinematics_lanes, FkOptions, FkStatus, IkSolution, SimdLevel,
};
use parapose_core::presets::thesis_spec;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use strum::VariantArray;

/// Largest `|x|`, `|y|` of a sampled pose, m (as in the property tests).
const MAX_XY_M: f64 = 0.025;
/// Largest `|z − z_home|` of a sampled pose, m.
const MAX_DZ_M: f64 = 0.015;
/// Largest `|alpha|`, `|beta|`, `|gamma|` of a sampled pose, rad.
const MAX_ANGLE_RAD: f64 = 0.06;
/// Control period of the warm-start runs, s.
const CONTROL_PERIOD_S: f64 = 1e-3;
/// Workspace poses of the cold-start statistics.
const COLD_STATISTICS_POSES: usize = 20_000;
/// Workspace poses the cold-FK and condition-number benchmarks cycle over.
const BENCH_POSES: usize = 1024;
/// Poses of the batch IK benchmark.
const BATCH_POSES: usize = 100_000;
/// Poses of the one-thread benchmark of each SIMD kernel.
const LANES_POSES: usize = 10_000;
/// Seeds of the pose draws.
const STATISTICS_SEED: u64 = 0x5041_5241_504f_5345;
const BENCH_SEED: u64 = 0x0bad_5eed_0000_0001;
const BATCH_SEED: u64 = 0x0bad_5eed_0000_0002;

/// xorshift64* (Vigna): a tiny deterministic generator, enough for drawing benchmark poses.
struct XorShift64Star(u64);

impl XorShift64Star {
    fn new(seed: u64) -> Self {
        // The state must not be zero.
        Self(seed.max(1))
    }

    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in `[low, high)`.
    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        low + (high - low) * unit
    }
}

/// Workspace poses drawn from the sampling box, and what the draws gave.
struct WorkspaceDraw {
    /// The poses whose IK is ok on every leg.
    poses: Vec<Pose>,
    /// Draws made.
    draws: usize,
    /// Draws rejected because a leg cannot reach the pose.
    unreachable: usize,
}

/// `count` workspace poses (IK ok on every leg) drawn from the sampling box with `seed`.
fn workspace_poses(model: &RobotModel, count: usize, seed: u64) -> WorkspaceDraw {
    let mut rng = XorShift64Star::new(seed);
    let home_z = model.home().position_m.z;
    let mut draw = WorkspaceDraw { poses: Vec::with_capacity(count), draws: 0, unreachable: 0 };
    while draw.poses.len() < count {
        draw.draws += 1;
        let pose = Pose::from_array([
            rng.uniform(-MAX_XY_M, MAX_XY_M),
            rng.uniform(-MAX_XY_M, MAX_XY_M),
            rng.uniform(home_z - MAX_DZ_M, home_z + MAX_DZ_M),
            rng.uniform(-MAX_ANGLE_RAD, MAX_ANGLE_RAD),
            rng.uniform(-MAX_ANGLE_RAD, MAX_ANGLE_RAD),
            rng.uniform(-MAX_ANGLE_RAD, MAX_ANGLE_RAD),
        ]);
        let solution = inverse_kinematics(model, &pose);
        if solution.is_ok() {
            draw.poses.push(pose);
        } else if !solution.is_reachable() {
            draw.unreachable += 1;
        }
    }
    draw
}

/// `(angles at t_k, pose at t_{k−1})` for `k = 1…` over `duration_s` at 1 kHz.
fn warm_start_pairs(
    model: &RobotModel,
    trajectory: ThesisTrajectory,
    duration_s: f64,
) -> Vec<([f64; LEG_COUNT], Pose)> {
    let steps = (duration_s / CONTROL_PERIOD_S).round() as usize;
    (1..=steps)
        .map(|k| {
            let pose = trajectory.pose_at(k as f64 * CONTROL_PERIOD_S);
            let previous = trajectory.pose_at((k - 1) as f64 * CONTROL_PERIOD_S);
            (inverse_kinematics(model, &pose).angles_rad, previous)
        })
        .collect()
}

/// Median and maximum of iteration counts.
fn median_max(mut values: Vec<u32>) -> (u32, u32) {
    if values.is_empty() {
        return (0, 0);
    }
    values.sort_unstable();
    (values[values.len() / 2], values[values.len() - 1])
}

/// Print the warm- and cold-start statistics.
fn print_statistics(model: &RobotModel) {
    let options = FkOptions::default();
    println!("parapose kinematics statistics (preset thesis, FkOptions::default())");
    for &trajectory in ThesisTrajectory::VARIANTS {
        let pairs = warm_start_pairs(model, trajectory, trajectory.default_duration_s());
        let mut iterations = Vec::with_capacity(pairs.len());
        let mut failures = 0;
        for (angles, previous) in &pairs {
            match forward_kinematics(model, angles, previous, &options) {
                Ok(solution) => iterations.push(solution.iterations),
                Err(_) => failures += 1,
            }
        }
        let (median, max) = median_max(iterations);
        println!(
            "  FK warm 1 ms, {:<17} {:>5} solves over {:>2.0} s at 1 kHz: iterations median {median}, \
             max {max}; failed {failures}",
            trajectory.name(),
            pairs.len(),
            trajectory.default_duration_s(),
        );
    }
    let WorkspaceDraw { poses, draws, unreachable } =
        workspace_poses(model, COLD_STATISTICS_POSES, STATISTICS_SEED);
    let mut iterations = Vec::with_capacity(poses.len());
    let mut failures = [0usize; 6];
    for pose in &poses {
        let angles = inverse_kinematics(model, pose).angles_rad;
        match forward_kinematics(model, &angles, &model.home(), &options) {
            Ok(solution) => iterations.push(solution.iterations),
            Err(failure) => failures[failure.status as usize] += 1,
        }
    }
    let converged = iterations.len();
    let (median, max) = median_max(iterations);
    println!(
        "  FK cold from home, {} seeded workspace poses ({draws} draws, {:.2} % IK-ok): \
         converged and verified {converged} ({:.3} %), iterations median {median}, max {max}",
        poses.len(),
        100.0 * poses.len() as f64 / draws as f64,
        100.0 * converged as f64 / poses.len() as f64,
    );
    println!(
        "    rejected draws: {unreachable} unreachable, {} outside the joint limits",
        draws - poses.len() - unreachable
    );
    let statuses = [
        FkStatus::NonFiniteInput,
        FkStatus::NotConverged,
        FkStatus::Singular,
        FkStatus::VerificationFailed,
        FkStatus::Stalled,
    ];
    for status in statuses {
        let count = failures[status as usize];
        if count > 0 {
            println!("    failed {}: {count}", status.name());
        }
    }
    println!();
}

fn bench_ik(criterion: &mut Criterion, model: &RobotModel) {
    let mut group = criterion.benchmark_group("ik");
    let pose = ThesisTrajectory::Nonlinear.pose_at(1.0);
    group
        .bench_function("single_pose", |b| b.iter(|| inverse_kinematics(black_box(model), black_box(&pose))));

    let poses = workspace_poses(model, BATCH_POSES, BATCH_SEED).poses;
    let poses: Vec<[f64; 6]> = poses.iter().map(Pose::to_array).collect();
    let mut solutions = vec![IkSolution::default(); poses.len()];
    group
        .throughput(Throughput::Elements(poses.len() as u64))
        .sampling_mode(SamplingMode::Flat)
        .sample_size(20);
    group.bench_function("batch_100k", |b| {
        b.iter(|| {
            inverse_kinematics_batch(black_box(model), black_box(&poses), &mut solutions);
            black_box(&solutions);
        })
    });
    // Each kernel of the SIMD batch IK on one thread, the scalar IK pose by pose beside them.
    let (poses, solutions) = (&poses[..LANES_POSES], &mut solutions[..LANES_POSES]);
    group.throughput(Throughput::Elements(LANES_POSES as u64));
    for level in SimdLevel::VARIANTS.iter().filter(|level| level.is_available()) {
        group.bench_function(format!("lanes_10k/{}", level.name()), |b| {
            b.iter(|| {
                inverse_kinematics_lanes(black_box(model.legs()), black_box(poses), solutions, *level);
                black_box(&solutions);
            })
        });
    }
    group.finish();
}

fn bench_fk(criterion: &mut Criterion, model: &RobotModel) {
    let options = FkOptions::default();
    let mut group = criterion.benchmark_group("fk");

    let trajectory = ThesisTrajectory::Nonlinear;
    let pairs = warm_start_pairs(model, trajectory, trajectory.default_duration_s());
    let mut next = 0;
    group.bench_function("warm_1ms", |b| {
        b.iter(|| {
            let (angles, previous) = &pairs[next];
            next = (next + 1) % pairs.len();
            forward_kinematics(black_box(model), black_box(angles), black_box(previous), &options)
        })
    });

    let poses = workspace_poses(model, BENCH_POSES, BENCH_SEED).poses;
    let angles: Vec<[f64; LEG_COUNT]> =
        poses.iter().map(|pose| inverse_kinematics(model, pose).angles_rad).collect();
    let home = model.home();
    let mut next = 0;
    group.bench_function("cold_from_home", |b| {
        b.iter(|| {
            let angle = &angles[next];
            next = (next + 1) % angles.len();
            forward_kinematics(black_box(model), black_box(angle), black_box(&home), &options)
        })
    });
    group.finish();
}

fn bench_jacobian(criterion: &mut Criterion, model: &RobotModel) {
    let mut group = criterion.benchmark_group("jacobian");
    let poses = workspace_poses(model, BENCH_POSES, BENCH_SEED).poses;
    let mut next = 0;
    group.bench_function("condition_number", |b| {
        b.iter(|| {
            let pose = &poses[next];
            next = (next + 1) % poses.len();
            condition_number(black_box(model), black_box(pose))
        })
    });
    group.finish();
}

fn main() {
    let model = RobotModel::new(&thesis_spec()).expect("the thesis preset is valid");
    // `cargo bench` passes `--bench`; `cargo test --benches` and `--list` do not need the block.
    let arguments: Vec<String> = std::env::args().collect();
    if arguments.iter().any(|a| a == "--bench") && !arguments.iter().any(|a| a == "--list") {
        print_statistics(&model);
    }
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    bench_ik(&mut criterion, &model);
    bench_fk(&mut criterion, &model);
    bench_jacobian(&mut criterion, &model);
    criterion.final_summary();
}
