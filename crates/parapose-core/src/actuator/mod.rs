//! Actuator models (thesis §3.2, docs/design.md §4): the linear and the nonlinear friction BLDC motor
//! models, the built-in PD servo, the angle sensor, one actuator and the set of six of the digital
//! twin, and open-loop responses for identification.
//!
//! - [`MotorModel`]: [`LinearMotorParams`] (eq. 3.3–3.4, table 3.1) or [`NonlinearMotorParams`]
//!   (eq. 3.21–3.22, table 3.3 point B, `sgn` smoothed by [`smooth_sign`]), over one state
//!   [`MotorState`] `(θ rad, ω rad/s, i A)`; RK4 with the voltage held over the step; seeded
//!   parameter spread ([`MotorModel::spread`]).
//! - [`Servo`]: PD on the error with a filtered derivative, ±10 V, discrete, bumpless
//!   ([`ServoParams`], eq. 3.24, table 3.1).
//! - [`AngleSensor`]: quantisation and seeded Gaussian noise ([`SensorParams`]).
//! - [`Actuator`] = servo + motor + sensor; [`ActuatorSet`]: the six of a robot, each with its own
//!   parameters and noise stream.
//! - [`voltage_response`], [`servo_response`]: one actuator over an input sequence;
//!   [`batch_response`]: many candidate actuators over one experiment on all cores (the
//!   population of an identification), error norms or responses, the nonlinear candidates
//!   integrated 32 at a time in lock-step (SIMD across candidates, the Stribeck
//!   `exp` vectorised within [`EXP_MAX_ULP`] ulp, the norms summed in the same pass).
//!
//! Units: rad, rad/s, A, V, s. Every stochastic thing takes a seed ([`stream_rng`]); the hot
//! paths (`step`, the responses) allocate nothing. Configuration errors are [`ActuatorError`],
//! run-time faults (a NaN that would otherwise come out) [`ActuatorFault`].
//!
//! ```
//! use parapose_core::actuator::{ActuatorSet, MotorModel, SensorParams, ServoParams};
//!
//! // Six nonlinear actuators 3 % apart, a 12-bit ADC over one turn with 1 mrad noise, seed 42.
//! let sensor = SensorParams::from_adc(12, std::f64::consts::TAU, 1e-3);
//! let mut set = ActuatorSet::with_spread(MotorModel::nominal_nonlinear(), 0.03, ServoParams::NOMINAL, sensor, 42)?;
//! set.reset(&[0.0; 6])?;
//! let mut measured = [0.0; 6];
//! for _ in 0..2000 {
//!     measured = set.step(1e-3, &[0.3; 6])?; // 1 kHz, 2 s
//! }
//! assert!(measured.iter().all(|angle| (angle - 0.3).abs() < 0.02));
//! assert!(set.voltages().iter().all(|v| v.abs() <= 10.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod batch_response;
mod candidate;
mod error;
mod lane_exp;
mod linear;
mod lockstep;
mod motor;
mod nonlinear;
mod response;
mod rng;
mod sensor;
mod servo;
mod set;
mod single;
mod state;
mod transmission;

pub use error::{ActuatorError, ActuatorFault};
pub use lane_exp::{EXP_MAX_ULP, EXP_MAX_X, EXP_MIN_X, TANH_MAX_ULP};
pub use linear::LinearMotorParams;
pub use motor::{MotorModel, MAX_SPREAD_FRACTION, SPREAD_CLIP_SIGMA};
pub use nonlinear::{smooth_sign, NonlinearMotorParams, DEFAULT_SIGN_EPSILON_RAD_S, RK4_STABILITY_LIMIT};
pub use response::{servo_response, voltage_response, ResponseTiming};
pub use rng::{stream_rng, ActuatorRng};
pub use sensor::{AngleSensor, SensorParams};
pub use servo::{Servo, ServoParams, DEFAULT_DERIVATIVE_FILTER_TAU_S, DEFAULT_VOLTAGE_LIMIT_V};
pub use set::ActuatorSet;
pub use single::Actuator;
pub use state::MotorState;
pub use transmission::{Transmission, TransmissionError};
