//! The estimator in the loop: on an as-built plant whose coupler lengths differ from the model's,
//! the angles alone (FK of the model) misplace the platform, the tracker's offset finds it, and
//! the controller then brings the true pose to the setpoint — in both control structures.

use parapose_core::actuator::MotorModel;
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{controller_preset, model_based_preset};
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_rt::{
    Experiment, NoTracker, RealtimeRequest, RunOptions, RunReport, Runtime, RuntimeConfig, SafetyLimits,
    SimulatedPlant, StopCode, TrajectoryClock,
};

#[path = "support/sim_plants.rs"]
mod sim_plants;
use sim_plants::{model_and_as_built, TruePoseRecorder};

/// Run `setpoints` (1 kHz, on ticks) with `controller` in `structure` on the as-built plant,
/// with or without its simulated tracker; returns the report and the true pose after every
/// exchange.
fn run_on_as_built(
    setpoints: Vec<[f64; 6]>,
    controller: &str,
    structure: ControlStructure,
    with_tracker: bool,
) -> (RunReport, Vec<[f64; 6]>) {
    let (model, plant_model) = model_and_as_built();
    let samples = setpoints.len();
    let nominal = [MotorModel::nominal_nonlinear(); 6];
    let controller =
        controller_preset(controller).or_else(|| model_based_preset(controller, nominal)).unwrap();
    let experiment = Experiment { model: model.clone().into(), setpoints, controller };
    let limits = SafetyLimits {
        tracker_degrade_after_s: f64::INFINITY,
        tracker_stop_after_s: f64::INFINITY,
        ..SafetyLimits::default()
    };
    let config = RuntimeConfig {
        limits,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        structure,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 2);
    let start = parapose_core::Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(plant_model.into(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    let capacity = samples + 1000;
    if with_tracker {
        let (plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 4).unwrap();
        let mut io = TruePoseRecorder::new(plant, capacity);
        let report = runtime.run(&mut tracker, &mut io, RunOptions::default()).unwrap();
        (report, io.poses)
    } else {
        let mut io = TruePoseRecorder::new(plant, capacity);
        let report = runtime.run(&mut NoTracker, &mut io, RunOptions::default()).unwrap();
        (report, io.poses)
    }
}

fn norm3(v: &[f64]) -> f64 {
    v[..3].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The position error `a − b` of two poses, m.
fn position_error(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    norm3(&std::array::from_fn::<f64, 3, _>(|i| a[i] - b[i]))
}

/// Hold home for 1.5 s; returns (|final estimate − truth|, |setpoint − final truth|), m.
fn hold_home(structure: ControlStructure, with_tracker: bool) -> (f64, f64) {
    let home = model_and_as_built().0.home().to_array();
    let (report, truth) = run_on_as_built(vec![home; 1501], "thesis-pi", structure, with_tracker);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    // The pose after the last running tick's exchange (the stop's hold follows).
    let truth = truth[report.ticks_run as usize - 1];
    (position_error(&report.final_estimate, &truth), position_error(&home, &truth))
}

#[test]
fn the_tracker_corrects_what_the_angles_cannot_see() {
    let (estimate_alone, tracking_alone) = hold_home(ControlStructure::Cascade, false);
    let (estimate_fused, tracking_fused) = hold_home(ControlStructure::Cascade, true);
    // The model's FK misplaces the as-built platform by a fraction of a millimetre or more …
    assert!(estimate_alone > 2e-4, "{estimate_alone:e}");
    assert!((tracking_alone - estimate_alone).abs() < 5e-5, "the loop holds the wrong pose");
    // … the estimate with the tracker's offset is within the tracker's noise (σ 0.03 mm), and so
    // is the true pose.
    assert!(estimate_fused < 5e-5, "{estimate_fused:e}");
    assert!(tracking_fused < 1e-4, "{tracking_fused:e}");
}

/// Hold home 1 s (the offset settles), move 1 mm in x and 0.5 mm in y with a smooth (cosine)
/// profile over 0.5 s, hold 0.5 s. (A longer move changes the model's error along the way faster
/// than the offset's 1 s mean follows: 4.5 mm in 0.5 s peaks at 0.34 mm.)
fn short_move() -> Vec<[f64; 6]> {
    let home = model_and_as_built().0.home().to_array();
    (0..=2000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let s = ((t - 1.0) / 0.5).clamp(0.0, 1.0);
            let blend = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
            let mut pose = home;
            pose[0] += 1e-3 * blend;
            pose[1] += 0.5e-3 * blend;
            pose
        })
        .collect()
}

#[test]
fn the_cascade_holds_and_tracks_a_short_move_on_the_true_pose() {
    let setpoints = short_move();
    let (report, truth) =
        run_on_as_built(setpoints.clone(), "parapose-cascade", ControlStructure::Cascade, true);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    // Exchange i brings the plant to step i + 1: compare with setpoint i + 1. Judged after the
    // first 0.5 s (the offset's first samples arrive 35 ms late and its mean settles).
    let worst = (500..report.ticks_run as usize - 1)
        .map(|i| position_error(&setpoints[i + 1], &truth[i]))
        .fold(0.0, f64::max);
    eprintln!("cascade: worst true position error after 0.5 s {worst:e} m");
    assert!(worst < 1e-4, "worst true position error {worst:e} m");
    // The model's error is there to correct: at the start (θ_0 = IK_model(s_0)) the platform is
    // off by five times that.
    let start = position_error(&setpoints[1], &truth[0]);
    assert!(start > 5e-4, "{start:e}");
}

#[test]
fn the_thesis_structure_runs_to_its_end_on_the_tracker_pose() {
    let setpoints = short_move();
    let (report, truth) =
        run_on_as_built(setpoints.clone(), "thesis-pi", ControlStructure::TrackerPose, true);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert_eq!(report.angle_only_ticks, 0);
    // Holding, the thesis's loop on the tracker's pose removes the model's error too (slowly:
    // 0.54 mm at the start); moving, the tracker's 35 ms latency shows (0.4 mm).
    let settled = position_error(&setpoints[1000], &truth[999]);
    assert!(settled < 1e-4, "true position error after the 1 s hold {settled:e} m");
    let start = position_error(&setpoints[1], &truth[0]);
    assert!(start > 4e-4, "{start:e}");
}
