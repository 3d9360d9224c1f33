//! Closed-form inverse kinematics: sphere ∩ circle per leg (docs/design.md §3).
//!
//! With `d = A_i − B_i − L_z u_i`: `P cos φ + Q sin φ = K`, `P = 2 L_BT d·e1`, `Q = 2 L_BT d·e2`,
//! `K = |d|² + L_BT² − L_AT²`, `φ = atan2(Q, P) ± acos(K / ρ)` with `ρ = hypot(P, Q)`; the actuator
//! angle is `θ = wrap(φ − θ0)` in `(−π, π]`. No division by a coordinate difference.

use nalgebra::Vector3;

use crate::model::{Leg, RobotModel, LEG_COUNT};
use crate::pose::Pose;

/// Status of one leg for one pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum LegStatus {
    /// Reachable and within the joint limits.
    Ok = 0,
    /// Reachable, but the angle lies outside the joint limits.
    OutsideLimits = 1,
    /// The crank circle and the coupler sphere do not meet.
    Unreachable = 2,
    /// The pose has a NaN or infinite component.
    NonFinite = 3,
    /// The platform joint lies on the other side of the crank plane than at home: the angle
    /// would close the loop in the mirrored assembly mode, which the robot cannot reach.
    OtherAssembly = 4,
}

impl LegStatus {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Inverse kinematics of one leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegSolution {
    /// Actuator angle, rad in `(−π, π]`; NaN when `status` is `Unreachable`, `NonFinite` or
    /// `OtherAssembly`.
    pub angle_rad: f64,
    /// `1 − |K|/ρ` in `[0, 1]`: 0 at the serial singularity (crank and coupler aligned); negative
    /// when unreachable (by how much the sphere misses the circle, relative to `ρ`).
    pub margin: f64,
    /// Reachability and limit status.
    pub status: LegStatus,
}

/// Inverse kinematics of the six legs for one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// Actuator angles, rad (NaN for legs that are not reachable).
    pub angles_rad: [f64; LEG_COUNT],
    /// Per-leg margin to the serial singularity, see [`LegSolution::margin`].
    pub margins: [f64; LEG_COUNT],
    /// Per-leg status.
    pub status: [LegStatus; LEG_COUNT],
}

impl Default for IkSolution {
    /// The solution of a non-finite pose: NaN angles and margins, every leg `NonFinite`.
    fn default() -> Self {
        Self {
            angles_rad: [f64::NAN; LEG_COUNT],
            margins: [f64::NAN; LEG_COUNT],
            status: [LegStatus::NonFinite; LEG_COUNT],
        }
    }
}

impl IkSolution {
    /// True when every leg is reachable and within its limits.
    pub fn is_ok(&self) -> bool {
        self.status.iter().all(|s| *s == LegStatus::Ok)
    }

    /// True when every leg is reachable (limits ignored).
    pub fn is_reachable(&self) -> bool {
        self.status.iter().all(|s| matches!(s, LegStatus::Ok | LegStatus::OutsideLimits))
    }

    /// The smallest margin over the legs.
    pub fn min_margin(&self) -> f64 {
        self.margins.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Wrap an angle to `(−π, π]`, rad.
pub fn wrap_angle(angle_rad: f64) -> f64 {
    // Well inside (−π, π] the formula below gives the angle itself, bit for bit
    // (`floor((a + π)/2π) = 0` and `a − 2π·0 = a`): skip the `floor` (a call on x86-64 without
    // SSE4.1) for the angles that almost always come here.
    if angle_rad.abs() < 3.0 {
        return angle_rad;
    }
    wrap_by_formula(angle_rad)
}

/// `a − 2π floor((a + π)/2π)`, rad: [`wrap_angle`] without its shortcut for `|a| < 3`.
#[inline]
fn wrap_by_formula(angle_rad: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let wrapped = angle_rad - two_pi * ((angle_rad + std::f64::consts::PI) / two_pi).floor();
    // `floor` maps exactly π to −π; keep the half-open interval (−π, π].
    if wrapped <= -std::f64::consts::PI {
        wrapped + two_pi
    } else {
        wrapped
    }
}

/// Inverse kinematics of one leg for its platform joint at `platform_point_m` (base frame, m).
///
/// `φ = atan2(Q, P) ± acos(K/ρ)` is evaluated as one `atan2` of `cos φ = (P K ∓ Q s)/ρ²`,
/// `sin φ = (Q K ± P s)/ρ²` with `s = √(ρ² − K²)`, rotated by `−θ0` with its precomputed sine
/// and cosine, so the angle lands in `(−π, π]` without wrapping.
pub fn solve_leg(leg: &Leg, platform_point_m: &Vector3<f64>) -> LegSolution {
    let d = platform_point_m - leg.crank_centre_m;
    let p = 2.0 * leg.l_bt_m * d.dot(&leg.e1);
    let q = 2.0 * leg.l_bt_m * d.dot(&leg.e2);
    let k = d.norm_squared() + leg.l_bt_m * leg.l_bt_m - leg.l_at_m * leg.l_at_m;
    let rho = (p * p + q * q).sqrt();
    if !(rho.is_finite() && k.is_finite()) {
        return LegSolution { angle_rad: f64::NAN, margin: f64::NAN, status: LegStatus::NonFinite };
    }
    if rho == 0.0 || k.abs() > rho {
        let margin = if rho == 0.0 { f64::NEG_INFINITY } else { 1.0 - k.abs() / rho };
        return LegSolution { angle_rad: f64::NAN, margin, status: LegStatus::Unreachable };
    }
    let margin = 1.0 - k.abs() / rho;
    // The mirror image of A through the crank plane has the same angle: refuse the other side.
    if d.dot(&leg.crank_axis) * leg.assembly_side < 0.0 {
        return LegSolution { angle_rad: f64::NAN, margin, status: LegStatus::OtherAssembly };
    }
    let s = leg.ik_branch.sign() * ((rho - k.abs()) * (rho + k.abs())).sqrt();
    let cos_phi = p * k - q * s;
    let sin_phi = q * k + p * s;
    // atan2 is most of the IK's cost; `libm` (Rust's port of musl/fdlibm) agrees with the
    // platform's to 1 ulp and measured faster than glibc's here (`make bench`, ik/single_pose).
    let angle_rad = libm::atan2(
        sin_phi * leg.cos_theta0 - cos_phi * leg.sin_theta0,
        cos_phi * leg.cos_theta0 + sin_phi * leg.sin_theta0,
    );
    let status = if leg.within_limits(angle_rad) { LegStatus::Ok } else { LegStatus::OutsideLimits };
    LegSolution { angle_rad, margin, status }
}

/// Inverse kinematics of the robot at `pose`. Allocates nothing.
pub fn inverse_kinematics(model: &RobotModel, pose: &Pose) -> IkSolution {
    let mut solution = IkSolution::default();
    if !pose.is_finite() {
        return solution;
    }
    let rotation = pose.rotation();
    for (index, leg) in model.legs().iter().enumerate() {
        let platform_point = pose.position_m + rotation * leg.platform_joint_m;
        let leg_solution = solve_leg(leg, &platform_point);
        solution.angles_rad[index] = leg_solution.angle_rad;
        solution.margins[index] = leg_solution.margin;
        solution.status[index] = leg_solution.status;
    }
    solution
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::thesis_spec;

    #[test]
    fn home_is_zero() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let solution = inverse_kinematics(&model, &model.home());
        assert!(solution.is_ok());
        for angle in solution.angles_rad {
            assert!(angle.abs() < 2.5e-11, "{angle}");
        }
    }

    #[test]
    fn solution_closes_every_leg() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let pose = Pose::from_array([0.01, -0.008, 0.125, 0.02, -0.015, 0.04]);
        let solution = inverse_kinematics(&model, &pose);
        assert!(solution.is_ok());
        let rotation = pose.rotation();
        for (leg, angle) in model.legs().iter().zip(solution.angles_rad) {
            let a = pose.position_m + rotation * leg.platform_joint_m;
            let length = (a - leg.crank_tip(angle)).norm();
            assert!((length - leg.l_at_m).abs() < 1e-14, "{length}");
        }
    }

    #[test]
    fn far_pose_is_unreachable_and_nan_is_non_finite() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let far = inverse_kinematics(&model, &Pose::from_array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0]));
        assert!(far.status.iter().all(|s| *s == LegStatus::Unreachable));
        assert!(far.min_margin() < 0.0);
        let nan = inverse_kinematics(&model, &Pose::from_array([f64::NAN, 0.0, 0.1, 0.0, 0.0, 0.0]));
        assert!(nan.status.iter().all(|s| *s == LegStatus::NonFinite));
    }

    #[test]
    fn mirrored_pose_below_the_crank_planes_is_refused() {
        // Reflecting the platform through the crank planes (z -> 2 L_z - z) gives the same
        // angles; the robot cannot be there.
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let l_z = model.legs()[0].l_z_m;
        let mirrored = Pose::from_array([0.0, 0.0, 2.0 * l_z - 0.1185, 0.0, 0.0, 0.0]);
        let solution = inverse_kinematics(&model, &mirrored);
        assert!(solution.status.iter().all(|s| *s == LegStatus::OtherAssembly), "{solution:?}");
        assert!(!solution.is_reachable());
    }

    #[test]
    fn single_atan2_form_equals_the_acos_form() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let pose = Pose::from_array([0.013, 0.004, 0.112, -0.03, 0.02, 0.05]);
        let rotation = pose.rotation();
        for leg in model.legs() {
            let a = pose.position_m + rotation * leg.platform_joint_m;
            let d = a - leg.crank_centre_m;
            let (p, q) = (2.0 * leg.l_bt_m * d.dot(&leg.e1), 2.0 * leg.l_bt_m * d.dot(&leg.e2));
            let k = d.norm_squared() + leg.l_bt_m.powi(2) - leg.l_at_m.powi(2);
            let phi = q.atan2(p) + leg.ik_branch.sign() * (k / p.hypot(q)).acos();
            let expected = wrap_angle(phi - leg.theta0_rad);
            let solved = solve_leg(leg, &a).angle_rad;
            assert!((solved - expected).abs() < 1e-14, "{solved} vs {expected}");
        }
    }

    #[test]
    fn wrap_angle_shortcut_is_the_formula_bit_for_bit() {
        let mut values = vec![0.0, -0.0, 3.0, -3.0, f64::MIN_POSITIVE, -f64::MIN_POSITIVE, 1e-300];
        values.extend((-300_000..=300_000).map(|k| k as f64 * 1e-5));
        values.extend((-1000..=1000).map(|k| 3.0 + k as f64 * 1e-12));
        values.extend((-1000..=1000).map(|k| -3.0 + k as f64 * 1e-12));
        for a in values {
            assert_eq!(wrap_angle(a).to_bits(), wrap_by_formula(a).to_bits(), "{a:e}");
        }
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn wrap_angle_keeps_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(0.25) - 0.25).abs() < 1e-16);
    }
}
