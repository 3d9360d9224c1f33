//! The digital twin of a 6-UPS robot through the same control path as the 6-RSS one: the
//! scenario `linuxcnc-hexapod-circle` of docs/design.md §3b (plant: the `linuxcnc-hexapod` with
//! seeded geometric errors; model: the nominal preset; the thesis's nonlinear motors behind a
//! 40 mm/rev screw; the C-Track tracker model), shortened to 6 s so that the test stays fast in
//! debug builds.
//!
//! `cargo test --release -p parapose-core --test sim_ups -- --ignored --nocapture` prints the
//! steady-state figures of every controller preset over the full 20 s (largest axis, mm and
//! mrad): open-loop 4.86 / 2.55, thesis-pid 10.1 / 38.3, thesis-ga-pid 14.6 / 61.6, thesis-pi
//! 2.74 / 3.23, parapose-ff 1.34 / 0.97, parapose-cascade 0.022 / 0.031. The thesis PIDs close
//! on the 29 Hz tracker's pose 35 ms late, as on the thesis robot (where they diverge with
//! the tracker); the cascade keeps the tracker out of the joint loop.

use parapose_core::actuator::{MotorModel, Transmission};
use parapose_core::control::{
    controller_preset, model_based_preset, CONTROLLER_PRESET_NAMES, MODEL_BASED_PRESET_NAMES,
};
use parapose_core::estimator::preset_estimator;
use parapose_core::legs::ParallelRobot;
use parapose_core::model_ups::{UpsModel, UpsSpec};
use parapose_core::presets::{linuxcnc_hexapod_spec, thesis_spec};
use parapose_core::sim::{
    simulate, PlantActuators, PoseFeedback, RunSummary, SimConfig, SimError, SimSetup, TrackerParams,
};
use parapose_core::RobotModel;

const DT: f64 = 1e-3;

/// The circle of §3b at `t_s`: x = 50 sin(t/2) mm, y = 50 cos(t/2) mm, z = 508 + 25 sin(t/2) mm,
/// α = β = γ = 0.035 sin(t/2) rad.
fn circle(t_s: f64) -> [f64; 6] {
    let (s, c) = (t_s / 2.0).sin_cos();
    [0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s]
}

/// The nominal spec with fixed, seeded-looking joint errors (up to ±0.8 mm per coordinate) and
/// strut offsets (up to ±0.4 mm): an as-built robot the model does not know.
fn as_built_spec() -> UpsSpec {
    let mut spec = linuxcnc_hexapod_spec();
    let errors_mm = [0.42, -0.31, 0.77, -0.58, 0.12, -0.66, 0.25, 0.49, -0.18, 0.61, -0.44, 0.08];
    for (i, leg) in spec.legs.iter_mut().enumerate() {
        for axis in 0..3 {
            leg.base_joint_m[axis] += errors_mm[(2 * i + axis) % 12] * 1e-3;
            leg.platform_joint_m[axis] += errors_mm[(2 * i + axis + 5) % 12] * 1e-3;
        }
        leg.strut_offset_m = errors_mm[(i + 3) % 12] * 0.5e-3;
    }
    spec
}

fn ups(spec: &UpsSpec) -> ParallelRobot {
    ParallelRobot::Ups(UpsModel::new(spec).unwrap())
}

fn setup(controller: &str, duration_s: f64) -> SimSetup {
    let nominal = MotorModel::nominal_nonlinear();
    let steps = (duration_s / DT).round() as usize;
    let mut actuators = PlantActuators::spread(nominal, 0.03, 7);
    actuators.transmission = Transmission::screw(0.040).unwrap();
    let spec =
        controller_preset(controller).or_else(|| model_based_preset(controller, [nominal; 6])).unwrap();
    SimSetup {
        plant: ups(&as_built_spec()),
        model: ups(&linuxcnc_hexapod_spec()),
        setpoints: (0..=steps).map(|k| circle(k as f64 * DT)).collect(),
        controller: spec,
        actuators,
        config: SimConfig {
            feedback: PoseFeedback::Tracker(TrackerParams::THESIS),
            estimator: preset_estimator(controller),
            ..SimConfig::default()
        },
    }
}

/// Largest steady-state error of the position axes (mm) and of the angle axes (mrad).
fn steady_state(summary: &RunSummary) -> (f64, f64) {
    let axes = &summary.metrics.axes;
    let position = axes[..3].iter().map(|a| a.steady_state).fold(0.0, f64::max) * 1e3;
    let angle = axes[3..].iter().map(|a| a.steady_state).fold(0.0, f64::max) * 1e3;
    (position, angle)
}

#[test]
fn every_controller_preset_runs_the_circle_on_the_strut_twin() {
    for name in CONTROLLER_PRESET_NAMES.iter().chain(&MODEL_BASED_PRESET_NAMES) {
        let (summary, signals) = simulate(setup(name, 3.0)).unwrap();
        assert!(summary.status.is_completed(), "{name}: {}", summary.status);
        // Joint values are strut lengths, m: about 0.7556 m at home, within the stroke.
        assert!(signals.joint_angles_rad.iter().flatten().all(|q| (0.6..0.9).contains(q)), "{name}");
    }
}

#[test]
fn the_cascade_holds_the_strut_twin_on_the_circle() {
    let (summary, _) = simulate(setup("parapose-cascade", 6.0)).unwrap();
    assert!(summary.status.is_completed(), "{}", summary.status);
    let (position_mm, angle_mrad) = steady_state(&summary);
    println!("parapose-cascade, 6 s: steady state {position_mm:.4} mm, {angle_mrad:.4} mrad");
    // Measured 0.030 mm and 0.037 mrad over 6 s (0.022 mm and 0.031 mrad over the full 20 s, the
    // ignored test below; issue 14's target: 0.02 mm, 0.1 mrad). The controller works on the
    // motor shafts (`ControlStep::with_transmission`): without, its nonlinear motor model saw
    // strut speeds (m/s) as shaft speeds (rad/s) and the cascade held only 0.56 mm, 0.89 mrad.
    assert!(position_mm < 0.05 && angle_mrad < 0.1, "{position_mm} mm, {angle_mrad} mrad");
}

#[test]
fn a_model_of_the_other_kind_is_refused_before_the_run() {
    let mut setup = setup("thesis-pid", 0.1);
    setup.model = RobotModel::new(&thesis_spec()).unwrap().into();
    let error = simulate(setup).unwrap_err();
    assert!(matches!(error, SimError::MixedLegKinds { .. }), "{error}");
    assert_eq!(error.code(), "mixed_leg_kinds");
    assert!(error.to_string().contains("plant is a ups robot and the model a rss robot"), "{error}");
}

#[test]
fn a_circle_past_the_stroke_is_refused_naming_the_leg_and_the_sample() {
    let mut setup = setup("thesis-pid", 0.2);
    setup.setpoints[150][2] += 0.2; // 200 mm higher: the struts pass the 905.56 mm end of stroke
    let error = simulate(setup).unwrap_err();
    assert_eq!((error.code(), error.sample()), ("infeasible_setpoint", Some(150)), "{error}");
    assert!(error.to_string().contains("m, outside its stroke"), "{error}");
}

#[test]
#[ignore = "prints the figures; run with --release -- --ignored --nocapture"]
fn print_circle_figures() {
    println!("linuxcnc-hexapod-circle (20 s; as-built plant, nominal model, screw 40 mm/rev, C-Track)");
    for name in CONTROLLER_PRESET_NAMES.iter().chain(&MODEL_BASED_PRESET_NAMES) {
        let (summary, _) = simulate(setup(name, 20.0)).unwrap();
        let (position_mm, angle_mrad) = steady_state(&summary);
        println!("  {name:<17} steady state {position_mm:.4} mm {angle_mrad:.4} mrad | {}", summary.status);
    }
}
