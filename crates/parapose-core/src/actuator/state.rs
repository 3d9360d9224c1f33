//! The state of one motor ([`MotorState`]): the three numbers both motor models integrate, and
//! the same layout for their rates. Below `linear`, `nonlinear` and `motor`, which all use it.

/// State of one motor, the same three numbers for both models. A derivative
/// ([`MotorModel::derivative`]) uses the same layout with rates: `(rad/s, rad/s², A/s)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorState {
    /// Shaft angle `θ`, rad.
    pub angle_rad: f64,
    /// Shaft angular velocity `ω = θ'`, rad/s.
    pub velocity_rad_s: f64,
    /// Armature current `i`, A.
    pub current_a: f64,
}

impl MotorState {
    /// At rest at `angle_rad` (rad): zero velocity and current.
    pub fn at_rest(angle_rad: f64) -> Self {
        Self { angle_rad, velocity_rad_s: 0.0, current_a: 0.0 }
    }

    /// `[θ rad, ω rad/s, i A]`.
    pub fn to_array(&self) -> [f64; 3] {
        [self.angle_rad, self.velocity_rad_s, self.current_a]
    }

    /// From `[θ rad, ω rad/s, i A]`.
    pub fn from_array(values: [f64; 3]) -> Self {
        Self { angle_rad: values[0], velocity_rad_s: values[1], current_a: values[2] }
    }

    /// True when all three components are finite.
    pub fn is_finite(&self) -> bool {
        self.angle_rad.is_finite() && self.velocity_rad_s.is_finite() && self.current_a.is_finite()
    }

    /// `self + h · rate`, component-wise.
    #[inline]
    pub(super) fn add_scaled(&self, h: f64, rate: &MotorState) -> MotorState {
        MotorState {
            angle_rad: self.angle_rad + h * rate.angle_rad,
            velocity_rad_s: self.velocity_rad_s + h * rate.velocity_rad_s,
            current_a: self.current_a + h * rate.current_a,
        }
    }
}
