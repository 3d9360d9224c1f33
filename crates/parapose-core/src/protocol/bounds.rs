//! Plausibility bounds of a decoded pose ([`PoseBounds`]): a frame or datagram whose pose is
//! outside them is refused rather than handed to the controller.

use super::error::ProtocolError;

/// The box a tracker's pose must lie in to be believed, in the tracker's frame (SI).
///
/// The defaults ([`PoseBounds::DEFAULT`]) only catch absurd values: each position component in
/// `[-5, 5]` m (the measuring volume of a room-scale optical tracker) and each angle within
/// `±(π + 1e-6)` rad (a wrapped angle; the margin admits π written with 7 decimals, 3.1415927).
/// A runtime that knows its robot narrows them to the workspace plus a margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseBounds {
    /// Lower bound of x, y, z, m.
    pub position_min_m: [f64; 3],
    /// Upper bound of x, y, z, m.
    pub position_max_m: [f64; 3],
    /// Bound of |alpha|, |beta|, |gamma|, rad.
    pub max_abs_angle_rad: f64,
}

impl PoseBounds {
    /// Default half-width of the position box, m.
    pub const DEFAULT_POSITION_LIMIT_M: f64 = 5.0;
    /// Default bound of |angle|, rad: π plus the 7-decimal rounding of π.
    pub const DEFAULT_MAX_ABS_ANGLE_RAD: f64 = std::f64::consts::PI + 1e-6;
    /// The defaults (see the type's documentation).
    pub const DEFAULT: PoseBounds = PoseBounds {
        position_min_m: [-Self::DEFAULT_POSITION_LIMIT_M; 3],
        position_max_m: [Self::DEFAULT_POSITION_LIMIT_M; 3],
        max_abs_angle_rad: Self::DEFAULT_MAX_ABS_ANGLE_RAD,
    };

    /// `Ok(self)` when every bound is finite, each `min < max`, and the angle bound is `> 0`.
    pub fn validate(self) -> Result<Self, ProtocolError> {
        for axis in 0..3 {
            let (min, max) = (self.position_min_m[axis], self.position_max_m[axis]);
            if !min.is_finite() {
                return Err(invalid("position_min_m", min, "give finite bounds, m"));
            }
            if !max.is_finite() {
                return Err(invalid("position_max_m", max, "give finite bounds, m"));
            }
            if min >= max {
                return Err(invalid("position_max_m", max, "each upper bound must exceed its lower bound"));
            }
        }
        let angle = self.max_abs_angle_rad;
        if !(angle.is_finite() && angle > 0.0) {
            return Err(invalid("max_abs_angle_rad", angle, "give a finite bound > 0, rad"));
        }
        Ok(self)
    }

    /// `Ok(())` when `pose` (m, rad) is finite and inside the bounds; otherwise the first
    /// offending component.
    pub fn check(&self, pose: &[f64; 6]) -> Result<(), ProtocolError> {
        for (index, &value) in pose.iter().enumerate() {
            let index_u8 = index as u8;
            if !value.is_finite() {
                return Err(ProtocolError::NonFinite { index: index_u8 });
            }
            let (min, max, unit) = match index {
                0..=2 => (self.position_min_m[index], self.position_max_m[index], "m"),
                _ => (-self.max_abs_angle_rad, self.max_abs_angle_rad, "rad"),
            };
            if !(min..=max).contains(&value) {
                return Err(ProtocolError::ImplausibleField { index: index_u8, value, min, max, unit });
            }
        }
        Ok(())
    }
}

impl Default for PoseBounds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn invalid(name: &'static str, value: f64, expected: &'static str) -> ProtocolError {
    ProtocolError::InvalidBounds { name, value, expected }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::approx_constant)] // π as a tracker writes it, 7 decimals, on purpose
    fn default_bounds_are_valid_and_admit_pi_to_seven_decimals() {
        let bounds = PoseBounds::DEFAULT.validate().unwrap();
        assert!(bounds.check(&[0.1, -0.2, 4.9, 3.1415927, -3.1415927, 0.0]).is_ok());
    }

    #[test]
    fn the_first_offending_component_is_reported() {
        let bounds = PoseBounds::DEFAULT;
        let error = bounds.check(&[0.0, 0.0, 6.0, 4.0, 0.0, 0.0]).unwrap_err();
        assert_eq!(error.code(), "implausible_field");
        assert_eq!(error.index(), Some(2));
        let error = bounds.check(&[0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0]).unwrap_err();
        assert_eq!(error, ProtocolError::NonFinite { index: 4 });
    }

    #[test]
    fn unusable_bounds_are_refused() {
        let mut bounds = PoseBounds::DEFAULT;
        bounds.position_min_m[1] = 1.0;
        bounds.position_max_m[1] = 1.0;
        assert_eq!(bounds.validate().unwrap_err().code(), "invalid_bounds");
        let bounds = PoseBounds { max_abs_angle_rad: f64::NAN, ..PoseBounds::DEFAULT };
        assert!(bounds.validate().is_err());
    }
}
