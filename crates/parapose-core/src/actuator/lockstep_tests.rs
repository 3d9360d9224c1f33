//! Tests of the lock-step kernel ([`super`]): agreement with the single response, the same bits
//! on every instruction set and lane position, a diverging lane.

use super::super::candidate::respond;
use super::super::nonlinear::NonlinearMotorParams;
use super::super::response::ResponseTiming;
use super::super::rng::stream_rng;
use super::super::servo::ServoParams;
use super::*;
use rand::RngExt;

/// A pulse then a sine (rad or V), 1 kHz: rest, breakaway, reversals, settling in stiction.
fn input(samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|k| match k {
            0..100 => 0.0,
            100..1200 => 0.5,
            1200..1600 => 0.0,
            _ => 0.3 * (k as f64 * 2e-3 * std::f64::consts::TAU).sin(),
        })
        .collect()
}

/// `count` candidates log-uniform within a factor 3 of table 3.3 point B (servos within a factor 2
/// of table 3.1), seeded.
fn population(count: usize, seed: u64) -> Vec<Candidate> {
    let mut rng = stream_rng(seed, 0);
    (0..count)
        .map(|_| {
            let mut params = NonlinearMotorParams::NOMINAL;
            params.k.iter_mut().for_each(|k| *k *= 3.0_f64.powf(rng.random_range(-1.0..1.0)));
            let servo = ServoParams {
                kp_v_per_rad: 8.46 * 2.0_f64.powf(rng.random_range(-1.0..1.0)),
                kd_v_s_per_rad: 0.86 * 2.0_f64.powf(rng.random_range(-1.0..1.0)),
                ..ServoParams::NOMINAL
            };
            Candidate { model: MotorModel::Nonlinear(params), servo: Some(servo) }
        })
        .collect()
}

fn single(candidate: &Candidate, experiment: &Experiment<'_>) -> Result<Vec<f64>, ActuatorError> {
    let mut angles = vec![0.0; experiment.input.len()];
    respond(candidate, experiment, &mut angles).map(|()| angles)
}

/// The lanes' responses `(members, samples)` and outcomes, through the dispatched kernel.
fn lock_step(
    chunk: &[Candidate],
    experiment: &Experiment<'_>,
) -> (Vec<Vec<f64>>, Vec<Option<ActuatorError>>) {
    let lanes = ChunkLanes::gather(chunk, experiment).unwrap();
    let mut rows = vec![vec![0.0; experiment.input.len()]; lanes.members().len()];
    let outcomes = lanes.run(experiment, |index, lane, angle| rows[lane][index] = angle);
    (rows, outcomes[..lanes.members().len()].to_vec())
}

#[test]
fn lanes_agree_with_the_single_response_to_1e_12_relative() {
    let signal = input(4000);
    let candidates = population(64, 7);
    let mut worst = 0.0_f64;
    for (kind, substeps) in [(InputKind::Setpoint, 1), (InputKind::Setpoint, 3), (InputKind::Voltage, 1)] {
        let experiment = Experiment {
            input: &signal,
            kind,
            initial_angle_rad: 0.05,
            timing: ResponseTiming { dt_s: 1e-3, substeps },
        };
        for chunk in candidates.chunks(CHUNK) {
            let (rows, outcomes) = lock_step(chunk, &experiment);
            for ((candidate, row), outcome) in chunk.iter().zip(&rows).zip(&outcomes) {
                let expected = single(candidate, &experiment).unwrap();
                assert_eq!(*outcome, None);
                let scale = expected.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
                let difference = row.iter().zip(&expected).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
                worst = worst.max(difference / scale);
            }
        }
    }
    eprintln!("lock-step vs single response: worst max|Δθ| / max|θ| = {worst:e}");
    assert!(worst <= 1e-12, "{worst:e}");
}

#[test]
fn every_instruction_set_and_every_lane_position_gives_the_same_bits() {
    let signal = input(2500);
    let candidates = population(CHUNK, 3);
    let experiment = Experiment {
        input: &signal,
        kind: InputKind::Setpoint,
        initial_angle_rad: 0.0,
        timing: ResponseTiming::new(1e-3),
    };
    let (dispatched, _) = lock_step(&candidates, &experiment);
    // The baseline kernel (compiled here without the wider instruction sets).
    let lanes = LaneSet::<CHUNK>::gather(&candidates, &experiment).unwrap();
    let mut baseline = vec![vec![0.0; signal.len()]; CHUNK];
    let observe = |index: usize, lane: usize, angle: f64| baseline[lane][index] = angle;
    lanes.run_lanes(&experiment, &mut EachLane { count: CHUNK, observe });
    assert_eq!(dispatched, baseline);
    // The norms' sums in the kernel's pass: the sums of the rows' squared errors, bit for bit.
    let measured: Vec<f64> = signal.iter().map(|s| 0.9 * s).collect();
    let (sums, _) =
        ChunkLanes::gather(&candidates, &experiment).unwrap().squared_errors(&experiment, &measured);
    for (row, sum) in dispatched.iter().zip(sums) {
        assert_eq!(row.iter().zip(&measured).map(|(a, m)| (a - m) * (a - m)).sum::<f64>(), sum);
    }
    // Each candidate alone in a chunk (the narrow kernel), and in reverse order: the same bits.
    let reversed: Vec<Candidate> = candidates.iter().rev().copied().collect();
    let (backwards, _) = lock_step(&reversed, &experiment);
    // The first 3 (the narrow kernel) and 10 (the half kernel): the same bits.
    for size in [3, 10] {
        let (fewer, _) = lock_step(&candidates[..size], &experiment);
        assert_eq!(fewer[..], dispatched[..size], "the first {size}");
    }
    for (index, candidate) in candidates.iter().enumerate() {
        let (alone, _) = lock_step(std::slice::from_ref(candidate), &experiment);
        assert_eq!(alone[0], dispatched[index], "candidate {index} alone");
        assert_eq!(backwards[CHUNK - 1 - index], dispatched[index], "candidate {index} reversed");
    }
}

#[test]
fn a_diverging_lane_stops_with_the_single_error_and_spares_its_neighbours() {
    let signal = vec![5.0; 400];
    let mut stiff = NonlinearMotorParams::NOMINAL;
    stiff.k[1] = 50.0;
    stiff.k[7] = 5000.0;
    let mut chunk = population(5, 11);
    chunk.insert(2, Candidate { model: MotorModel::Nonlinear(stiff), servo: Some(ServoParams::NOMINAL) });
    // A refused model and a linear one are not lanes: the single path takes them.
    let refused = NonlinearMotorParams { sign_epsilon_rad_s: -1.0, ..NonlinearMotorParams::NOMINAL };
    chunk.push(Candidate { model: MotorModel::Nonlinear(refused), servo: Some(ServoParams::NOMINAL) });
    chunk.push(Candidate { model: MotorModel::nominal_linear(), servo: Some(ServoParams::NOMINAL) });
    for kind in [InputKind::Voltage, InputKind::Setpoint] {
        let experiment =
            Experiment { input: &signal, kind, initial_angle_rad: 0.0, timing: ResponseTiming::new(0.05) };
        let lanes = ChunkLanes::gather(&chunk, &experiment).unwrap();
        assert_eq!(lanes.members(), &[0, 1, 2, 3, 4, 5]);
        let (rows, outcomes) = lock_step(&chunk, &experiment);
        let expected = single(&chunk[2], &experiment).unwrap_err();
        assert!(matches!(expected, ActuatorError::Diverged { .. }), "{expected:?}");
        assert_eq!(outcomes[2], Some(expected));
        for lane in [0, 1, 3, 4, 5] {
            let (alone, _) = lock_step(std::slice::from_ref(&chunk[lane]), &experiment);
            assert_eq!(rows[lane], alone[0], "lane {lane}");
            assert_eq!(outcomes[lane], single(&chunk[lane], &experiment).err(), "lane {lane}");
        }
    }
}
