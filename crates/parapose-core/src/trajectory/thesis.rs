//! The thesis's analytic trajectories (docs/design.md §6), positions in m and angles in rad.
//!
//! - `thesis-fk` (eq. 2.20–2.25): x = 17 sin 2t mm, y = 17 cos 2t mm, z = 118.5 + 0.8 t mm,
//!   α = β = 0.02 sin 2t, γ = 0.05 sin 2t.
//! - `thesis-linear` (eq. 4.2–4.7): as `thesis-fk` with 7 mm amplitude.
//! - `thesis-nonlinear` (eq. 4.10–4.15): as `thesis-fk` with z = 118.5 + 0.0008 t mm.
//! - `thesis-experiment` (eq. 5.1–5.6): x = 10 sin t, y = 10 cos t, z = 118.5 + 10 sin t mm,
//!   α = β = γ = 0.0175 sin t.

use crate::pose::Pose;

/// Home height of the thesis robot, m.
const HOME_Z_M: f64 = 0.1185;

/// One of the thesis's analytic trajectories.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray, strum::EnumString)]
pub enum ThesisTrajectory {
    /// Chapter 2 kinematics validation, eq. 2.20–2.25.
    #[strum(serialize = "thesis-fk")]
    Fk,
    /// Chapter 4 linear-model simulation, eq. 4.2–4.7.
    #[strum(serialize = "thesis-linear")]
    Linear,
    /// Chapter 4 nonlinear-model simulation, eq. 4.10–4.15.
    #[strum(serialize = "thesis-nonlinear")]
    Nonlinear,
    /// Chapter 5 experiment, eq. 5.1–5.6.
    #[strum(serialize = "thesis-experiment")]
    Experiment,
}

impl ThesisTrajectory {
    /// The preset's name (`thesis-fk`, `thesis-linear`, `thesis-nonlinear`, `thesis-experiment`).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The duration the thesis ran it for in simulation (10 s) or that Parapose's experiment uses
    /// (20 s), s.
    pub fn default_duration_s(self) -> f64 {
        match self {
            Self::Experiment => 20.0,
            Self::Fk | Self::Linear | Self::Nonlinear => 10.0,
        }
    }

    /// The pose at time `t_s` (s).
    pub fn pose_at(self, t_s: f64) -> Pose {
        let mm = 1e-3;
        match self {
            Self::Fk | Self::Linear | Self::Nonlinear => {
                let amplitude_m = if self == Self::Linear { 7.0 * mm } else { 17.0 * mm };
                let climb_m_s = if self == Self::Nonlinear { 0.0008 * mm } else { 0.8 * mm };
                let (s, c) = (2.0 * t_s).sin_cos();
                Pose::from_array([
                    amplitude_m * s,
                    amplitude_m * c,
                    HOME_Z_M + climb_m_s * t_s,
                    0.02 * s,
                    0.02 * s,
                    0.05 * s,
                ])
            }
            Self::Experiment => {
                let (s, c) = t_s.sin_cos();
                let tilt_rad = 0.0175 * s;
                Pose::from_array([
                    10.0 * mm * s,
                    10.0 * mm * c,
                    HOME_Z_M + 10.0 * mm * s,
                    tilt_rad,
                    tilt_rad,
                    tilt_rad,
                ])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strum::VariantArray;

    #[test]
    fn names_round_trip_and_start_points_match_the_equations() {
        for &t in ThesisTrajectory::VARIANTS {
            assert_eq!(t.name().parse::<ThesisTrajectory>(), Ok(t));
        }
        assert!("thesis".parse::<ThesisTrajectory>().is_err());
        let start = ThesisTrajectory::Fk.pose_at(0.0).to_array();
        assert_eq!(start, [0.0, 0.017, 0.1185, 0.0, 0.0, 0.0]);
        let z = ThesisTrajectory::Nonlinear.pose_at(10.0).position_m.z;
        assert!((z - (0.1185 + 0.0000008 * 10.0)).abs() < 1e-15);
    }
}
