//! Criterion benchmarks of the 6-UPS kinematics of the `linuxcnc-hexapod` preset (issue 14).
//!
//! - `ups_ik/single_pose`: one closed-form IK with the stroke and cone checks.
//! - `ups_ik/joints_only`: the six strut readings alone (`strut_joints_m`, the controller's IK).
//! - `ups_fk/warm_1ms`: FK warm-started from the pose 1 ms earlier along `linuxcnc-hexapod-circle`
//!   (cycles over the precomputed `(joints, previous pose)` pairs of its 20 s at 1 kHz).
//! - `ups_fk/cold_from_home`: FK from home over seeded random workspace poses.
//! - `ups_jacobian/condition_number`: `condition_number` over the same poses.
//!
//! Before criterion runs (only under `cargo bench`), a plain-text block prints the solver
//! statistics the targets are about: warm-start iterations along the circle and cold-start
//! convergence from home over 20 000 seeded workspace poses. Workspace poses are drawn uniformly
//! from `|x|, |y| ≤ 100 mm`, `z` within home ± 60 mm, `|α|, |β|, |γ| ≤ 0.1 rad`, kept when every
//! strut is within its stroke and cones. Targets (issue 14): IK ≤ 0.15 µs; warm FK ≤ 1.5 µs median
//! and ≤ 3 iterations; cold FK ≤ 5 µs with ≥ 99.9 % converged and verified.

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use parapose_core::kinematics::ups::{
    condition_number, forward_kinematics, inverse_kinematics, strut_joints_m, UpsFkOptions,
};
use parapose_core::kinematics::FkStatus;
use parapose_core::model_ups::UpsModel;
use parapose_core::presets::linuxcnc_hexapod_spec;
use parapose_core::{Pose, LEG_COUNT};

/// Largest `|x|`, `|y|` of a sampled pose, m.
const MAX_XY_M: f64 = 0.1;
/// Largest `|z − z_home|` of a sampled pose, m.
const MAX_DZ_M: f64 = 0.06;
/// Largest `|alpha|`, `|beta|`, `|gamma|` of a sampled pose, rad.
const MAX_ANGLE_RAD: f64 = 0.1;
/// Control period of the warm-start run, s.
const CONTROL_PERIOD_S: f64 = 1e-3;
/// Duration of `linuxcnc-hexapod-circle`, s.
const CIRCLE_DURATION_S: f64 = 20.0;
/// Workspace poses of the cold-start statistics.
const COLD_STATISTICS_POSES: usize = 20_000;
/// Workspace poses the cold-FK and condition-number benchmarks cycle over.
const BENCH_POSES: usize = 1024;
/// Seeds of the pose draws.
const STATISTICS_SEED: u64 = 0x5354_4557_4152_5431;
const BENCH_SEED: u64 = 0x5354_4557_4152_5432;

/// The scenario `linuxcnc-hexapod-circle` (docs/design.md §3b) at `t_s`.
fn circle(t_s: f64) -> Pose {
    let (s, c) = (t_s / 2.0).sin_cos();
    Pose::from_array([0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s])
}

/// `count` workspace poses (IK ok on every strut) drawn with `seed`, and the draws made.
fn workspace_poses(model: &UpsModel, count: usize, seed: u64) -> (Vec<Pose>, usize) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let home_z = model.home().position_m.z;
    let mut poses = Vec::with_capacity(count);
    let mut draws = 0;
    while poses.len() < count {
        draws += 1;
        let pose = Pose::from_array([
            rng.random_range(-MAX_XY_M..MAX_XY_M),
            rng.random_range(-MAX_XY_M..MAX_XY_M),
            rng.random_range(home_z - MAX_DZ_M..home_z + MAX_DZ_M),
            rng.random_range(-MAX_ANGLE_RAD..MAX_ANGLE_RAD),
            rng.random_range(-MAX_ANGLE_RAD..MAX_ANGLE_RAD),
            rng.random_range(-MAX_ANGLE_RAD..MAX_ANGLE_RAD),
        ]);
        if inverse_kinematics(model, &pose).is_ok() {
            poses.push(pose);
        }
    }
    (poses, draws)
}

/// `(joints at t_k, pose at t_{k−1})` along the circle at 1 kHz.
fn warm_start_pairs(model: &UpsModel) -> Vec<([f64; LEG_COUNT], Pose)> {
    let steps = (CIRCLE_DURATION_S / CONTROL_PERIOD_S).round() as usize;
    (1..=steps)
        .map(|k| {
            let t_s = k as f64 * CONTROL_PERIOD_S;
            (strut_joints_m(model, &circle(t_s)), circle(t_s - CONTROL_PERIOD_S))
        })
        .collect()
}

/// Median and maximum of iteration counts.
fn median_max(mut values: Vec<u32>) -> (u32, u32) {
    values.sort_unstable();
    match values.len() {
        0 => (0, 0),
        n => (values[n / 2], values[n - 1]),
    }
}

/// Print the warm- and cold-start statistics.
fn print_statistics(model: &UpsModel) {
    let options = UpsFkOptions::default();
    println!("parapose 6-UPS kinematics statistics (preset linuxcnc-hexapod, UpsFkOptions::default())");
    let pairs = warm_start_pairs(model);
    let mut iterations = Vec::with_capacity(pairs.len());
    let mut worst_error_m: f64 = 0.0;
    for (k, (joints, previous)) in pairs.iter().enumerate() {
        if let Ok(solution) = forward_kinematics(model, joints, previous, &options) {
            iterations.push(solution.iterations);
            let target = circle((k + 1) as f64 * CONTROL_PERIOD_S);
            worst_error_m = worst_error_m.max((solution.pose.to_vector() - target.to_vector()).amax());
        }
    }
    let solved = iterations.len();
    let (median, max) = median_max(iterations);
    println!(
        "  FK warm 1 ms, linuxcnc-hexapod-circle, {} solves over 20 s at 1 kHz: iterations median \
         {median}, max {max}; failed {}; largest pose error {worst_error_m:.1e} (m, rad)",
        pairs.len(),
        pairs.len() - solved,
    );
    let (poses, draws) = workspace_poses(model, COLD_STATISTICS_POSES, STATISTICS_SEED);
    let mut iterations = Vec::with_capacity(poses.len());
    let mut failures = [0usize; 6];
    for pose in &poses {
        match forward_kinematics(model, &strut_joints_m(model, pose), &model.home(), &options) {
            Ok(solution) => iterations.push(solution.iterations),
            Err(failure) => failures[failure.status as usize] += 1,
        }
    }
    let converged = iterations.len();
    let (median, max) = median_max(iterations);
    println!(
        "  FK cold from home, {} seeded workspace poses ({draws} draws, {:.2} % within strokes and \
         cones): converged and verified {converged} ({:.3} %), iterations median {median}, max {max}",
        poses.len(),
        100.0 * poses.len() as f64 / draws as f64,
        100.0 * converged as f64 / poses.len() as f64,
    );
    for status in
        [FkStatus::NotConverged, FkStatus::Singular, FkStatus::VerificationFailed, FkStatus::Stalled]
    {
        let count = failures[status as usize];
        if count > 0 {
            println!("    failed {}: {count}", status.name());
        }
    }
    println!();
}

fn bench_ik(criterion: &mut Criterion, model: &UpsModel) {
    let mut group = criterion.benchmark_group("ups_ik");
    let pose = circle(1.0);
    group
        .bench_function("single_pose", |b| b.iter(|| inverse_kinematics(black_box(model), black_box(&pose))));
    group.bench_function("joints_only", |b| b.iter(|| strut_joints_m(black_box(model), black_box(&pose))));
    group.finish();
}

fn bench_fk(criterion: &mut Criterion, model: &UpsModel) {
    let options = UpsFkOptions::default();
    let mut group = criterion.benchmark_group("ups_fk");
    let pairs = warm_start_pairs(model);
    let mut next = 0;
    group.bench_function("warm_1ms", |b| {
        b.iter(|| {
            let (joints, previous) = &pairs[next];
            next = (next + 1) % pairs.len();
            forward_kinematics(black_box(model), black_box(joints), black_box(previous), &options)
        })
    });
    let joints: Vec<[f64; LEG_COUNT]> =
        workspace_poses(model, BENCH_POSES, BENCH_SEED).0.iter().map(|p| strut_joints_m(model, p)).collect();
    let home = model.home();
    let mut next = 0;
    group.bench_function("cold_from_home", |b| {
        b.iter(|| {
            let sample = &joints[next];
            next = (next + 1) % joints.len();
            forward_kinematics(black_box(model), black_box(sample), black_box(&home), &options)
        })
    });
    group.finish();
}

fn bench_jacobian(criterion: &mut Criterion, model: &UpsModel) {
    let mut group = criterion.benchmark_group("ups_jacobian");
    let poses = workspace_poses(model, BENCH_POSES, BENCH_SEED).0;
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
    let model = UpsModel::new(&linuxcnc_hexapod_spec()).expect("the linuxcnc-hexapod preset is valid");
    if std::env::args().any(|arg| arg == "--bench") {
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
