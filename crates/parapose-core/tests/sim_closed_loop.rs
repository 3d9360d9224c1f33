//! Closed-loop tests of the simulator on the thesis's chapter-4 scenarios, with explicit
//! tolerances. Durations are shortened where the property does not need 10 s, so the tests stay
//! fast in debug builds (the workspace's dev profile has opt-level 1).
//!
//! `cargo test --release -p parapose-core --test sim_closed_loop -- --ignored --nocapture`
//! prints the figures beside the thesis's tables 4.2 and 4.5.
#![allow(clippy::needless_range_loop)] // per-axis loops read as the tables do

use parapose_core::actuator::MotorModel;
use parapose_core::control::{controller_preset, ControllerSpec, PidGains, PidSpec};
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{
    simulate, simulate_batch, thesis_disturbance, Divergence, MeasurementNoise, MotorSource, PlantActuators,
    PoseFeedback, RunStatus, RunSummary, Signals, SimConfig, SimError, SimSetup, Simulation, StatusCode,
    TrackerParams, Variant,
};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;

const DT: f64 = 1e-3;

fn robot() -> RobotModel {
    RobotModel::new(&thesis_spec()).unwrap()
}

fn setpoints(trajectory: ThesisTrajectory, duration_s: f64) -> Vec<[f64; 6]> {
    let steps = (duration_s / DT).round() as usize;
    (0..=steps).map(|k| trajectory.pose_at(k as f64 * DT).to_array()).collect()
}

/// Linear motors, no spread (chapter 4.1), or nonlinear motors spread 3 % seed 7 (chapter 4.2).
fn setup(trajectory: ThesisTrajectory, controller: &str, duration_s: f64) -> SimSetup {
    let actuators = match trajectory {
        ThesisTrajectory::Linear => PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 7),
        _ => PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 7),
    };
    SimSetup {
        plant: robot().into(),
        model: robot().into(),
        setpoints: setpoints(trajectory, duration_s),
        controller: controller_preset(controller).unwrap(),
        actuators,
        config: SimConfig::default(),
    }
}

fn mm(v: f64) -> f64 {
    v * 1e3
}

fn print_row(name: &str, summary: &RunSummary) {
    let m = &summary.metrics.axes;
    println!(
        "  {name:<14} ss x {:.4} y {:.4} z {:.4} mm | a {:.4} b {:.4} g {:.4} deg | nITAE x {:.4} y {:.4} z {:.4} mm | lag x {:.4} s | {}",
        mm(m[0].steady_state),
        mm(m[1].steady_state),
        mm(m[2].steady_state),
        m[3].steady_state.to_degrees(),
        m[4].steady_state.to_degrees(),
        m[5].steady_state.to_degrees(),
        mm(m[0].nitae),
        mm(m[1].nitae),
        mm(m[2].nitae),
        m[0].lag_s,
        summary.status
    );
}

#[test]
#[ignore = "prints the figures; run with --release -- --ignored --nocapture"]
fn print_thesis_figures() {
    println!("thesis-linear (linear motors, ideal feedback, 10 s); table 4.2: open loop 0.5 / 0.6 / 0.1 mm, thesis-pid 0.032 / 0.032 / 0 mm");
    for controller in ["open-loop", "thesis-pid", "thesis-ga-pid"] {
        let (summary, _) = simulate(setup(ThesisTrajectory::Linear, controller, 10.0)).unwrap();
        print_row(controller, &summary);
    }
    println!("thesis-nonlinear (nonlinear motors, spread 3 %, ideal feedback, 10 s); table 4.5 (thesis-ga-pid): 0.6 / 0.4 / 0.2 mm, 0.112 / 0.089 / 0.196 deg");
    for controller in ["open-loop", "thesis-pid", "thesis-ga-pid"] {
        let (summary, _) = simulate(setup(ThesisTrajectory::Nonlinear, controller, 10.0)).unwrap();
        print_row(controller, &summary);
    }
    let mut unbounded = setup(ThesisTrajectory::Nonlinear, "thesis-pid", 10.0);
    unbounded.config.stop.max_joint_setpoint_rad = 100.0;
    let (summary, signals) = simulate(unbounded).unwrap();
    print_row("thesis-pid*", &summary);
    let peak = signals.joint_setpoints_rad.iter().flatten().fold(0.0_f64, |a, b| a.max(b.abs()));
    println!("  (* without the ±π bound on the joint setpoints; peak |setpoint| {peak:.2} rad)");
    // Speed: best of 5 single runs; 64 variants (GA-PID gains ± 20 %) one after the other and as a
    // batch on rayon's pool.
    let simulation = Simulation::new(setup(ThesisTrajectory::Nonlinear, "thesis-ga-pid", 10.0)).unwrap();
    let mut single = f64::INFINITY;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        let summary = simulation.run(None).unwrap();
        single = single.min(start.elapsed().as_secs_f64());
        assert!(summary.status.is_completed());
    }
    let variants: Vec<Variant> = (0..64)
        .map(|i| {
            let f = 0.8 + 0.4 * i as f64 / 63.0;
            let gains = PidGains { kp: 7.627 * f, ki: 7.692 / f, kd: 2.561 * f };
            Variant { controller: Some(ControllerSpec::Pid(PidSpec::new(gains))), ..Variant::default() }
        })
        .collect();
    let start = std::time::Instant::now();
    let sequential: Vec<_> = variants.iter().map(|v| simulation.run_variant(v, None).unwrap()).collect();
    let sequential_s = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let results = simulate_batch(&simulation, &variants);
    let batch_s = start.elapsed().as_secs_f64();
    let completed = results.iter().filter(|r| r.as_ref().unwrap().status.is_completed()).count();
    assert_eq!(
        format!("{sequential:?}"),
        format!("{:?}", results.into_iter().map(|r| r.unwrap()).collect::<Vec<_>>())
    );
    println!(
        "speed: one 10 s thesis-nonlinear run at 1 kHz: {:.1} ms ({:.0}x real time); 64 variants: {:.0} ms one \
         after the other, {:.0} ms as a batch on {} threads ({:.2}x; {completed} completed)",
        single * 1e3,
        10.0 / single,
        sequential_s * 1e3,
        batch_s * 1e3,
        rayon::current_num_threads(),
        sequential_s / batch_s,
    );
}

/// The thesis's figures, to compare with: table 5.9 (normalised ITAE, simulation, mm) and the lag
/// of §4.1 (open loop, linear model: "a time delay of 0.11 sec").
const TABLE_5_9_OPEN_LOOP_NITAE_MM: [f64; 3] = [0.5030, 0.476, 0.0436];
const THESIS_OPEN_LOOP_LAG_S: f64 = 0.11;

fn all_finite(signals: &Signals) -> bool {
    let rows = [
        &signals.pose_setpoint,
        &signals.pose_true,
        &signals.pose_estimate,
        &signals.joint_setpoints_rad,
        &signals.joint_angles_rad,
        &signals.joint_measured_rad,
        &signals.voltages_v,
    ];
    signals.time_s.iter().all(|v| v.is_finite())
        && rows.iter().all(|r| r.iter().flatten().all(|v| v.is_finite()))
}

#[test]
fn open_loop_on_the_linear_model_lags_as_in_the_thesis() {
    let (summary, signals) = simulate(setup(ThesisTrajectory::Linear, "open-loop", 10.0)).unwrap();
    assert!(summary.status.is_completed());
    assert_eq!((summary.samples_run, signals.len()), (10_001, 10_001));
    let m = &summary.metrics.axes;
    // Measured: lag 0.109 s on x and y; nITAE 0.500 / 0.473 / 0.041 mm (table 5.9: 0.503 /
    // 0.476 / 0.0436); steady-state error 1.53 / 1.53 / 0.085 mm (the thesis prints 0.5 / 0.6 /
    // 0.1 mm in table 4.2, which its own nITAE, ≈ half the mean error, contradicts for x and y).
    for axis in 0..2 {
        assert!((m[axis].lag_s - THESIS_OPEN_LOOP_LAG_S).abs() < 0.015, "{:?}", m[axis]);
    }
    for (axis, thesis_mm) in TABLE_5_9_OPEN_LOOP_NITAE_MM.iter().enumerate() {
        assert!((mm(m[axis].nitae) / thesis_mm - 1.0).abs() < 0.08, "axis {axis}: {:?}", m[axis]);
    }
    // A lag error: 7 mm at 2 rad/s delayed by τ gives |e| ≤ 2 · 7 mm · sin(τ) ≈ 1.5 mm.
    let expected = 2.0 * 7.0 * (m[0].lag_s).sin();
    assert!((mm(m[0].steady_state) - expected).abs() < 0.1, "{:?} vs {expected}", m[0]);
    // The ramp z has no lag by correlation (a straight line), the angles do.
    assert!(m[2].lag_s.is_nan());
    assert!((0.08..0.14).contains(&m[5].lag_s), "{:?}", m[5]);
    // Ideal feedback: the estimate is the true pose.
    assert_eq!(signals.pose_estimate, signals.pose_true);
    assert_eq!(summary.metrics.axes[0].itae, summary.metrics_measured.axes[0].itae);
    assert!(all_finite(&signals));
    assert_eq!(summary.tracker, None);
}

#[test]
fn thesis_pid_on_the_linear_model_removes_most_of_the_error() {
    let (open, _) = simulate(setup(ThesisTrajectory::Linear, "open-loop", 10.0)).unwrap();
    let (pid, _) = simulate(setup(ThesisTrajectory::Linear, "thesis-pid", 10.0)).unwrap();
    assert!(pid.status.is_completed());
    // Measured 0.030 / 0.031 / 0.004 mm; table 4.2: 0.032 / 0.032 / 0 mm.
    for axis in 0..3 {
        let ss = pid.metrics.axes[axis].steady_state;
        assert!(mm(ss) < [0.036, 0.036, 0.01][axis], "axis {axis}: {ss}");
        assert!(ss < open.metrics.axes[axis].steady_state / 15.0, "axis {axis}");
    }
    for axis in 3..6 {
        assert!(pid.metrics.axes[axis].steady_state < open.metrics.axes[axis].steady_state / 15.0);
    }
}

#[test]
fn ga_pid_on_the_nonlinear_model_reduces_the_open_loop_error() {
    let (open, _) = simulate(setup(ThesisTrajectory::Nonlinear, "open-loop", 10.0)).unwrap();
    let (ga, _) = simulate(setup(ThesisTrajectory::Nonlinear, "thesis-ga-pid", 10.0)).unwrap();
    assert!(open.status.is_completed() && ga.status.is_completed(), "{} / {}", open.status, ga.status);
    // Measured (spread 3 %, seed 7): open loop 5.07 / 5.33 / 0.26 mm, 0.36 / 0.28 / 0.85°;
    // thesis-ga-pid 0.90 / 1.00 / 0.13 mm, 0.113 / 0.082 / 0.144° (table 4.5: 0.6 / 0.4 / 0.2 mm,
    // 0.112 / 0.089 / 0.196°).
    const TABLE_4_5: [f64; 6] = [0.6e-3, 0.4e-3, 0.2e-3, 0.112, 0.089, 0.196];
    for axis in 0..6 {
        let (o, g) = (open.metrics.axes[axis].steady_state, ga.metrics.axes[axis].steady_state);
        assert!(g < o / 1.8, "axis {axis}: {g} vs open loop {o}");
        let thesis = if axis < 3 { TABLE_4_5[axis] } else { TABLE_4_5[axis].to_radians() };
        assert!(g < 2.6 * thesis && g > thesis / 4.0, "axis {axis}: {g} vs table 4.5 {thesis}");
    }
    assert!(mm(open.metrics.axes[0].steady_state) > 3.0, "millimetres of lag error in open loop");
}

#[test]
fn unstable_gains_stop_with_diverged_at_a_finite_sample() {
    let mut s = setup(ThesisTrajectory::Linear, "thesis-pid", 2.0);
    s.controller = ControllerSpec::Pid(PidSpec::new(PidGains { kp: 1e4, ki: 100.0, kd: 0.2 }));
    let (summary, signals) = simulate(s).unwrap();
    let RunStatus::Diverged { sample, reason } = summary.status else {
        panic!("{}", summary.status);
    };
    // The correction runs away at once (`Kp e` with e = θ_ff' dt ≈ 0.3 mrad is already ~3 rad at
    // the first update, measured: sample 1) while the saturated servos would keep the true
    // angles bounded; the command leaves ±π.
    assert!((1..200).contains(&sample), "{sample}");
    assert!(matches!(reason, Divergence::JointSetpoint { value, .. } if value.abs() > std::f64::consts::PI));
    assert_eq!(summary.status.code(), StatusCode::Diverged);
    assert_eq!(summary.status.detail(), "joint_setpoint");
    assert_eq!((summary.samples_run, signals.len()), (sample, sample));
    assert!(all_finite(&signals));
    let m = summary.metrics.axes[0];
    assert!(m.max_abs.is_finite() && m.steady_state.is_nan(), "{m:?}");
    assert_eq!(m.itae.is_finite(), sample >= 2, "integrals need two samples");
    assert!(summary.status.to_string().contains(&format!("sample {sample}")));
}

#[test]
fn a_tiny_pose_error_bound_stops_with_pose_error_and_fk_stays_verified() {
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 1.0);
    s.config.stop.max_position_error_m = 1e-4;
    let (summary, signals) = simulate(s).unwrap();
    let RunStatus::Diverged { sample, reason: Divergence::PoseError { axis, error } } = summary.status else {
        panic!("{}", summary.status);
    };
    assert!(axis < 3 && error.abs() > 1e-4 && sample > 0 && signals.len() == sample);
    assert!(summary.max_fk_iterations <= 2, "warm-started FK: {}", summary.max_fk_iterations);
}

#[test]
fn an_infeasible_trajectory_is_refused_naming_sample_and_leg() {
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 0.1);
    s.setpoints[37][2] = 0.4; // 40 cm up: no leg reaches it
    let error = Simulation::new(s.clone()).unwrap_err();
    assert!(matches!(error, SimError::InfeasibleSetpoint { sample: 37, leg: 0, .. }), "{error}");
    assert_eq!((error.code(), error.sample(), error.leg()), ("infeasible_setpoint", Some(37), Some(0)));
    assert!(error.to_string().contains("sample 37") && error.to_string().contains("leg 1"), "{error}");
    s.setpoints[37][2] = f64::NAN;
    assert!(matches!(
        Simulation::new(s.clone()).unwrap_err(),
        SimError::NonFiniteSetpoint { sample: 37, axis: 2, .. }
    ));
    s.setpoints.truncate(1);
    assert_eq!(Simulation::new(s.clone()).unwrap_err().code(), "trajectory_too_short");
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 0.1);
    s.config.dt_s = 0.0;
    assert!(matches!(Simulation::new(s).unwrap_err(), SimError::InvalidParameter { name: "dt_s", .. }));
}

#[test]
fn recording_buffers_must_have_one_row_per_sample() {
    let simulation = Simulation::new(setup(ThesisTrajectory::Linear, "open-loop", 0.1)).unwrap();
    let mut signals = Signals::zeros(simulation.samples() - 1);
    let error = simulation.run(Some(&mut signals.view_mut())).unwrap_err();
    assert_eq!(error, SimError::BufferLength { buffer: "time_s", expected: 101, found: 100 });
}

/// 8 variants: gains, a filtered PI, other motor models (one set of six given explicitly), a seed.
fn variants() -> Vec<Variant> {
    let pid = |kp, ki, kd| Some(ControllerSpec::Pid(PidSpec::new(PidGains { kp, ki, kd })));
    let mut linear = parapose_core::actuator::LinearMotorParams::NOMINAL;
    linear.b *= 1.1;
    vec![
        Variant::default(),
        Variant { controller: pid(12.0, 100.0, 0.2), ..Variant::default() },
        Variant { controller: pid(7.627, 7.692, 2.561), ..Variant::default() },
        Variant { controller: controller_preset("thesis-pi"), ..Variant::default() },
        Variant { controller: pid(1e4, 0.0, 0.0), ..Variant::default() },
        Variant {
            actuators: Some(PlantActuators::spread(MotorModel::nominal_linear(), 0.05, 99)),
            ..Variant::default()
        },
        Variant {
            actuators: Some(PlantActuators {
                motors: MotorSource::PerActuator([MotorModel::Linear(linear); 6]),
                ..PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 0)
            }),
            controller: pid(2.0, 5.0, 0.0),
            ..Variant::default()
        },
        Variant { seed: Some(1234), ..Variant::default() },
    ]
}

fn noisy_tracked_setup(duration_s: f64) -> SimSetup {
    let mut s = setup(ThesisTrajectory::Linear, "thesis-pi", duration_s);
    s.config.feedback =
        PoseFeedback::Tracker(TrackerParams { dropout_probability: 0.1, ..TrackerParams::THESIS });
    s.config.measurement_noise = MeasurementNoise { position_sigma_m: 1e-5, angle_sigma_rad: 1e-5 };
    s.actuators.sensor =
        parapose_core::actuator::SensorParams { quantisation_step_rad: 1.5e-3, noise_sigma_rad: 1e-3 };
    s.config.disturbances = thesis_disturbance();
    s
}

#[test]
fn a_batch_of_8_equals_8_single_runs_bit_for_bit() {
    let simulation = Simulation::new(noisy_tracked_setup(2.0)).unwrap();
    let variants = variants();
    let batch = simulate_batch(&simulation, &variants);
    assert_eq!(batch.len(), 8);
    let mut statuses = Vec::new();
    for (variant, result) in variants.iter().zip(&batch) {
        let single = simulation.run_variant(variant, None).unwrap();
        // Debug prints every f64 as its shortest round-trip form, so equal text is equal bits
        // (and NaN lags compare equal).
        assert_eq!(format!("{single:?}"), format!("{:?}", result.as_ref().unwrap()));
        statuses.push(single.status.code());
    }
    // Behind the 29 Hz tracker (52 ms mean delay) the chapter-4 PIDs diverge, as the thesis found
    // for any derivative gain in its experiment (§5.3); the thesis's PI copes.
    assert_eq!(
        statuses,
        [
            StatusCode::Completed,
            StatusCode::Diverged,
            StatusCode::Diverged,
            StatusCode::Completed,
            StatusCode::Diverged,
            StatusCode::Completed,
            StatusCode::Completed,
            StatusCode::Completed
        ]
    );
    // A refused variant gives its error, the others still run.
    let mut bad = variants.clone();
    bad[2].controller = Some(ControllerSpec::Pid(PidSpec::new(PidGains { kp: -1.0, ki: 0.0, kd: 0.0 })));
    let results = simulate_batch(&simulation, &bad);
    assert_eq!(results[2].as_ref().unwrap_err().code(), "invalid_controller");
    assert_eq!(format!("{:?}", results[3]), format!("{:?}", batch[3]));
}

#[test]
fn the_same_seeds_give_the_same_run_and_others_differ() {
    let run = |seed: u64, actuator_seed: u64| {
        let mut s = noisy_tracked_setup(1.0);
        s.config.seed = seed;
        s.actuators.seed = actuator_seed;
        simulate(s).unwrap()
    };
    let (a, signals_a) = run(5, 6);
    let (b, signals_b) = run(5, 6);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(signals_a, signals_b);
    let (_, signals_c) = run(6, 6);
    assert_ne!(
        signals_a.pose_estimate, signals_c.pose_estimate,
        "tracker and measurement noise follow the seed"
    );
    assert_eq!(signals_a.time_s, signals_c.time_s);
    let (_, signals_d) = run(5, 7);
    assert_ne!(
        signals_a.joint_measured_rad, signals_d.joint_measured_rad,
        "sensor noise follows the actuator seed"
    );
    assert!(all_finite(&signals_a));
}

#[test]
fn the_tracker_in_the_loop_delivers_interpolated_quantised_samples_on_time() {
    let mut s = setup(ThesisTrajectory::Linear, "thesis-pi", 3.0);
    let params = TrackerParams { position_sigma_m: 0.0, angle_sigma_rad: 0.0, ..TrackerParams::THESIS };
    s.config.feedback = PoseFeedback::Tracker(params);
    let (summary, signals) = simulate(s).unwrap();
    assert!(summary.status.is_completed(), "{}", summary.status);
    let stats = summary.tracker.unwrap();
    // Captures at j/29 s for j = 0 … 87 (87/29 = 3 s), delivered 35 ms later: those captured by
    // 2.965 s (j ≤ 85), 86.
    assert_eq!((stats.captured, stats.dropped, stats.delivered), (88, 0, 86));
    let mut checked = 0;
    for k in 200..signals.len() {
        let t = signals.time_s[k];
        let j = ((t - 0.035) * 29.0 + 1e-9).floor();
        let capture = j / 29.0;
        // The true pose at the capture instant, linearly interpolated between the samples.
        let i = (capture / DT).floor() as usize;
        let w = (capture - i as f64 * DT) / DT;
        for axis in 0..6 {
            let (p0, p1) = (signals.pose_true[i][axis], signals.pose_true[(i + 1).min(k)][axis]);
            let expected = p0 + w * (p1 - p0);
            let got = signals.pose_estimate[k][axis];
            assert!((got - expected).abs() <= 0.5e-7 + 1e-12, "k {k} axis {axis}: {got} vs {expected}");
            let steps = got / 1e-7;
            assert!((steps - steps.round()).abs() < 1e-6, "k {k} axis {axis}: {got} not on the 1e-7 grid");
        }
        checked += 1;
    }
    assert!(checked > 2700);
    // The estimate lags the true pose by the latency plus half a period on average: 52 ms.
    let lag = summary.metrics_measured.axes[0].lag_s - summary.metrics.axes[0].lag_s;
    assert!((lag - (0.035 + 0.5 / 29.0)).abs() < 0.005, "{lag}");
}

#[test]
fn measurement_noise_has_the_thesis_variance() {
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 4.0);
    s.config.measurement_noise = MeasurementNoise::thesis();
    let (noisy, signals) = simulate(s).unwrap();
    let (clean, _) = simulate(setup(ThesisTrajectory::Linear, "open-loop", 4.0)).unwrap();
    // σ = √0.5 mm and √0.5 mrad; the σ estimated from 4001 samples is within 1.1 % (1 σ).
    let n = signals.len() as f64;
    for axis in 0..6 {
        let sum_sq: f64 = signals
            .pose_estimate
            .iter()
            .zip(&signals.pose_true)
            .map(|(e, t)| (e[axis] - t[axis]).powi(2))
            .sum();
        let sigma = (sum_sq / n).sqrt();
        assert!((sigma / 0.5e-6f64.sqrt() - 1.0).abs() < 0.04, "axis {axis}: {sigma}");
        // Open loop ignores the estimate: the true pose is that of the noiseless run.
        assert_eq!(noisy.metrics.axes[axis].rms, clean.metrics.axes[axis].rms);
    }
}

#[test]
fn the_disturbance_steps_the_true_pose_and_pid_rejects_it() {
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 10.0);
    s.config.disturbances = thesis_disturbance();
    let (_, open) = simulate(s.clone()).unwrap();
    let (_, clean) = simulate(setup(ThesisTrajectory::Linear, "open-loop", 10.0)).unwrap();
    for (k, offset) in [(5999, 0.0), (6000, 2e-3), (7999, 2e-3), (8000, 4e-3), (10_000, 4e-3)] {
        for axis in 0..3 {
            let d = open.pose_true[k][axis] - clean.pose_true[k][axis];
            assert!((d - offset).abs() < 1e-12, "k {k} axis {axis}: {d}");
        }
        assert_eq!(open.pose_true[k][3], clean.pose_true[k][3], "angles are not disturbed");
    }
    s.controller = controller_preset("thesis-pid").unwrap();
    let (summary, pid) = simulate(s).unwrap();
    assert!(summary.status.is_completed());
    // 0.5 s after each step the PID is back within 0.2 mm (measured 0.03 mm).
    for k in [6500, 8500] {
        for axis in 0..3 {
            let e = pid.pose_setpoint[k][axis] - pid.pose_true[k][axis];
            assert!(e.abs() < 2e-4, "k {k} axis {axis}: {e}");
        }
    }
}

#[test]
fn an_as_built_plant_differs_from_the_model_and_feedback_corrects_it() {
    // The C-Track link lengths of issue 3 (tables 5.1–5.4) on the plant; the model is `thesis`.
    let l_at = [166.861, 162.066, 165.651, 163.263, 165.105, 159.396];
    let l_bt = [37.530, 39.240, 39.230, 38.037, 38.509, 38.509];
    let l_z = [40.952, 39.836, 39.372, 38.903, 39.016, 39.62];
    let mut spec = thesis_spec();
    for (i, leg) in spec.legs.iter_mut().enumerate() {
        leg.l_at_m = l_at[i] / 1000.0;
        leg.l_bt_m = l_bt[i] / 1000.0;
        leg.l_z_m = l_z[i] / 1000.0;
    }
    let as_built = RobotModel::new(&spec).unwrap();
    let run = |controller: &str| {
        let mut s = setup(ThesisTrajectory::Linear, controller, 4.0);
        s.plant = as_built.clone().into();
        simulate(s).unwrap().0
    };
    let (open, pid) = (run("open-loop"), run("thesis-pid"));
    let (nominal_open, _) = simulate(setup(ThesisTrajectory::Linear, "open-loop", 4.0)).unwrap();
    assert!(open.status.is_completed() && pid.status.is_completed());
    // Open loop on the wrong model adds a geometric error to the lag error (measured steady
    // state y 2.98 mm vs 1.52 mm on the nominal plant, z 0.24 vs 0.085 mm); the feedback sees the
    // true pose and removes both (measured 0.028 / 0.032 / 0.001 mm).
    let (o, n) = (&open.metrics.axes, &nominal_open.metrics.axes);
    assert!(o[1].steady_state > 1.5 * n[1].steady_state && o[2].steady_state > 2.0 * n[2].steady_state);
    for axis in 0..3 {
        assert!(mm(pid.metrics.axes[axis].steady_state) < 0.05, "axis {axis}: {:?}", pid.metrics.axes[axis]);
    }
}

#[test]
fn impossible_initial_angles_stop_at_sample_0() {
    // Cranks 170° out (the FK test's impossible angles): beyond the limits + margin, or, with a
    // wide margin, no platform pose closes the loops.
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 0.5);
    s.config.initial_joint_angles_rad = Some([2.96, -2.96, 2.96, -2.96, 2.96, -2.96]);
    let (summary, signals) = simulate(s.clone()).unwrap();
    assert!(matches!(
        summary.status,
        RunStatus::Diverged { sample: 0, reason: Divergence::JointAngle { joint: 0, .. } }
    ));
    assert!(signals.is_empty());
    s.config.stop.joint_limit_margin_rad = 2.0;
    let (summary, signals) = simulate(s).unwrap();
    assert!(matches!(summary.status, RunStatus::FkFailed { sample: 0, .. }), "{}", summary.status);
    assert_eq!(summary.status.code(), StatusCode::FkFailed);
    assert!(signals.is_empty() && summary.samples_run == 0);
    assert!(summary.metrics.to_rows().iter().flatten().all(|v| v.is_nan()), "no sample, no metric");
}

#[test]
fn an_actuator_that_cannot_be_integrated_stops_with_an_actuator_fault() {
    // L = 1e-300 H: the electrical pole is far beyond RK4's stability at 1 kHz. At sample 0 the
    // servo's voltage is 0 (the actuators rest at the first setpoint), so the first step with a
    // voltage, from sample 1, overflows, and the actuator refuses it.
    let mut linear = parapose_core::actuator::LinearMotorParams::NOMINAL;
    linear.l = 1e-300;
    let mut s = setup(ThesisTrajectory::Linear, "open-loop", 0.5);
    s.actuators.motors = MotorSource::Spread { nominal: MotorModel::Linear(linear), fraction: 0.0 };
    let (summary, signals) = simulate(s).unwrap();
    let RunStatus::ActuatorFault { sample, fault } = summary.status else {
        panic!("{}", summary.status);
    };
    assert_eq!((sample, fault.code(), fault.actuator()), (1, "non_finite_state", Some(0)));
    assert_eq!(summary.status.detail(), "non_finite_state");
    assert!(signals.len() == 1 && all_finite(&signals));
}
