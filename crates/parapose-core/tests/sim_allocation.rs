//! The simulator's per-step path allocates nothing: a run's allocation count does not depend on
//! its length (it allocates only at its start, and for the lags after it).

use parapose_core::actuator::{MotorModel, SensorParams};
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{
    thesis_disturbance, MeasurementNoise, PlantActuators, PoseFeedback, Signals, SimConfig, SimSetup,
    Simulation, TrackerParams,
};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::allocations_during;

fn simulation(samples: usize) -> Simulation {
    let robot = RobotModel::new(&thesis_spec()).unwrap();
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Nonlinear.pose_at(k as f64 * 1e-3).to_array()).collect();
    let mut actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 3);
    actuators.sensor = SensorParams { quantisation_step_rad: 1.5e-3, noise_sigma_rad: 1e-3 };
    Simulation::new(SimSetup {
        plant: robot.clone().into(),
        model: robot.into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
        actuators,
        config: SimConfig {
            feedback: PoseFeedback::Tracker(TrackerParams {
                dropout_probability: 0.05,
                ..TrackerParams::THESIS
            }),
            measurement_noise: MeasurementNoise { position_sigma_m: 1e-5, angle_sigma_rad: 1e-5 },
            disturbances: thesis_disturbance(),
            ..SimConfig::default()
        },
    })
    .unwrap()
}

#[test]
fn allocations_do_not_grow_with_the_number_of_steps() {
    let (short, long) = (simulation(1_001), simulation(9_001));
    let count = |sim: &Simulation| {
        let mut summary = None;
        let n = allocations_during(|| summary = Some(sim.run(None).unwrap()));
        assert!(summary.unwrap().status.is_completed());
        n
    };
    let (a, b) = (count(&short), count(&long));
    assert_eq!(a, b, "metrics-only runs: {a} allocations for 1001 samples, {b} for 9001");
    assert!(a < 20, "{a}");
    let recorded = |sim: &Simulation| {
        let mut signals = Signals::zeros(sim.samples());
        allocations_during(|| {
            sim.run(Some(&mut signals.view_mut())).unwrap();
        })
    };
    let (a, b) = (recorded(&short), recorded(&long));
    assert_eq!(a, b, "recorded runs (lags allocate a fixed number of buffers): {a} vs {b}");
}
