//! Additive white measurement noise on the pose estimate (thesis §4.1).

use rand_distr::{Distribution, StandardNormal};

use crate::actuator::ActuatorRng;
use crate::sim_error::{check, SimError};

/// Gaussian noise added to the pose estimate at every simulation step, independently per axis.
/// Zero standard deviations mean no noise (and no random draw).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeasurementNoise {
    /// Standard deviation on x, y, z, m (`>= 0`).
    pub position_sigma_m: f64,
    /// Standard deviation on alpha, beta, gamma, rad (`>= 0`).
    pub angle_sigma_rad: f64,
}

impl MeasurementNoise {
    /// No noise.
    pub const NONE: MeasurementNoise = MeasurementNoise { position_sigma_m: 0.0, angle_sigma_rad: 0.0 };

    /// Noise of the given variances, m² and rad² (`σ = √variance`; unvalidated).
    pub fn from_variance(position_variance_m2: f64, angle_variance_rad2: f64) -> Self {
        Self { position_sigma_m: position_variance_m2.sqrt(), angle_sigma_rad: angle_variance_rad2.sqrt() }
    }

    /// Chapter 4's noise: variance 0.5 mm² (= 0.5e-6 m²) on x, y, z and 0.5 mrad² (= 0.5e-6 rad²)
    /// on the angles, i.e. σ = 0.7071 mm and 0.7071 mrad.
    pub fn thesis() -> Self {
        Self::from_variance(0.5e-6, 0.5e-6)
    }

    /// `Ok(self)` when both are finite and `>= 0`.
    pub fn validate(self) -> Result<Self, SimError> {
        check("measurement_noise.position_sigma_m", self.position_sigma_m, "finite and >= 0", |v| v >= 0.0)?;
        check("measurement_noise.angle_sigma_rad", self.angle_sigma_rad, "finite and >= 0", |v| v >= 0.0)?;
        Ok(self)
    }

    /// True when it adds nothing.
    pub fn is_none(&self) -> bool {
        self.position_sigma_m == 0.0 && self.angle_sigma_rad == 0.0
    }

    /// Add one draw to `pose` (m, rad), axes in order x … gamma.
    #[inline]
    pub fn apply(&self, pose: &mut [f64; 6], rng: &mut ActuatorRng) {
        for (i, v) in pose.iter_mut().enumerate() {
            let sigma = if i < 3 { self.position_sigma_m } else { self.angle_sigma_rad };
            if sigma > 0.0 {
                let z: f64 = StandardNormal.sample(rng);
                *v += sigma * z;
            }
        }
    }
}
