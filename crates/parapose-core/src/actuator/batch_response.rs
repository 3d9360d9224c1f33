//! Many candidate actuators over one recorded experiment, on all cores: the evaluation of a whole
//! population of an identification (GA, NSGA-II) in one call.
//!
//! A [`Candidate`] is a motor model and, for an experiment whose input is an angle setpoint, the
//! servo that turns it into a voltage. An [`Experiment`] is one input signal (voltages or angle
//! setpoints) on the sampling of [`voltage_response`] / [`servo_response`] (whose responses these
//! are, sample for sample). [`error_norms`] gives each candidate's `‖θ_sim − θ_measured‖₂` (rad)
//! without storing its response; [`responses`] stores the responses.
//!
//! The valid nonlinear candidates run [`CHUNK`] at a time in lock-step, SIMD across candidates
//! ([`super::lockstep`]); their responses and norms agree with the single response to 1e-12
//! relative (the vectorised `exp`), every other candidate takes the single path.
//!
//! A candidate the model refuses (a parameter out of range) or whose simulation diverges gets
//! `penalty` (a large finite number) as its norm, never NaN or infinity; so does a norm that
//! overflows or exceeds `penalty`. Each row depends only on its own candidate: the result of a row
//! is the same whichever other rows share the call (what makes a split population, e.g. over a
//! Dask cluster, give the same numbers as one call).

use rayon::prelude::*;

use super::candidate::respond;
pub use super::candidate::{Candidate, Experiment, InputKind};
use super::error::ActuatorError;
use super::lockstep::{ChunkLanes, CHUNK};

/// Below this many candidates the batch runs on the calling thread (rayon's overhead would
/// dominate a few short responses).
const PARALLEL_MIN_CANDIDATES: usize = 4;

/// Which positions of a chunk ran in lock-step.
fn in_lanes(lanes: Option<&ChunkLanes>, position: usize) -> bool {
    lanes.is_some_and(|lanes| lanes.members().contains(&position))
}

/// `‖simulated − measured‖₂`, or `penalty` when it is not finite or larger.
fn error_norm(simulated: &[f64], measured: &[f64], penalty: f64) -> f64 {
    checked_norm(simulated.iter().zip(measured).map(|(s, m)| (s - m) * (s - m)).sum(), penalty)
}

/// `√sum_sq`, or `penalty` when it is not finite or larger.
fn checked_norm(sum_sq: f64, penalty: f64) -> f64 {
    let norm = sum_sq.sqrt();
    if norm.is_finite() && norm <= penalty {
        norm
    } else {
        penalty
    }
}

fn check_penalty(penalty: f64) -> Result<(), ActuatorError> {
    if penalty.is_finite() && penalty > 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::NonPositive { parameter: "penalty", value: penalty })
    }
}

fn check_candidates(candidates: &[Candidate], kind: InputKind) -> Result<(), ActuatorError> {
    // A missing servo is a caller error, not a bad candidate: refuse the call.
    if kind == InputKind::Setpoint && candidates.iter().any(|c| c.servo.is_none()) {
        return Err(ActuatorError::NonFinite { parameter: "servo", value: f64::NAN });
    }
    Ok(())
}

/// Each candidate's error norm `‖θ_sim − measured_rad‖₂` (rad) over `experiment` into `norms`
/// (one per candidate); `penalty` (finite, > 0) for a refused or diverging candidate.
///
/// Errors (nothing written): `measured_rad` or `norms` of the wrong length, an invalid
/// experiment (time step, substeps, non-finite input or initial angle, non-finite measurement),
/// a setpoint experiment with a candidate without servo, an invalid penalty.
pub fn error_norms(
    candidates: &[Candidate],
    experiment: &Experiment<'_>,
    measured_rad: &[f64],
    penalty: f64,
    norms: &mut [f64],
) -> Result<(), ActuatorError> {
    experiment.validate()?;
    check_penalty(penalty)?;
    check_candidates(candidates, experiment.kind)?;
    if measured_rad.len() != experiment.input.len() {
        return Err(ActuatorError::LengthMismatch {
            buffer: "measured_rad",
            expected: experiment.input.len(),
            found: measured_rad.len(),
        });
    }
    if let Some((index, &value)) = measured_rad.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ActuatorError::NonFiniteInput { buffer: "measured_rad", index, value });
    }
    if norms.len() != candidates.len() {
        return Err(ActuatorError::LengthMismatch {
            buffer: "norms",
            expected: candidates.len(),
            found: norms.len(),
        });
    }
    let samples = experiment.input.len();
    let chunk_norms = |buffer: &mut Vec<f64>, norms: &mut [f64], chunk: &[Candidate]| {
        let lanes = ChunkLanes::gather(chunk, experiment);
        if let Some(lanes) = &lanes {
            let (sum_sq, outcomes) = lanes.squared_errors(experiment, measured_rad);
            for (lane, &position) in lanes.members().iter().enumerate() {
                norms[position] = match outcomes[lane] {
                    None => checked_norm(sum_sq[lane], penalty),
                    Some(_) => penalty,
                };
            }
        }
        for (position, (norm, candidate)) in norms.iter_mut().zip(chunk).enumerate() {
            if !in_lanes(lanes.as_ref(), position) {
                *norm = match respond(candidate, experiment, buffer) {
                    Ok(()) => error_norm(buffer, measured_rad, penalty),
                    Err(_) => penalty,
                };
            }
        }
    };
    if candidates.len() < PARALLEL_MIN_CANDIDATES {
        let mut buffer = vec![0.0; samples];
        for (norms, chunk) in norms.chunks_mut(CHUNK).zip(candidates.chunks(CHUNK)) {
            chunk_norms(&mut buffer, norms, chunk);
        }
    } else {
        norms
            .par_chunks_mut(CHUNK)
            .zip(candidates.par_chunks(CHUNK))
            .with_max_len(1)
            .for_each_init(|| vec![0.0; samples], |buffer, (norms, chunk)| chunk_norms(buffer, norms, chunk));
    }
    Ok(())
}

/// Each candidate's response over `experiment` into the rows of `angles_rad` (candidates × samples,
/// row-major, rad); returns per candidate `None` or why it has no response (its row is then all
/// NaN: the caller decides, nothing is hidden). Errors as [`error_norms`] for the call itself.
pub fn responses(
    candidates: &[Candidate],
    experiment: &Experiment<'_>,
    angles_rad: &mut [f64],
) -> Result<Vec<Option<ActuatorError>>, ActuatorError> {
    experiment.validate()?;
    check_candidates(candidates, experiment.kind)?;
    let samples = experiment.input.len();
    if angles_rad.len() != candidates.len() * samples {
        return Err(ActuatorError::LengthMismatch {
            buffer: "angles_rad",
            expected: candidates.len() * samples,
            found: angles_rad.len(),
        });
    }
    if samples == 0 {
        return Ok(vec![None; candidates.len()]);
    }
    let chunk_rows = |rows: &mut [f64], chunk: &[Candidate]| -> Vec<Option<ActuatorError>> {
        let mut outcomes = vec![None; chunk.len()];
        let lanes = ChunkLanes::gather(chunk, experiment);
        if let Some(lanes) = &lanes {
            let members = lanes.members();
            let lane_outcomes =
                lanes.run(experiment, |index, lane, angle| rows[members[lane] * samples + index] = angle);
            for (&position, outcome) in lanes.members().iter().zip(lane_outcomes) {
                outcomes[position] = outcome;
            }
        }
        for (position, (row, candidate)) in rows.chunks_mut(samples).zip(chunk).enumerate() {
            if !in_lanes(lanes.as_ref(), position) {
                outcomes[position] = respond(candidate, experiment, row).err();
            }
            if outcomes[position].is_some() {
                row.fill(f64::NAN);
            }
        }
        outcomes
    };
    let outcomes = angles_rad
        .par_chunks_mut(CHUNK * samples)
        .zip(candidates.par_chunks(CHUNK))
        .with_max_len(1)
        .flat_map_iter(|(rows, chunk)| chunk_rows(rows, chunk))
        .collect();
    Ok(outcomes)
}

#[cfg(test)]
mod tests {
    use super::super::linear::LinearMotorParams;
    use super::super::motor::MotorModel;
    use super::super::nonlinear::NonlinearMotorParams;
    use super::super::response::{servo_response, ResponseTiming};
    use super::super::servo::ServoParams;
    use super::*;

    fn pulse(n: usize) -> Vec<f64> {
        (0..n).map(|k| if (100..700).contains(&k) { 0.4 } else { 0.0 }).collect()
    }

    fn population() -> Vec<Candidate> {
        let mut rows = Vec::new();
        for step in 0..9 {
            let scale = 0.9 + 0.025 * step as f64;
            let mut nonlinear = NonlinearMotorParams::NOMINAL;
            nonlinear.k.iter_mut().for_each(|k| *k *= scale);
            let servo = ServoParams { kp_v_per_rad: 8.0 * scale, ..ServoParams::NOMINAL };
            rows.push(Candidate { model: MotorModel::Nonlinear(nonlinear), servo: Some(servo) });
            let linear = LinearMotorParams { j: 0.00619 * scale, ..LinearMotorParams::NOMINAL };
            rows.push(Candidate { model: MotorModel::Linear(linear), servo: Some(ServoParams::NOMINAL) });
        }
        rows
    }

    fn experiment(input: &[f64], kind: InputKind) -> Experiment<'_> {
        Experiment {
            input,
            kind,
            initial_angle_rad: 0.05,
            timing: ResponseTiming { dt_s: 1e-3, substeps: 2 },
        }
    }

    #[test]
    fn rows_are_the_single_responses_and_their_norms() {
        let input = pulse(1200);
        let candidates = population();
        let mut measured = vec![0.0; input.len()];
        let truth = MotorModel::nominal_nonlinear();
        servo_response(
            &truth,
            &ServoParams::NOMINAL,
            0.05,
            experiment(&input, InputKind::Setpoint).timing,
            &input,
            &mut measured,
            None,
        )
        .unwrap();
        for kind in [InputKind::Setpoint, InputKind::Voltage] {
            let exp = experiment(&input, kind);
            let mut angles = vec![0.0; candidates.len() * input.len()];
            let outcomes = responses(&candidates, &exp, &mut angles).unwrap();
            let mut norms = vec![0.0; candidates.len()];
            error_norms(&candidates, &exp, &measured, 1e6, &mut norms).unwrap();
            for (index, candidate) in candidates.iter().enumerate() {
                assert!(outcomes[index].is_none());
                let mut single = vec![0.0; input.len()];
                respond(candidate, &exp, &mut single).unwrap();
                let row = &angles[index * input.len()..(index + 1) * input.len()];
                let expected: f64 =
                    single.iter().zip(&measured).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                if matches!(candidate.model, MotorModel::Linear(_)) {
                    // The single path itself.
                    assert_eq!(row, &single[..], "row {index}");
                    assert_eq!(norms[index], expected, "row {index}");
                } else {
                    // Lock-step: the same operations but a vectorised exp, within 1e-12 relative.
                    let scale = single.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
                    for (k, (a, b)) in row.iter().zip(&single).enumerate() {
                        assert!((a - b).abs() <= 1e-12 * scale, "row {index} sample {k}: {a} vs {b}");
                    }
                    assert!((norms[index] - expected).abs() <= 1e-12 * expected, "row {index}");
                }
            }
        }
        // The true model reproduces its own response (to the vectorised exp's round-off).
        let exact = [Candidate { model: truth, servo: Some(ServoParams::NOMINAL) }];
        let mut norm = [1.0];
        error_norms(&exact, &experiment(&input, InputKind::Setpoint), &measured, 1e6, &mut norm).unwrap();
        let scale = measured.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        assert!(norm[0] <= 1e-12 * scale, "{:e}", norm[0]);
    }

    #[test]
    fn a_row_does_not_depend_on_its_neighbours() {
        let input = pulse(800);
        let candidates = population();
        let exp = experiment(&input, InputKind::Setpoint);
        let measured = vec![0.1; input.len()];
        let mut all = vec![0.0; candidates.len()];
        error_norms(&candidates, &exp, &measured, 1e6, &mut all).unwrap();
        for split in [1, 3, 7] {
            let (head, tail) = candidates.split_at(split);
            let mut a = vec![0.0; head.len()];
            let mut b = vec![0.0; tail.len()];
            error_norms(head, &exp, &measured, 1e6, &mut a).unwrap();
            error_norms(tail, &exp, &measured, 1e6, &mut b).unwrap();
            a.extend(b);
            assert_eq!(a, all, "split at {split}");
        }
    }

    #[test]
    fn refused_and_diverging_candidates_get_the_penalty_never_nan() {
        let input = vec![5.0; 400];
        let invalid = LinearMotorParams { j: -1.0, ..LinearMotorParams::NOMINAL };
        // dt · (K2 + K3)/ε far beyond the RK4 limit at 50 ms: the smoothed friction blows up.
        let mut stiff = NonlinearMotorParams::NOMINAL;
        stiff.k[1] = 50.0;
        stiff.k[7] = 5000.0;
        let candidates = [
            Candidate { model: MotorModel::Linear(invalid), servo: None },
            Candidate { model: MotorModel::Nonlinear(stiff), servo: None },
            Candidate { model: MotorModel::nominal_linear(), servo: None },
        ];
        let exp = Experiment {
            input: &input,
            kind: InputKind::Voltage,
            initial_angle_rad: 0.0,
            timing: ResponseTiming::new(0.05),
        };
        let measured = vec![0.0; input.len()];
        let mut norms = vec![0.0; 3];
        error_norms(&candidates, &exp, &measured, 1e6, &mut norms).unwrap();
        assert_eq!(norms[0], 1e6);
        assert_eq!(norms[1], 1e6, "{norms:?}");
        assert!(norms[2].is_finite() && norms[2] < 1e6 && norms[2] > 0.0);
        let mut angles = vec![0.0; 3 * input.len()];
        let outcomes = responses(&candidates, &exp, &mut angles).unwrap();
        assert_eq!(outcomes[0].unwrap().parameter(), Some("J"));
        assert_eq!(outcomes[1].unwrap().code(), "diverged");
        assert!(outcomes[2].is_none());
        assert!(angles[..input.len()].iter().all(|a| a.is_nan()));
    }

    #[test]
    fn bad_calls_are_refused() {
        let input = pulse(100);
        let candidates = [Candidate { model: MotorModel::nominal_linear(), servo: None }];
        let exp = experiment(&input, InputKind::Setpoint);
        let mut norms = [0.0];
        let measured = vec![0.0; input.len()];
        assert_eq!(
            error_norms(&candidates, &exp, &measured, 1e6, &mut norms).unwrap_err().parameter(),
            Some("servo")
        );
        let exp = experiment(&input, InputKind::Voltage);
        let error = error_norms(&candidates, &exp, &measured[..50], 1e6, &mut norms).unwrap_err();
        assert_eq!(error.code(), "length_mismatch");
        let error = error_norms(&candidates, &exp, &measured, f64::INFINITY, &mut norms).unwrap_err();
        assert_eq!(error.parameter(), Some("penalty"));
        let mut nan_measured = measured.clone();
        nan_measured[7] = f64::NAN;
        let error = error_norms(&candidates, &exp, &nan_measured, 1e6, &mut norms).unwrap_err();
        assert!(matches!(error, ActuatorError::NonFiniteInput { buffer: "measured_rad", index: 7, .. }));
        let mut bad_input = input.clone();
        bad_input[3] = f64::INFINITY;
        let error =
            error_norms(&candidates, &experiment(&bad_input, InputKind::Voltage), &measured, 1e6, &mut norms)
                .unwrap_err();
        assert!(matches!(error, ActuatorError::NonFiniteInput { buffer: "input", index: 3, .. }));
    }
}
