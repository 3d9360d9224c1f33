//! Settings of a simulation run that are not the robots, the trajectory, the controller or the
//! actuators: time step, pose feedback, noise, disturbances, seeds, stop limits, metrics.

use super::disturbance::PoseStep;
use super::noise::MeasurementNoise;
use super::tracker::TrackerParams;
use crate::estimator::EstimatorSpec;
use crate::kinematics::FkOptions;
use crate::legs::JointUnit;
use crate::metrics::MetricsOptions;
use crate::ranges::{FK_ITERATIONS, LOOP_PERIOD_S};
use crate::sim_error::{check, check_range, SimError};

/// Default simulation step, s (1 kHz).
pub const DEFAULT_DT_S: f64 = 1e-3;

/// Where the controller's pose estimate comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PoseFeedback {
    /// The true pose of the plant at the same sample (no delay, no noise but the measurement
    /// noise).
    Ideal,
    /// The tracker model (rate, latency, noise, dropouts, wire quantisation).
    Tracker(TrackerParams),
}

/// When a run is declared diverged (docs/design.md §9's limits, applied in simulation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopLimits {
    /// A true joint angle beyond the plant's joint limits by more than this stops the run, rad
    /// (`>= 0`).
    pub joint_limit_margin_rad: f64,
    /// A joint setpoint `θ_ff + C` with a magnitude above this stops the run, rad (`> 0`). The
    /// default, π, flags commands beyond half a turn, which no actuator angle can mean (a
    /// runaway correction, e.g. `Kp = 1e4` asks for ~100 rad while the saturated servos keep the
    /// true angles bounded); it lets through the thesis's GA-tuned PID, whose derivative kick
    /// at the start commands up to 2.9 rad for a few tens of ms (thesis §4.2.2: "some overshoots
    /// at the beginning"). Set it to the joint limits for the runtime's stricter view.
    pub max_joint_setpoint_rad: f64,
    /// A strut robot's `joint_limit_margin_rad`: a true strut length beyond the stroke by more
    /// than this stops the run, m (`>= 0`).
    pub joint_limit_margin_m: f64,
    /// A strut robot's `max_joint_setpoint_rad`: a strut setpoint longer than this stops the
    /// run, m (`> 0`). The default, 10 m, flags a runaway correction on any laboratory hexapod;
    /// the stroke itself is the plant's limit (`joint_limit_margin_m`).
    pub max_joint_setpoint_m: f64,
    /// A true position error `|setpoint − pose|` on x, y or z above this stops the run, m (`> 0`).
    pub max_position_error_m: f64,
    /// A true angle error on alpha, beta or gamma above this stops the run, rad (`> 0`).
    pub max_angle_error_rad: f64,
}

impl Default for StopLimits {
    /// 0.1 rad beyond the limits, π; 5 mm beyond the stroke, 10 m; 50 mm, 0.5 rad.
    fn default() -> Self {
        Self {
            joint_limit_margin_rad: 0.1,
            max_joint_setpoint_rad: std::f64::consts::PI,
            joint_limit_margin_m: 0.005,
            max_joint_setpoint_m: 10.0,
            max_position_error_m: 0.05,
            max_angle_error_rad: 0.5,
        }
    }
}

impl StopLimits {
    /// `Ok(self)` when every limit is in range.
    pub fn validate(self) -> Result<Self, SimError> {
        check("stop.joint_limit_margin_rad", self.joint_limit_margin_rad, "finite and >= 0", |v| v >= 0.0)?;
        check("stop.max_joint_setpoint_rad", self.max_joint_setpoint_rad, "finite and > 0", |v| v > 0.0)?;
        check("stop.joint_limit_margin_m", self.joint_limit_margin_m, "finite and >= 0", |v| v >= 0.0)?;
        check("stop.max_joint_setpoint_m", self.max_joint_setpoint_m, "finite and > 0", |v| v > 0.0)?;
        check("stop.max_position_error_m", self.max_position_error_m, "finite and > 0", |v| v > 0.0)?;
        check("stop.max_angle_error_rad", self.max_angle_error_rad, "finite and > 0", |v| v > 0.0)?;
        Ok(self)
    }

    /// The margin beyond the plant's joint limits for joints in `unit` (rad or m).
    #[inline]
    pub fn joint_limit_margin(&self, unit: JointUnit) -> f64 {
        match unit {
            JointUnit::Rad => self.joint_limit_margin_rad,
            JointUnit::M => self.joint_limit_margin_m,
        }
    }

    /// The bound on a joint setpoint's magnitude for joints in `unit` (rad or m).
    #[inline]
    pub fn max_joint_setpoint(&self, unit: JointUnit) -> f64 {
        match unit {
            JointUnit::Rad => self.max_joint_setpoint_rad,
            JointUnit::M => self.max_joint_setpoint_m,
        }
    }
}

/// The settings of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Fixed step, s ([`LOOP_PERIOD_S`]: 0.05 ms to 1 s); the trajectory has one setpoint per
    /// step.
    pub dt_s: f64,
    /// The pose estimate the controller sees.
    pub feedback: PoseFeedback,
    /// `None`: the controller closes its loop on `IK_model(estimate)` (the thesis's cascade).
    /// `Some`: on the measured actuator angles, towards `IK_model(setpoint − b̂)`, where the
    /// [`PoseEstimator`](crate::estimator::PoseEstimator) finds the offset `b̂` between the pose
    /// feedback and the FK of the angles.
    pub estimator: Option<EstimatorSpec>,
    /// White noise added to the estimate at every step.
    pub measurement_noise: MeasurementNoise,
    /// Step pose disturbances on the plant.
    pub disturbances: Vec<PoseStep>,
    /// Seed of the tracker (streams 0, 1) and of the measurement noise (stream 2). The actuators
    /// have their own seed ([`PlantActuators::seed`](super::PlantActuators::seed)).
    pub seed: u64,
    /// Divergence limits.
    pub stop: StopLimits,
    /// Steady-state window and lag search.
    pub metrics: MetricsOptions,
    /// The plant's FK solver (warm-started from the previous pose every step).
    pub fk: FkOptions,
    /// Actuator angles at `t = 0`, rad; `None`: `IK_model(setpoint_0)`, the angles the
    /// controller's model believes put the robot at the first setpoint.
    pub initial_joint_angles_rad: Option<[f64; 6]>,
}

impl Default for SimConfig {
    /// 1 kHz, ideal feedback, no noise, no disturbance, seed 0, default limits, metrics and FK.
    fn default() -> Self {
        Self {
            dt_s: DEFAULT_DT_S,
            feedback: PoseFeedback::Ideal,
            estimator: None,
            measurement_noise: MeasurementNoise::NONE,
            disturbances: Vec::new(),
            seed: 0,
            stop: StopLimits::default(),
            metrics: MetricsOptions::default(),
            fk: FkOptions::default(),
            initial_joint_angles_rad: None,
        }
    }
}

impl SimConfig {
    /// `Ok(())` when every setting is in range.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("dt_s", self.dt_s, &LOOP_PERIOD_S)?;
        if let PoseFeedback::Tracker(params) = self.feedback {
            params.validate()?;
        }
        if let Some(spec) = self.estimator {
            spec.validate()?;
        }
        self.measurement_noise.validate()?;
        for step in &self.disturbances {
            check("disturbances.time_s", step.time_s, "finite", |_| true)?;
            for value in step.offset {
                check("disturbances.offset", value, "finite", |_| true)?;
            }
        }
        self.stop.validate()?;
        self.metrics.validate().map_err(|name| SimError::InvalidParameter {
            name: if name == "max_lag_s" { "metrics.max_lag_s" } else { "metrics.steady_state_fraction" },
            value: if name == "max_lag_s" {
                self.metrics.max_lag_s
            } else {
                self.metrics.steady_state_fraction
            },
            expected: if name == "max_lag_s" { "finite and > 0" } else { "in (0, 1]" },
        })?;
        let fk = &self.fk;
        check("fk.tolerance_m", fk.tolerance_m, "finite and > 0", |v| v > 0.0)?;
        check("fk.verify_tolerance_rad", fk.verify_tolerance_rad, "finite and > 0", |v| v > 0.0)?;
        check("fk.verify_tolerance_m", fk.verify_tolerance_m, "finite and > 0", |v| v > 0.0)?;
        check_range("fk.max_iterations", f64::from(fk.max_iterations), &FK_ITERATIONS)?;
        if let Some(angles) = self.initial_joint_angles_rad {
            for value in angles {
                check("initial_joint_angles_rad", value, "finite", |_| true)?;
            }
        }
        Ok(())
    }
}
