//! Targets relative to a moving body (issue 17, item 2; docs/cooperation.md, design §12): the
//! streamed pose is the tool body's `T_H` in the base frame, and the platform's target is
//! `T_H · T_rel`, with `T_rel` the run file's `relative_pose` (the platform's commanded pose in the
//! tool's frame).
//!
//! Poses are `(x, y, z, α, β, γ)`, m and rad, `R = Rz(γ)·Ry(β)·Rx(α)` (design §2), so the
//! composition is `p = p_H + R_H · p_rel`, `R = R_H · R_rel`, its angles read back in the same
//! convention (nalgebra's `euler_angles`, which is `Rz·Ry·Rx`). A streamed velocity of `T_H`
//! (the rates of its six components) becomes the target's by composing the pose one step
//! ahead along it: `(T(p_H + v·δ) − T(p_H)) / δ`, `δ` = 1 ms, the angles' difference wrapped to
//! `(−π, π]`. The composed target then passes the follower's checks (IK, joint limits, joint
//! speed) like any streamed target, and the controller's error is against it.
//!
//! No allocation, no panic: fixed-size arithmetic on the stack.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::f64::consts::{PI, TAU};

use crate::drivers::setpoint_stream::StreamTarget;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion};

/// The step of the velocity's composition, s.
const VELOCITY_STEP_S: f64 = 1e-3;

/// The rigid transform of a pose `(x, y, z, α, β, γ)`, m and rad.
fn isometry(pose: &[f64; 6]) -> Isometry3<f64> {
    let rotation = Rotation3::from_euler_angles(pose[3], pose[4], pose[5]);
    Isometry3::from_parts(
        Translation3::new(pose[0], pose[1], pose[2]),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// The pose `(x, y, z, α, β, γ)` of a rigid transform, m and rad (at `β = ±π/2` nalgebra's
/// choice of `α` and `γ`, the same rotation).
fn pose_of(transform: &Isometry3<f64>) -> [f64; 6] {
    let (alpha, beta, gamma) = transform.rotation.euler_angles();
    let p = transform.translation.vector;
    [p.x, p.y, p.z, alpha, beta, gamma]
}

/// `a − b` of two angles wrapped to `(−π, π]`, rad.
fn angle_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

/// `T_H · T_rel` of a tool pose and a relative pose, m and rad.
pub fn compose(tool_pose: &[f64; 6], relative_pose: &[f64; 6]) -> [f64; 6] {
    pose_of(&(isometry(tool_pose) * isometry(relative_pose)))
}

/// The platform's target of a streamed tool target: its pose `T_H · T_rel`, its velocity (when the
/// sender gave one) the composed pose's rate, its sequence and time the tool's.
pub fn relative_target(tool: &StreamTarget, relative_pose: &[f64; 6]) -> StreamTarget {
    let pose = compose(&tool.pose, relative_pose);
    let velocity = tool.velocity.map(|rate| {
        let ahead: [f64; 6] = std::array::from_fn(|i| tool.pose[i] + rate[i] * VELOCITY_STEP_S);
        let composed = compose(&ahead, relative_pose);
        std::array::from_fn(|i| {
            let change = if i < 3 { composed[i] - pose[i] } else { angle_difference(composed[i], pose[i]) };
            change / VELOCITY_STEP_S
        })
    });
    StreamTarget { sequence: tool.sequence, pose, velocity, time_ns: tool.time_ns }
}

/// What a relative run reports: the relative pose in force, the last accepted tool pose `T_H`
/// and the target it gave `T_H · T_rel`, m and rad (None before any target was accepted).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativeReport {
    /// `T_rel`, the platform's commanded pose relative to the tool, m and rad.
    pub relative_pose: [f64; 6],
    /// The last accepted target's tool pose `T_H`, m and rad.
    pub tool_pose: Option<[f64; 6]>,
    /// Its target `T_H · T_rel`, m and rad.
    pub target_pose: Option<[f64; 6]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64; 6], b: &[f64; 6], tolerance: f64) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tolerance)
    }

    #[test]
    fn the_identity_composes_to_the_other_pose() {
        let pose = [0.01, -0.02, 0.3, 0.05, -0.04, 0.2];
        assert!(close(&compose(&pose, &[0.0; 6]), &pose, 1e-12));
        assert!(close(&compose(&[0.0; 6], &pose), &pose, 1e-12));
    }

    #[test]
    fn the_offset_is_taken_in_the_tools_frame() {
        // The tool yawed +90°: its x axis is the base's y, so 10 mm along the tool's x is +y.
        let tool = [0.1, 0.0, 0.2, 0.0, 0.0, PI / 2.0];
        let target = compose(&tool, &[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(close(&target, &[0.1, 0.01, 0.2, 0.0, 0.0, PI / 2.0], 1e-12), "{target:?}");
        // A roll of the tool turns the relative offset along z into −y.
        let rolled = compose(&[0.0, 0.0, 0.0, PI / 2.0, 0.0, 0.0], &[0.0, 0.0, 0.01, 0.0, 0.0, 0.0]);
        assert!(close(&rolled, &[0.0, -0.01, 0.0, PI / 2.0, 0.0, 0.0], 1e-12), "{rolled:?}");
    }

    #[test]
    fn the_rotation_is_rz_ry_rx_of_the_product() {
        let tool = [0.0, 0.0, 0.0, 0.1, 0.2, 0.3];
        let relative = [0.0, 0.0, 0.0, -0.05, 0.04, 0.7];
        let r = |p: &[f64; 6]| {
            Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), p[5])
                * Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), p[4])
                * Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), p[3])
        };
        let composed = compose(&tool, &relative);
        let expected = r(&tool) * r(&relative);
        assert!((r(&composed).matrix() - expected.matrix()).norm() < 1e-12);
    }

    #[test]
    fn the_velocity_is_the_composed_poses_rate() {
        let relative = [0.02, 0.0, -0.01, 0.0, 0.1, 0.0];
        let tool = StreamTarget {
            sequence: 7,
            pose: [0.0, 0.0, 0.25, 0.0, 0.0, 0.3],
            velocity: Some([0.01, 0.0, 0.0, 0.0, 0.0, 0.2]),
            time_ns: 5,
        };
        let target = relative_target(&tool, &relative);
        assert_eq!((target.sequence, target.time_ns), (7, 5));
        let velocity = target.velocity.unwrap_or([f64::NAN; 6]);
        // A yaw rate of the tool swings the 20 mm offset: ẏ ≈ 0.2 · 0.02 · cos(0.3), plus its own ẋ.
        let swing_m_s = 0.2 * 0.02;
        assert!((velocity[0] - (0.01 - swing_m_s * 0.3f64.sin())).abs() < 1e-5, "{velocity:?}");
        assert!((velocity[1] - swing_m_s * 0.3f64.cos()).abs() < 1e-5, "{velocity:?}");
        assert!((velocity[5] - 0.2).abs() < 1e-9, "{velocity:?}");
        assert!(relative_target(&StreamTarget { velocity: None, ..tool }, &relative).velocity.is_none());
    }

    #[test]
    fn angles_wrap_across_pi() {
        assert!((angle_difference(PI - 0.01, -PI + 0.01) + 0.02).abs() < 1e-12);
        assert!((angle_difference(-PI + 0.01, PI - 0.01) - 0.02).abs() < 1e-12);
    }
}
