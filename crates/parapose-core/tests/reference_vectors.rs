//! Reference vectors of the `thesis` preset: `tests/data/thesis-robot-ik-vectors.csv` holds 24 poses
//! `(x, y, z, alpha, beta, gamma)` (m, rad) with their six actuator angles (rad).
//!
//! - IK of each pose reproduces the tabulated angles within [`ANGLE_TOLERANCE_RAD`].
//! - FK of the tabulated angles, cold-started at home, converges (verified) to the tabulated pose
//!   within [`POSITION_TOLERANCE_M`] and [`ANGLE_TOLERANCE_RAD`], single-sample and batch.

use parapose_core::kinematics::{
    forward_kinematics, forward_kinematics_batch, inverse_kinematics, inverse_kinematics_batch, wrap_angle,
    FkBatchMode, FkBatchSample, FkOptions, FkStatus, IkSolution,
};
use parapose_core::presets::thesis_spec;
use parapose_core::{Pose, RobotModel, LEG_COUNT};

/// Path of the vectors, relative to this crate.
const VECTORS_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/thesis-robot-ik-vectors.csv");
/// The header line the file must have.
const HEADER: &str = "x_m,y_m,z_m,alpha_rad,beta_rad,gamma_rad,\
                      theta1_rad,theta2_rad,theta3_rad,theta4_rad,theta5_rad,theta6_rad";
/// Number of vectors the file must hold.
const VECTOR_COUNT: usize = 24;
/// Tolerance on actuator angles and on the pose angles, rad.
const ANGLE_TOLERANCE_RAD: f64 = 1e-12;
/// Tolerance on the pose position, m.
const POSITION_TOLERANCE_M: f64 = 1e-12;

/// One row of the file: pose (m, rad) and actuator angles (rad).
struct Vector {
    line: usize,
    pose: [f64; 6],
    angles_rad: [f64; LEG_COUNT],
}

fn read_vectors() -> Vec<Vector> {
    let text = std::fs::read_to_string(VECTORS_PATH)
        .unwrap_or_else(|err| panic!("cannot read {VECTORS_PATH}: {err}"));
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(index, line)| (index + 1, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));
    let (_, header) = lines.next().expect("the file has a header line");
    assert_eq!(header, HEADER, "unexpected header in {VECTORS_PATH}");
    lines
        .map(|(line, text)| {
            let values: Vec<f64> =
                text.split(',')
                    .map(|field| {
                        field.trim().parse().unwrap_or_else(|err| {
                            panic!("{VECTORS_PATH}:{line}: cannot parse {field:?}: {err}")
                        })
                    })
                    .collect();
            assert_eq!(values.len(), 12, "{VECTORS_PATH}:{line}: expected 12 fields");
            let mut pose = [0.0; 6];
            let mut angles_rad = [0.0; LEG_COUNT];
            pose.copy_from_slice(&values[..6]);
            angles_rad.copy_from_slice(&values[6..]);
            Vector { line, pose, angles_rad }
        })
        .collect()
}

fn model() -> RobotModel {
    RobotModel::new(&thesis_spec()).expect("the thesis preset is valid")
}

fn assert_angles_match(line: usize, solution: &IkSolution, expected: &[f64; LEG_COUNT]) {
    assert!(solution.is_ok(), "line {line}: IK status {:?}", solution.status);
    for (leg, (solved, given)) in solution.angles_rad.iter().zip(expected).enumerate() {
        let error = wrap_angle(solved - given).abs();
        assert!(
            error <= ANGLE_TOLERANCE_RAD,
            "line {line}, leg {}: IK {solved:e} vs {given:e} rad (error {error:e})",
            leg + 1
        );
    }
}

fn assert_pose_matches(line: usize, solved: &[f64; 6], expected: &[f64; 6]) {
    for k in 0..6 {
        let (tolerance, unit) =
            if k < 3 { (POSITION_TOLERANCE_M, "m") } else { (ANGLE_TOLERANCE_RAD, "rad") };
        let error = (solved[k] - expected[k]).abs();
        assert!(
            error <= tolerance,
            "line {line}, pose component {k}: FK {:e} vs {:e} {unit} (error {error:e})",
            solved[k],
            expected[k]
        );
    }
}

#[test]
fn file_holds_24_vectors() {
    assert_eq!(read_vectors().len(), VECTOR_COUNT);
}

#[test]
fn ik_reproduces_the_tabulated_angles() {
    let model = model();
    for vector in read_vectors() {
        let solution = inverse_kinematics(&model, &Pose::from_array(vector.pose));
        assert_angles_match(vector.line, &solution, &vector.angles_rad);
    }
}

#[test]
fn batch_ik_reproduces_the_tabulated_angles() {
    let model = model();
    let vectors = read_vectors();
    let poses: Vec<[f64; 6]> = vectors.iter().map(|v| v.pose).collect();
    let mut solutions = vec![inverse_kinematics(&model, &model.home()); poses.len()];
    inverse_kinematics_batch(&model, &poses, &mut solutions);
    for (vector, solution) in vectors.iter().zip(&solutions) {
        assert_angles_match(vector.line, solution, &vector.angles_rad);
    }
}

#[test]
fn fk_from_home_reproduces_the_tabulated_poses() {
    let model = model();
    for vector in read_vectors() {
        let solution = forward_kinematics(&model, &vector.angles_rad, &model.home(), &FkOptions::default())
            .unwrap_or_else(|failure| panic!("line {}: {failure}", vector.line));
        assert_pose_matches(vector.line, &solution.pose.to_array(), &vector.pose);
    }
}

#[test]
fn batch_fk_from_home_reproduces_the_tabulated_poses() {
    let model = model();
    let vectors = read_vectors();
    let angles: Vec<[f64; LEG_COUNT]> = vectors.iter().map(|v| v.angles_rad).collect();
    let mut samples = vec![FkBatchSample::default(); angles.len()];
    forward_kinematics_batch(
        &model,
        &angles,
        &model.home(),
        FkBatchMode::Cold,
        &FkOptions::default(),
        &mut samples,
    );
    for (vector, sample) in vectors.iter().zip(&samples) {
        assert_eq!(sample.status, FkStatus::Converged, "line {}: {sample:?}", vector.line);
        assert_pose_matches(vector.line, &sample.pose, &vector.pose);
    }
}
