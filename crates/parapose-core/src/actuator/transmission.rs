//! The transmission between a motor shaft and its joint (docs/design.md §3b "Actuator").
//!
//! The motor models of this module act on the motor shaft (rad); a robot's joint is a crank angle
//! (rad) or a strut reading (m). A [`Transmission`] maps one onto the other, linearly:
//! `joint = joint_at_motor_zero + gain · motor_rad`, with `gain` in joint units per motor radian:
//!
//! - [`Transmission::Direct`]: the thesis's direct cranks, gain 1 rad/rad;
//! - [`Transmission::Gearbox`] with `ratio` motor turns per joint turn: gain `1 / ratio` rad/rad;
//! - [`Transmission::Screw`] with `lead_m_per_rev` of travel per motor turn: gain `lead / 2π` m/rad
//!   (the `linuxcnc-hexapod` default is 40 mm/rev, so the 29 mm/s peak strut speed of its circle
//!   needs 4.6 rad/s of the thesis motor).
//!
//! Rates map with the same gain; no allocation, no panic (the constructors refuse what would divide
//! by zero or overflow).

use crate::legs::JointUnit;

/// Why a transmission was refused; names the robot- or actuator-file key to change.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TransmissionError {
    /// A gearbox ratio that is zero, NaN or infinite.
    #[error("ratio: {ratio} is not a gearbox ratio; give the motor turns per joint turn, a finite number other than 0 (1 for a direct drive)")]
    InvalidRatio {
        /// The value found.
        ratio: f64,
    },
    /// A screw lead that is zero, NaN or infinite.
    #[error("lead_mm_per_rev: {} mm/rev is not a screw lead; give the travel per motor turn, a finite number other than 0 (negative for a reversed screw)", .lead_m_per_rev * 1e3)]
    InvalidLead {
        /// The value found, m per revolution.
        lead_m_per_rev: f64,
    },
}

impl TransmissionError {
    /// Stable code: `invalid_ratio` or `invalid_lead`.
    pub fn code(&self) -> &'static str {
        match self {
            TransmissionError::InvalidRatio { .. } => "invalid_ratio",
            TransmissionError::InvalidLead { .. } => "invalid_lead",
        }
    }
}

/// The linear map motor shaft → joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Transmission {
    /// Motor angle = joint angle (rad).
    Direct,
    /// `ratio` motor turns per joint turn (rad/rad; negative reverses the direction).
    Gearbox {
        /// Motor turns per joint turn.
        ratio: f64,
    },
    /// A lead screw: `lead_m_per_rev` of joint travel per motor turn (m).
    Screw {
        /// Travel per motor revolution, m (negative reverses the direction).
        lead_m_per_rev: f64,
    },
}

impl Transmission {
    /// A gearbox of `ratio` motor turns per joint turn; refuses 0, NaN and infinities.
    pub fn gearbox(ratio: f64) -> Result<Self, TransmissionError> {
        if ratio.is_finite() && ratio != 0.0 {
            Ok(Transmission::Gearbox { ratio })
        } else {
            Err(TransmissionError::InvalidRatio { ratio })
        }
    }

    /// A lead screw of `lead_m_per_rev` (m per motor revolution); refuses 0, NaN and infinities.
    pub fn screw(lead_m_per_rev: f64) -> Result<Self, TransmissionError> {
        if lead_m_per_rev.is_finite() && lead_m_per_rev != 0.0 {
            Ok(Transmission::Screw { lead_m_per_rev })
        } else {
            Err(TransmissionError::InvalidLead { lead_m_per_rev })
        }
    }

    /// The unit of the joint this transmission drives.
    pub fn joint_unit(&self) -> JointUnit {
        match self {
            Transmission::Direct | Transmission::Gearbox { .. } => JointUnit::Rad,
            Transmission::Screw { .. } => JointUnit::M,
        }
    }

    /// `d joint / d motor`: rad/rad for a crank, m/rad for a screw.
    #[inline]
    pub fn gain(&self) -> f64 {
        match *self {
            Transmission::Direct => 1.0,
            Transmission::Gearbox { ratio } => 1.0 / ratio,
            Transmission::Screw { lead_m_per_rev } => lead_m_per_rev / std::f64::consts::TAU,
        }
    }

    /// The joint value (rad or m) at motor angle `motor_rad`, the joint being `joint_at_motor_zero`
    /// at motor angle 0.
    #[inline]
    pub fn joint_from_motor(&self, motor_rad: f64, joint_at_motor_zero: f64) -> f64 {
        joint_at_motor_zero + self.gain() * motor_rad
    }

    /// The motor angle (rad) that puts the joint at `joint`, the joint being `joint_at_motor_zero`
    /// at motor angle 0.
    #[inline]
    pub fn motor_from_joint(&self, joint: f64, joint_at_motor_zero: f64) -> f64 {
        (joint - joint_at_motor_zero) / self.gain()
    }

    /// The joint rate (rad/s or m/s) at motor speed `motor_rad_s`.
    #[inline]
    pub fn joint_rate_from_motor(&self, motor_rad_s: f64) -> f64 {
        self.gain() * motor_rad_s
    }

    /// The motor speed (rad/s) for the joint rate `joint_rate` (rad/s or m/s).
    #[inline]
    pub fn motor_rate_from_joint(&self, joint_rate: f64) -> f64 {
        joint_rate / self.gain()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hexapod_screw_needs_4_6_rad_s_for_the_circle() {
        // docs/design.md §3b: lead 40 mm/rev; the circle's peak strut speed is 29 mm/s.
        let screw = Transmission::screw(0.040).unwrap();
        assert_eq!(screw.joint_unit(), JointUnit::M);
        let motor_rad_s = screw.motor_rate_from_joint(0.029);
        assert!((motor_rad_s - 4.555).abs() < 1e-3, "{motor_rad_s}");
        assert!(motor_rad_s < 7.8, "within the thesis motor's no-load speed at 10 V");
    }

    #[test]
    fn joint_and_motor_round_trip() {
        let home_m = 0.755_566;
        for transmission in
            [Transmission::Direct, Transmission::gearbox(-12.5).unwrap(), Transmission::screw(0.005).unwrap()]
        {
            for motor_rad in [-40.0, -0.3, 0.0, 1.7, 250.0] {
                let joint = transmission.joint_from_motor(motor_rad, home_m);
                let back = transmission.motor_from_joint(joint, home_m);
                assert!((back - motor_rad).abs() <= 1e-12 * motor_rad.abs().max(1.0), "{transmission:?}");
                let rate = transmission.joint_rate_from_motor(motor_rad);
                assert!(
                    (transmission.motor_rate_from_joint(rate) - motor_rad).abs()
                        <= 1e-12 * motor_rad.abs().max(1.0)
                );
            }
        }
        assert_eq!(Transmission::Direct.joint_from_motor(0.25, 0.0), 0.25);
        assert_eq!(Transmission::gearbox(4.0).unwrap().joint_from_motor(1.0, 0.0), 0.25);
        assert_eq!(Transmission::gearbox(4.0).unwrap().joint_unit().name(), "rad");
    }

    #[test]
    fn degenerate_transmissions_are_refused_naming_the_key() {
        for ratio in [0.0, f64::NAN, f64::INFINITY] {
            let error = Transmission::gearbox(ratio).unwrap_err();
            assert_eq!(error.code(), "invalid_ratio");
            assert!(error.to_string().starts_with("ratio: "), "{error}");
        }
        for lead in [0.0, -0.0, f64::NAN, f64::NEG_INFINITY] {
            let error = Transmission::screw(lead).unwrap_err();
            assert_eq!(error.code(), "invalid_lead");
            assert!(error.to_string().starts_with("lead_mm_per_rev: "), "{error}");
        }
    }
}
