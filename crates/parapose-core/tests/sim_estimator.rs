//! The pose estimator in the loop (`parapose-cascade`): the joint loop closes on the actuator
//! angles and the tracker only sets the offset, so the tracker's noise, latency and rate stay out
//! of the true pose while disturbances and the model's geometric error are removed.

use parapose_core::actuator::MotorModel;
use parapose_core::control::model_based_preset;
use parapose_core::estimator::preset_estimator;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{
    simulate, thesis_disturbance, MeasurementNoise, PlantActuators, PoseFeedback, Signals, SimConfig,
    SimSetup, TrackerParams,
};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;

const DT: f64 = 1e-3;

fn setpoints(trajectory: ThesisTrajectory, duration_s: f64) -> Vec<[f64; 6]> {
    let steps = (duration_s / DT).round() as usize;
    (0..=steps).map(|k| trajectory.pose_at(k as f64 * DT).to_array()).collect()
}

/// `parapose-ff` on `plant` (model `thesis`), with the cascade's estimator or without.
fn run(
    plant: RobotModel,
    config: SimConfig,
    trajectory: ThesisTrajectory,
    duration_s: f64,
    cascade: bool,
) -> Signals {
    let nominal = MotorModel::nominal_linear();
    let name = if cascade { "parapose-cascade" } else { "parapose-ff" };
    let setup = SimSetup {
        plant: plant.into(),
        model: RobotModel::new(&thesis_spec()).unwrap().into(),
        setpoints: setpoints(trajectory, duration_s),
        controller: model_based_preset(name, [nominal; 6]).unwrap(),
        actuators: PlantActuators::spread(nominal, 0.03, 0),
        config: SimConfig { estimator: preset_estimator(name), ..config },
    };
    let (summary, signals) = simulate(setup).unwrap();
    assert!(summary.status.is_completed(), "{}", summary.status);
    signals
}

/// Largest and RMS true position error (mm) over `[from_s, to_s)`.
fn position_error_mm(signals: &Signals, from_s: f64, to_s: f64) -> (f64, f64) {
    let (mut largest, mut squares, mut count) = (0.0_f64, 0.0, 0.0);
    for (k, t) in signals.time_s.iter().enumerate() {
        if *t >= from_s && *t < to_s {
            for axis in 0..3 {
                let e = (signals.pose_setpoint[k][axis] - signals.pose_true[k][axis]) * 1e3;
                largest = largest.max(e.abs());
                squares += e * e;
                count += 1.0;
            }
        }
    }
    (largest, (squares / count).sqrt())
}

#[test]
fn the_cascade_removes_steps_without_passing_the_measurement_noise_to_the_platform() {
    let config = SimConfig {
        measurement_noise: MeasurementNoise::thesis(),
        disturbances: thesis_disturbance(),
        ..SimConfig::default()
    };
    let plant = || RobotModel::new(&thesis_spec()).unwrap();
    let cascade = run(plant(), config.clone(), ThesisTrajectory::Linear, 10.0, true);
    let pose_feedback = run(plant(), config, ThesisTrajectory::Linear, 10.0, false);
    for step_s in [6.0, 8.0] {
        // σ = 0.71 mm white noise at 1 kHz: 1 s after the step the offset is the mean of about
        // 1000 samples (σ/√1000 = 0.022 mm).
        let (largest, rms) = position_error_mm(&cascade, step_s + 1.0, step_s + 2.0);
        assert!(largest < 0.1, "{step_s} s step: {largest} mm");
        let (_, rms_pose_feedback) = position_error_mm(&pose_feedback, step_s + 1.0, step_s + 2.0);
        assert!(rms < 0.5 * rms_pose_feedback, "{rms} vs {rms_pose_feedback} mm");
    }
}

#[test]
fn the_cascade_removes_the_geometric_error_seen_through_a_late_slow_tracker() {
    // A plant 1–2 mm off the model in its link lengths, tracked at 29 Hz 35 ms late.
    let mut spec = thesis_spec();
    for (i, leg) in spec.legs.iter_mut().enumerate() {
        leg.l_at_m += if i % 2 == 0 { 1.5e-3 } else { -1e-3 };
        leg.l_bt_m -= 0.5e-3 * i as f64 / 5.0;
    }
    let plant = || RobotModel::new(&spec).unwrap();
    let config = SimConfig { feedback: PoseFeedback::Tracker(TrackerParams::THESIS), ..SimConfig::default() };
    let cascade = run(plant(), config.clone(), ThesisTrajectory::Experiment, 20.0, true);
    let pose_feedback = run(plant(), config, ThesisTrajectory::Experiment, 20.0, false);
    let (largest, _) = position_error_mm(&cascade, 16.0, 20.0);
    let (largest_pose_feedback, _) = position_error_mm(&pose_feedback, 16.0, 20.0);
    assert!(largest < 0.1, "cascade: {largest} mm");
    assert!(largest_pose_feedback > 3.0 * largest, "pose feedback: {largest_pose_feedback} mm");
}
