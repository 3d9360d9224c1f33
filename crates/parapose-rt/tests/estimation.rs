//! The fused estimator in the loop: on an as-built plant whose coupler lengths differ from the
//! model's, the angles alone (FK of the model) misplace the platform, the tracker's correction
//! finds it, and the controller then brings the true pose to the setpoint.

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::RobotModel;
use parapose_rt::{
    Experiment, NoTracker, RealtimeRequest, RunOptions, Runtime, RuntimeConfig, SafetyLimits, SimulatedPlant,
    StopCode, TrajectoryClock,
};

/// Hold the home pose for 1.5 s on a plant whose couplers 1 and 2 are 1 mm longer and coupler 4
/// 0.5 mm shorter than the model's; returns (final estimate − truth, final setpoint − truth), m.
fn hold_home(with_tracker: bool) -> ([f64; 3], [f64; 3]) {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let mut as_built = thesis_spec();
    for (i, leg) in as_built.legs.iter_mut().enumerate() {
        leg.l_at_m += [1e-3, 1e-3, 0.0, -0.5e-3, 0.0, 0.0][i];
    }
    let plant_model = RobotModel::new(&as_built).unwrap();
    let home = model.home().to_array();
    let experiment = Experiment {
        model: model.clone(),
        setpoints: vec![home; 1501],
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let limits = SafetyLimits {
        tracker_degrade_after_s: f64::INFINITY,
        tracker_stop_after_s: f64::INFINITY,
        ..SafetyLimits::default()
    };
    let config = RuntimeConfig {
        limits,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 2);
    let plant =
        SimulatedPlant::new(plant_model, &actuators, &runtime.feedforward()[0], &model.home(), 1e-3).unwrap();
    let (report, truth) = if with_tracker {
        let (mut plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 4).unwrap();
        let report = runtime.run(&mut tracker, &mut plant, RunOptions::default()).unwrap();
        (report, plant.true_pose().to_array())
    } else {
        let mut plant = plant;
        let report = runtime.run(&mut NoTracker, &mut plant, RunOptions::default()).unwrap();
        (report, plant.true_pose().to_array())
    };
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    let estimate_error = std::array::from_fn(|i| report.final_estimate[i] - truth[i]);
    let tracking_error = std::array::from_fn(|i| home[i] - truth[i]);
    (estimate_error, tracking_error)
}

#[test]
fn the_tracker_corrects_what_the_angles_cannot_see() {
    let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (estimate_alone, tracking_alone) = hold_home(false);
    let (estimate_fused, tracking_fused) = hold_home(true);
    // The model's FK misplaces the as-built platform by a fraction of a millimetre or more …
    assert!(norm(estimate_alone) > 2e-4, "{estimate_alone:?}");
    assert!((norm(tracking_alone) - norm(estimate_alone)).abs() < 5e-5, "the loop holds the wrong pose");
    // … the fused estimate is within the tracker's noise (σ 0.03 mm), and so is the true pose.
    assert!(norm(estimate_fused) < 5e-5, "{estimate_fused:?}");
    assert!(norm(tracking_fused) < 1e-4, "{tracking_fused:?}");
}
