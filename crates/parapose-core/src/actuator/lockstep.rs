//! Up to [`LANES`] (16) nonlinear candidate motors of one identification integrated in lock-step: one
//! RK4 step of eq. 3.21–3.22 for all of them per instruction stream, the Stribeck `exp(−K4 |ω|)`
//! vectorised ([`exp_lanes`]), the PD servo of each candidate updated beside it. The batch
//! ([`super::batch_response`]; the inputs in [`super::candidate`]) runs a population as chunks of [`LANES`] consecutive candidates; the
//! valid nonlinear ones of a chunk become a [`LaneSet`], every other candidate (linear, refused) takes
//! the single-candidate path.
//!
//! **Agreement with the single response** ([`super::response`]): every operation is the single
//! path's, in its order, lane by lane, except `exp` and `tanh`, which are within
//! [`super::lane_exp::EXP_MAX_ULP`] and [`super::lane_exp::TANH_MAX_ULP`] ulp of libm's; the tests hold responses and error norms to 1e-12 relative of the single path's.
//! `sgn(ω) ≈ tanh(ω/ε)` is `±1` in every lane almost always (`|ω| ≥ 22 ε`, see
//! [`super::smooth_sign`]), a vector `copysign`; when some lane is in the smoothing band, `tanh` of
//! every lane is vectorised too ([`tanh_lanes`], within a few ulp of libm's). A lane depends only on its own candidate: the result of a candidate is the
//! same bits whichever other candidates share its chunk.
//!
//! **Dispatch**: the kernel is compiled for AVX-512F, for AVX2 + FMA and for the baseline, and the
//! widest the CPU has is chosen at run time (`is_x86_feature_detected!`); all give the same bits
//! (no contraction into fused multiply-adds).
//!
//! A lane whose state stops being finite at the start of a sample, or whose servo overflows, is
//! stopped there with the single path's error (`Diverged { index }`, `NonFiniteInput` of the
//! setpoint) and parked at rest so that it does not slow its neighbours.

// The kernel's loops run over a lane index into several arrays at once: the form the compiler
// vectorises across the lanes.
#![allow(clippy::needless_range_loop)]

use super::candidate::{Candidate, Experiment, InputKind};
use super::error::ActuatorError;
use super::lane_exp::{exp_lanes, tanh_lanes};
use super::motor::MotorModel;
use super::nonlinear::TANH_SATURATION;
use super::servo::Servo;

/// Candidates of a chunk of the batch, the width of the wide kernel: two AVX-512 registers (four
/// AVX2 ones) a value, so that independent chains hide the latency of the Horner steps and of the
/// RK4 stages.
pub(crate) const CHUNK: usize = 16;

/// The narrow kernel's width, for a chunk with few lock-step candidates (a lane costs the same
/// whether a candidate is in it or not); one or two candidates run one lane each.
const NARROW: usize = 4;

/// The lock-step candidates of one chunk, in the wide or the narrow kernel: the same bits either
/// way (each lane's operations are the same), so a candidate's result does not depend on how
/// many neighbours share its chunk.
pub(crate) enum ChunkLanes {
    Wide(Box<LaneSet<CHUNK>>),
    Narrow(Box<LaneSet<NARROW>>),
    /// One or two candidates, each in a kernel of one lane, and their chunk positions.
    Single(Vec<LaneSet<1>>, Vec<usize>),
}

impl ChunkLanes {
    /// The lock-step candidates of `chunk` (at most [`CHUNK`]; see [`LaneSet::gather`]).
    pub(crate) fn gather(chunk: &[Candidate], experiment: &Experiment<'_>) -> Option<Self> {
        let wide = LaneSet::<CHUNK>::gather(chunk, experiment)?;
        if wide.count > NARROW {
            return Some(Self::Wide(Box::new(wide)));
        }
        let members = wide.members();
        let narrow: Vec<Candidate> = members.iter().map(|&position| chunk[position]).collect();
        if members.len() <= 2 {
            let singles = narrow.chunks(1).filter_map(|one| LaneSet::<1>::gather(one, experiment)).collect();
            return Some(Self::Single(singles, members.to_vec()));
        }
        let mut set = LaneSet::<NARROW>::gather(&narrow, experiment)?;
        set.members[..members.len()].copy_from_slice(members);
        Some(Self::Narrow(Box::new(set)))
    }

    /// The chunk positions of the candidates in the lanes, lane order.
    pub(crate) fn members(&self) -> &[usize] {
        match self {
            Self::Wide(set) => set.members(),
            Self::Narrow(set) => set.members(),
            Self::Single(_, members) => members,
        }
    }

    /// [`LaneSet::run`]: `observe(k, lane, θ)` gets the angle `θ(t_k)` (rad) of each member's lane
    /// (lane order, as [`ChunkLanes::members`]); the outcomes are per member, lane order.
    pub(crate) fn run(
        &self,
        experiment: &Experiment<'_>,
        mut observe: impl FnMut(usize, usize, f64),
    ) -> [Option<ActuatorError>; CHUNK] {
        let mut outcomes = [None; CHUNK];
        match self {
            Self::Wide(set) => {
                let count = set.count;
                outcomes = set.run(experiment, |index, angles| {
                    for (lane, &angle) in angles.iter().enumerate().take(count) {
                        observe(index, lane, angle);
                    }
                });
            }
            Self::Narrow(set) => {
                let count = set.count;
                let narrow = set.run(experiment, |index, angles| {
                    for (lane, &angle) in angles.iter().enumerate().take(count) {
                        observe(index, lane, angle);
                    }
                });
                outcomes[..NARROW].copy_from_slice(&narrow);
            }
            Self::Single(singles, _) => {
                for (lane, single) in singles.iter().enumerate() {
                    outcomes[lane] = single.run(experiment, |index, angle| observe(index, lane, angle[0]))[0];
                }
            }
        }
        outcomes
    }
}

/// `fn $name`: [`LaneSet::run_lanes`] compiled for the instruction sets `$features`.
macro_rules! kernel_for {
    ($name:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        fn $name(
            &self,
            experiment: &Experiment<'_>,
            observe: impl FnMut(usize, &[f64; N]),
        ) -> [Option<ActuatorError>; N] {
            self.run_lanes(experiment, observe)
        }
    };
}

/// The valid nonlinear candidates of one chunk, parameter by parameter across the lanes.
#[derive(Clone, Debug)]
pub(crate) struct LaneSet<const N: usize> {
    /// `K1 … K8` (units of [`super::NonlinearMotorParams::k`]), one array per parameter.
    k: [[f64; N]; 8],
    /// The smoothing ε of `sgn`, rad/s, and `TANH_SATURATION · ε`, from which `sgn` is `±1`.
    epsilon_rad_s: [f64; N],
    saturation_rad_s: [f64; N],
    /// Servo `Kp` V/rad, `Kd` V·s/rad, `V_max` V and the filter factor `a = exp(−dt/τ)`
    /// (setpoint experiments; unused for voltage ones).
    kp: [f64; N],
    kd: [f64; N],
    limit_v: [f64; N],
    filter_a: [f64; N],
    /// Which candidate of the chunk each used lane is (`members[..count]`).
    members: [usize; N],
    count: usize,
}

/// The servos' filter state and output across the lanes: the previous error (rad), the filtered
/// error rate (rad/s) and the voltage held over the sample (V).
struct ServoLanes<const N: usize> {
    previous_error_rad: [f64; N],
    error_rate_rad_s: [f64; N],
    voltage_v: [f64; N],
}

/// One lane's state `(θ rad, ω rad/s, i A)` across the lanes.
#[derive(Clone, Copy)]
struct LaneState<const N: usize> {
    angle_rad: [f64; N],
    velocity_rad_s: [f64; N],
    current_a: [f64; N],
}

impl<const N: usize> LaneSet<N> {
    /// The candidates of `chunk` (at most [`N`]) that can run in lock-step over `experiment`:
    /// valid nonlinear models (and valid servos for a setpoint input). `None` when there is none.
    /// Unused lanes repeat the first member (their results are never read).
    pub(crate) fn gather(chunk: &[Candidate], experiment: &Experiment<'_>) -> Option<Self> {
        let mut set = LaneSet::<N> {
            k: [[0.0; N]; 8],
            epsilon_rad_s: [0.0; N],
            saturation_rad_s: [0.0; N],
            kp: [0.0; N],
            kd: [0.0; N],
            limit_v: [0.0; N],
            filter_a: [0.0; N],
            members: [0; N],
            count: 0,
        };
        for (index, candidate) in chunk.iter().enumerate().take(N) {
            let Ok(MotorModel::Nonlinear(params)) = candidate.model.validate() else { continue };
            let lane = set.count;
            if experiment.kind == InputKind::Setpoint {
                let Some(Ok(servo)) = candidate.servo.map(Servo::new) else { continue };
                let servo = servo.params();
                set.kp[lane] = servo.kp_v_per_rad;
                set.kd[lane] = servo.kd_v_s_per_rad;
                set.limit_v[lane] = servo.voltage_limit_v;
                // As `Servo::update` computes it on its first update.
                set.filter_a[lane] = (-experiment.timing.dt_s / servo.derivative_filter_tau_s).exp();
            }
            for (column, &value) in set.k.iter_mut().zip(&params.k) {
                column[lane] = value;
            }
            set.epsilon_rad_s[lane] = params.sign_epsilon_rad_s;
            set.saturation_rad_s[lane] = TANH_SATURATION * params.sign_epsilon_rad_s;
            set.members[lane] = index;
            set.count += 1;
        }
        if set.count == 0 {
            return None;
        }
        for lane in set.count..N {
            for column in set.k.iter_mut() {
                column[lane] = column[0];
            }
            for column in [
                &mut set.epsilon_rad_s,
                &mut set.saturation_rad_s,
                &mut set.kp,
                &mut set.kd,
                &mut set.limit_v,
                &mut set.filter_a,
            ] {
                column[lane] = column[0];
            }
        }
        Some(set)
    }

    /// The chunk positions of the candidates in the lanes, lane order.
    pub(crate) fn members(&self) -> &[usize] {
        &self.members[..self.count]
    }

    /// Runs `experiment` (validated) for every lane: `observe(k, θ)` receives the angles `θ(t_k)`
    /// (rad) of sample `k` of all lanes (those of a stopped lane are then meaningless); returns per
    /// lane (as [`LaneSet::members`]) `None` or the error of the single path.
    pub(crate) fn run(
        &self,
        experiment: &Experiment<'_>,
        observe: impl FnMut(usize, &[f64; N]),
    ) -> [Option<ActuatorError>; N] {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { self.run_avx512(experiment, observe) };
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                return unsafe { self.run_avx2(experiment, observe) };
            }
        }
        self.run_lanes(experiment, observe)
    }

    kernel_for!(run_avx512, "avx512f");
    kernel_for!(run_avx2, "avx2,fma");

    /// The kernel: `servo_response` / `voltage_response` lane by lane.
    #[inline(always)]
    pub(crate) fn run_lanes(
        &self,
        experiment: &Experiment<'_>,
        mut observe: impl FnMut(usize, &[f64; N]),
    ) -> [Option<ActuatorError>; N] {
        let mut outcome: [Option<ActuatorError>; N] = [None; N];
        let initial = experiment.initial_angle_rad;
        let mut state = LaneState { angle_rad: [initial; N], velocity_rad_s: [0.0; N], current_a: [0.0; N] };
        let dt_s = experiment.timing.dt_s;
        let h = dt_s / experiment.timing.substeps as f64;
        let mut servo =
            ServoLanes { previous_error_rad: [0.0; N], error_rate_rad_s: [0.0; N], voltage_v: [0.0; N] };
        for (index, &input) in experiment.input.iter().enumerate() {
            for lane in 0..self.count {
                let finite = state.angle_rad[lane].is_finite()
                    && state.velocity_rad_s[lane].is_finite()
                    && state.current_a[lane].is_finite();
                if !finite && outcome[lane].is_none() {
                    outcome[lane] = Some(ActuatorError::Diverged { index });
                }
            }
            self.park_stopped(&outcome, &mut state, &mut servo);
            observe(index, &state.angle_rad);
            match experiment.kind {
                InputKind::Voltage => servo.voltage_v = [input; N],
                InputKind::Setpoint => {
                    let mut overflow = [false; N];
                    for lane in 0..N {
                        let error = input - state.angle_rad[lane];
                        let a = self.filter_a[lane];
                        let rate = if index > 0 {
                            a * servo.error_rate_rad_s[lane]
                                + (1.0 - a) * (error - servo.previous_error_rad[lane]) / dt_s
                        } else {
                            0.0
                        };
                        overflow[lane] = !(error.is_finite() && rate.is_finite());
                        let raw = self.kp[lane] * error + self.kd[lane] * rate;
                        let limit = self.limit_v[lane];
                        servo.voltage_v[lane] = raw.clamp(-limit, limit);
                        servo.previous_error_rad[lane] = error;
                        servo.error_rate_rad_s[lane] = rate;
                    }
                    for (outcome, &overflow) in outcome.iter_mut().zip(&overflow).take(self.count) {
                        if overflow && outcome.is_none() {
                            *outcome = Some(ActuatorError::NonFiniteInput {
                                buffer: "setpoints_rad",
                                index,
                                value: input,
                            });
                        }
                    }
                    self.park_stopped(&outcome, &mut state, &mut servo);
                }
            }
            for _ in 0..experiment.timing.substeps {
                state = self.rk4_step(&state, &servo.voltage_v, h);
            }
        }
        outcome
    }

    /// A stopped lane restarts from rest at 0 V each sample: finite, and out of the smoothing band
    /// of `sgn` only as often as a motor at rest is (its numbers are never read again).
    #[inline(always)]
    fn park_stopped(
        &self,
        outcome: &[Option<ActuatorError>; N],
        state: &mut LaneState<N>,
        servo: &mut ServoLanes<N>,
    ) {
        for (lane, outcome) in outcome.iter().enumerate().take(self.count) {
            if outcome.is_some() {
                state.angle_rad[lane] = 0.0;
                state.velocity_rad_s[lane] = 0.0;
                state.current_a[lane] = 0.0;
                servo.previous_error_rad[lane] = 0.0;
                servo.error_rate_rad_s[lane] = 0.0;
                servo.voltage_v[lane] = 0.0;
            }
        }
    }

    /// `MotorModel::rk4_step` of every lane: the same stages, in the same order.
    #[inline(always)]
    fn rk4_step(&self, state: &LaneState<N>, voltage_v: &[f64; N], h: f64) -> LaneState<N> {
        let k1 = self.derivative(state, voltage_v);
        let k2 = self.derivative(&add_scaled(state, 0.5 * h, &k1), voltage_v);
        let k3 = self.derivative(&add_scaled(state, 0.5 * h, &k2), voltage_v);
        let k4 = self.derivative(&add_scaled(state, h, &k3), voltage_v);
        let h6 = h / 6.0;
        let combine = |x: &[f64; N], a: &[f64; N], b: &[f64; N], c: &[f64; N], d: &[f64; N]| {
            let mut out = [0.0; N];
            for lane in 0..N {
                out[lane] = x[lane] + h6 * (a[lane] + 2.0 * b[lane] + 2.0 * c[lane] + d[lane]);
            }
            out
        };
        LaneState {
            angle_rad: combine(&state.angle_rad, &k1.angle_rad, &k2.angle_rad, &k3.angle_rad, &k4.angle_rad),
            velocity_rad_s: combine(
                &state.velocity_rad_s,
                &k1.velocity_rad_s,
                &k2.velocity_rad_s,
                &k3.velocity_rad_s,
                &k4.velocity_rad_s,
            ),
            current_a: combine(&state.current_a, &k1.current_a, &k2.current_a, &k3.current_a, &k4.current_a),
        }
    }

    /// `NonlinearMotorParams::derivative` of every lane: `(ω, ω', i')`.
    #[inline(always)]
    fn derivative(&self, state: &LaneState<N>, voltage_v: &[f64; N]) -> LaneState<N> {
        let [k1, k2, k3, k4, k5, k6, k7, k8] = &self.k;
        let omega = &state.velocity_rad_s;
        let current = &state.current_a;
        let mut argument = [0.0; N];
        for lane in 0..N {
            argument[lane] = -k4[lane] * omega[lane].abs();
        }
        let stribeck = exp_lanes(&argument);
        let sign = self.sign(omega);
        let mut rate = LaneState { angle_rad: *omega, velocity_rad_s: [0.0; N], current_a: [0.0; N] };
        for lane in 0..N {
            rate.velocity_rad_s[lane] = -k1[lane] * omega[lane]
                - (k2[lane] + k3[lane] * stribeck[lane]) * sign[lane]
                + k5[lane] * current[lane];
            rate.current_a[lane] =
                k6[lane] * voltage_v[lane] - k7[lane] * omega[lane] - k8[lane] * current[lane];
        }
        rate
    }

    /// [`super::smooth_sign`] of every lane: when every lane has `|ω| ≥ 22 ε` (almost always), `±1`
    /// by a vector `copysign`, the same bits as [`super::smooth_sign`] (`tanh(ω/ε)` rounds to `±1` whichever
    /// side of [`TANH_SATURATION`] the quotient's rounding puts it: `tanh` is 1 in `f64` from 19.1);
    /// else `tanh(ω/ε)` of every lane by [`tanh_lanes`] (within its few ulp of libm's; exactly `±1`
    /// again for the saturated lanes, so a lane's value never depends on its neighbours).
    #[inline(always)]
    fn sign(&self, omega: &[f64; N]) -> [f64; N] {
        let mut saturated = true;
        for lane in 0..N {
            saturated &= omega[lane].abs() >= self.saturation_rad_s[lane];
        }
        let mut sign = [0.0; N];
        if saturated {
            for lane in 0..N {
                sign[lane] = 1.0_f64.copysign(omega[lane]);
            }
            sign
        } else {
            for lane in 0..N {
                sign[lane] = omega[lane] / self.epsilon_rad_s[lane];
            }
            tanh_lanes(&sign)
        }
    }
}

/// `state + h · rate`, lane by lane (`MotorState::add_scaled`).
#[inline(always)]
fn add_scaled<const N: usize>(state: &LaneState<N>, h: f64, rate: &LaneState<N>) -> LaneState<N> {
    let mut out = *state;
    for lane in 0..N {
        out.angle_rad[lane] = state.angle_rad[lane] + h * rate.angle_rad[lane];
        out.velocity_rad_s[lane] = state.velocity_rad_s[lane] + h * rate.velocity_rad_s[lane];
        out.current_a[lane] = state.current_a[lane] + h * rate.current_a[lane];
    }
    out
}

#[cfg(test)]
mod tests {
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
        for (kind, substeps) in [(InputKind::Setpoint, 1), (InputKind::Setpoint, 3), (InputKind::Voltage, 1)]
        {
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
                    let difference =
                        row.iter().zip(&expected).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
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
        lanes.run_lanes(&experiment, |index, angles| {
            for (row, angle) in baseline.iter_mut().zip(angles) {
                row[index] = *angle;
            }
        });
        assert_eq!(dispatched, baseline);
        // Each candidate alone in a chunk (the narrow kernel), and in reverse order: the same bits.
        let reversed: Vec<Candidate> = candidates.iter().rev().copied().collect();
        let (backwards, _) = lock_step(&reversed, &experiment);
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
            let experiment = Experiment {
                input: &signal,
                kind,
                initial_angle_rad: 0.0,
                timing: ResponseTiming::new(0.05),
            };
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
}
