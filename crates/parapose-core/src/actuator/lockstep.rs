//! Up to [`CHUNK`] (32) nonlinear candidate motors of one identification integrated in lock-step:
//! one RK4 step of eq. 3.21–3.22 for all of them per instruction stream, the Stribeck
//! `exp(−K4 |ω|)` vectorised ([`exp_lanes`]), the PD servo of each candidate updated beside it, and
//! for the error norms each lane's sum of squared errors accumulated in the same pass. The batch
//! ([`super::batch_response`]; the inputs in [`super::candidate`]) runs a population as chunks of
//! [`CHUNK`] consecutive candidates; the valid nonlinear ones of a chunk become a [`LaneSet`] (32,
//! 16, 4 or 1 lanes wide, by how many there are), every other candidate (linear, refused) takes the
//! single-candidate path.
//!
//! **Agreement with the single response** ([`super::response`]): the single path's equations, lane
//! by lane, with three differences of round-off only: `exp` and `tanh` are within
//! [`super::lane_exp::EXP_MAX_ULP`] and [`super::lane_exp::TANH_MAX_ULP`] ulp of libm's, and the
//! products-and-sums of the integration (the derivative, the RK4 stages and combination, the `exp`
//! polynomial) are fused multiply-adds. The tests hold responses and error norms to 1e-12 relative
//! of the single path's (measured: a few 10⁻¹⁵). `sgn(ω) ≈ tanh(ω/ε)` is `±1` in every lane almost
//! always (`|ω| ≥ 22 ε`, see [`super::smooth_sign`]), a vector `copysign`; when some running lane is
//! in the smoothing band, `tanh` of every lane is vectorised too ([`tanh_lanes`]). A lane depends
//! only on its own candidate: the result of a candidate is the same bits whichever other candidates
//! share its chunk, and whichever kernel width runs it.
//!
//! **Dispatch**: the kernel is compiled for AVX-512F, for AVX2 + FMA and for the baseline, and the
//! widest the CPU has is chosen at run time (`is_x86_feature_detected!`); all give the same bits
//! (`f64::mul_add` is correctly rounded everywhere: one instruction with FMA, libm's `fma` on a CPU
//! without it, where the baseline kernel is correct but slow).
//!
//! Per sample the kernel runs only vector operations over the lanes: the finiteness and the servo's
//! overflow are one reduction each. A lane whose state stops being finite at the start of a sample,
//! or whose servo overflows, is stopped there with the single path's error (`Diverged { index }`,
//! `NonFiniteInput` of the setpoint) by the rare path, and parked at rest so that it does not slow
//! its neighbours.

// The kernel's loops run over a lane index into several arrays at once: the form the compiler
// vectorises across the lanes.
#![allow(clippy::needless_range_loop)]

use super::candidate::{Candidate, Experiment, InputKind};
use super::error::ActuatorError;
use super::lane_exp::{exp_lanes, tanh_lanes};
use super::motor::MotorModel;
use super::nonlinear::TANH_SATURATION;
use super::servo::Servo;

/// Candidates of a chunk of the batch, the width of the wide kernel: four AVX-512 registers (eight
/// AVX2 ones) a value, so that independent chains hide the latency of the `exp` and of the RK4
/// stages, which wait on one another.
pub(crate) const CHUNK: usize = 32;

/// The half kernel's width, for a chunk of at most 16 lock-step candidates (a lane costs the same
/// whether a candidate is in it or not).
const HALF: usize = 16;

/// The narrow kernel's width, for a chunk with few lock-step candidates; one or two candidates run
/// one lane each.
const NARROW: usize = 4;

/// The lock-step candidates of one chunk, in the wide, the half or the narrow kernel: the same
/// bits either way (each lane's operations are the same), so a candidate's result does not depend
/// on how many neighbours share its chunk.
pub(crate) enum ChunkLanes {
    Wide(Box<LaneSet<CHUNK>>),
    Half(Box<LaneSet<HALF>>),
    Narrow(Box<LaneSet<NARROW>>),
    /// One or two candidates, each in a kernel of one lane, and their chunk positions.
    Single(Vec<LaneSet<1>>, Vec<usize>),
}

/// What the kernel does with the angles of each sample.
pub(crate) trait Observer<const N: usize> {
    /// The angles `θ(t_k)` (rad) of sample `index` in every lane (meaningless in a stopped one).
    fn observe(&mut self, index: usize, angles_rad: &[f64; N]);
}

/// The error norms' sums `Σₖ (θ(t_k) − measured_k)²` (rad²) of every lane, accumulated in the
/// kernel's pass (vector operations, nothing stored): [`ChunkLanes::squared_errors`].
struct SquaredErrors<'a, const N: usize> {
    measured_rad: &'a [f64],
    sum_sq: [f64; N],
}

impl<const N: usize> Observer<N> for SquaredErrors<'_, N> {
    #[inline(always)]
    fn observe(&mut self, index: usize, angles_rad: &[f64; N]) {
        let measured = self.measured_rad.get(index).copied().unwrap_or(f64::NAN);
        for lane in 0..N {
            // The single path's `(s − m) · (s − m)`, summed in the same order.
            let error = angles_rad[lane] - measured;
            self.sum_sq[lane] += error * error;
        }
    }
}

/// A callback per lane `(k, lane, θ)` for the first `count` lanes ([`ChunkLanes::run`]).
struct EachLane<F> {
    count: usize,
    observe: F,
}

impl<const N: usize, F: FnMut(usize, usize, f64)> Observer<N> for EachLane<F> {
    #[inline(always)]
    fn observe(&mut self, index: usize, angles_rad: &[f64; N]) {
        for (lane, &angle) in angles_rad.iter().enumerate().take(self.count) {
            (self.observe)(index, lane, angle);
        }
    }
}

impl ChunkLanes {
    /// The lock-step candidates of `chunk` (at most [`CHUNK`]; see [`LaneSet::gather`]).
    pub(crate) fn gather(chunk: &[Candidate], experiment: &Experiment<'_>) -> Option<Self> {
        let wide = LaneSet::<CHUNK>::gather(chunk, experiment)?;
        if wide.count > HALF {
            return Some(Self::Wide(Box::new(wide)));
        }
        let members = wide.members();
        let narrow: Vec<Candidate> = members.iter().map(|&position| chunk[position]).collect();
        if members.len() <= 2 {
            let singles = narrow.chunks(1).filter_map(|one| LaneSet::<1>::gather(one, experiment)).collect();
            return Some(Self::Single(singles, members.to_vec()));
        }
        if members.len() <= NARROW {
            return LaneSet::regather(&narrow, members, experiment).map(|set| Self::Narrow(Box::new(set)));
        }
        LaneSet::regather(&narrow, members, experiment).map(|set| Self::Half(Box::new(set)))
    }

    /// The chunk positions of the candidates in the lanes, lane order.
    pub(crate) fn members(&self) -> &[usize] {
        match self {
            Self::Wide(set) => set.members(),
            Self::Half(set) => set.members(),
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
            Self::Wide(set) => set.run_each(experiment, &mut observe, &mut outcomes),
            Self::Half(set) => set.run_each(experiment, &mut observe, &mut outcomes),
            Self::Narrow(set) => set.run_each(experiment, &mut observe, &mut outcomes),
            Self::Single(singles, _) => {
                for (lane, single) in singles.iter().enumerate() {
                    let mut one = |index, _, angle| observe(index, lane, angle);
                    single.run_each(experiment, &mut one, &mut outcomes[lane..]);
                }
            }
        }
        outcomes
    }

    /// Each member's `Σₖ (θ(t_k) − measured_rad[k])²` (rad², lane order; `measured_rad` as long as
    /// the input), summed in the kernel's pass, and its outcome as [`ChunkLanes::run`].
    pub(crate) fn squared_errors(
        &self,
        experiment: &Experiment<'_>,
        measured_rad: &[f64],
    ) -> ([f64; CHUNK], [Option<ActuatorError>; CHUNK]) {
        let mut sums = [0.0; CHUNK];
        let mut outcomes = [None; CHUNK];
        match self {
            Self::Wide(set) => set.sum_squares(experiment, measured_rad, &mut sums, &mut outcomes),
            Self::Half(set) => set.sum_squares(experiment, measured_rad, &mut sums, &mut outcomes),
            Self::Narrow(set) => set.sum_squares(experiment, measured_rad, &mut sums, &mut outcomes),
            Self::Single(singles, _) => {
                for (lane, single) in singles.iter().enumerate() {
                    single.sum_squares(experiment, measured_rad, &mut sums[lane..], &mut outcomes[lane..]);
                }
            }
        }
        (sums, outcomes)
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
            observer: &mut impl Observer<N>,
        ) -> [Option<ActuatorError>; N] {
            self.run_lanes(experiment, observer)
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

impl<const N: usize> LaneState<N> {
    /// Whether every lane's state is finite (one vector reduction: no branch per lane).
    #[inline(always)]
    fn all_finite(&self) -> bool {
        let mut finite = true;
        for lane in 0..N {
            finite &= self.angle_rad[lane].is_finite()
                & self.velocity_rad_s[lane].is_finite()
                & self.current_a[lane].is_finite();
        }
        finite
    }
}

/// The lanes that stopped (all `N`, the unused ones too, so that a copy of a diverging first
/// member does not keep the rare path busy), and the members' errors.
struct Stops<const N: usize> {
    stopped: [bool; N],
    any: bool,
    outcome: [Option<ActuatorError>; N],
}

impl<const N: usize> Stops<N> {
    /// Stops each not yet stopped lane for which `failed(lane)`, with `error` for a member.
    #[cold]
    #[inline(never)]
    fn stop(&mut self, count: usize, failed: impl Fn(usize) -> bool, error: ActuatorError) {
        for lane in 0..N {
            if !self.stopped[lane] && failed(lane) {
                self.stopped[lane] = true;
                self.any = true;
                if lane < count {
                    self.outcome[lane] = Some(error);
                }
            }
        }
    }

    /// A stopped lane restarts from rest at 0 V each sample: finite (its numbers are never read
    /// again).
    #[inline(always)]
    fn park(&self, state: &mut LaneState<N>, servo: &mut ServoLanes<N>) {
        for lane in 0..N {
            if self.stopped[lane] {
                state.angle_rad[lane] = 0.0;
                state.velocity_rad_s[lane] = 0.0;
                state.current_a[lane] = 0.0;
                servo.previous_error_rad[lane] = 0.0;
                servo.error_rate_rad_s[lane] = 0.0;
                servo.voltage_v[lane] = 0.0;
            }
        }
    }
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

    /// The lanes of `candidates` (the lock-step members of a chunk, in order), which sit at the
    /// chunk positions `members`.
    fn regather(candidates: &[Candidate], members: &[usize], experiment: &Experiment<'_>) -> Option<Self> {
        let mut set = Self::gather(candidates, experiment)?;
        set.members[..members.len()].copy_from_slice(members);
        Some(set)
    }

    /// [`LaneSet::run`] with `observe(k, lane, θ)` per member; the outcomes into `outcomes[..N]`.
    fn run_each(
        &self,
        experiment: &Experiment<'_>,
        observe: &mut impl FnMut(usize, usize, f64),
        outcomes: &mut [Option<ActuatorError>],
    ) {
        let lanes = self.run(experiment, &mut EachLane { count: self.count, observe });
        outcomes[..N].copy_from_slice(&lanes);
    }

    /// [`LaneSet::run`] summing each lane's squared errors against `measured_rad` into `sums[..N]`,
    /// the outcomes into `outcomes[..N]`.
    fn sum_squares(
        &self,
        experiment: &Experiment<'_>,
        measured_rad: &[f64],
        sums: &mut [f64],
        outcomes: &mut [Option<ActuatorError>],
    ) {
        let mut errors = SquaredErrors { measured_rad, sum_sq: [0.0; N] };
        outcomes[..N].copy_from_slice(&self.run(experiment, &mut errors));
        sums[..N].copy_from_slice(&errors.sum_sq);
    }

    /// Runs `experiment` (validated) for every lane: `observer` receives the angles `θ(t_k)` (rad)
    /// of sample `k` of all lanes (those of a stopped lane are then meaningless); returns per lane
    /// (as [`LaneSet::members`]) `None` or the error of the single path.
    fn run(
        &self,
        experiment: &Experiment<'_>,
        observer: &mut impl Observer<N>,
    ) -> [Option<ActuatorError>; N] {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { self.run_avx512(experiment, observer) };
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                return unsafe { self.run_avx2(experiment, observer) };
            }
        }
        self.run_lanes(experiment, observer)
    }

    kernel_for!(run_avx512, "avx512f");
    kernel_for!(run_avx2, "avx2,fma");

    /// The kernel: `servo_response` / `voltage_response` lane by lane. Per sample only vector
    /// operations over the lanes: the finiteness and overflow checks are one reduction each, and
    /// the rare path (a lane that stops) runs only when one of them fails.
    #[inline(always)]
    fn run_lanes(
        &self,
        experiment: &Experiment<'_>,
        observer: &mut impl Observer<N>,
    ) -> [Option<ActuatorError>; N] {
        let mut stops = Stops { stopped: [false; N], any: false, outcome: [None; N] };
        let initial = experiment.initial_angle_rad;
        let mut state = LaneState { angle_rad: [initial; N], velocity_rad_s: [0.0; N], current_a: [0.0; N] };
        let dt_s = experiment.timing.dt_s;
        let h = dt_s / experiment.timing.substeps as f64;
        let mut servo =
            ServoLanes { previous_error_rad: [0.0; N], error_rate_rad_s: [0.0; N], voltage_v: [0.0; N] };
        for (index, &input) in experiment.input.iter().enumerate() {
            if !state.all_finite() {
                let finite = |lane: usize| {
                    state.angle_rad[lane].is_finite()
                        && state.velocity_rad_s[lane].is_finite()
                        && state.current_a[lane].is_finite()
                };
                stops.stop(self.count, |lane| !finite(lane), ActuatorError::Diverged { index });
            }
            if stops.any {
                stops.park(&mut state, &mut servo);
            }
            observer.observe(index, &state.angle_rad);
            match experiment.kind {
                InputKind::Voltage => servo.voltage_v = [input; N],
                InputKind::Setpoint => {
                    if !self.update_servos(&mut servo, input, &state.angle_rad, index > 0, dt_s) {
                        let overflow = |lane: usize| {
                            !(servo.previous_error_rad[lane].is_finite()
                                && servo.error_rate_rad_s[lane].is_finite())
                        };
                        let error =
                            ActuatorError::NonFiniteInput { buffer: "setpoints_rad", index, value: input };
                        stops.stop(self.count, overflow, error);
                    }
                    if stops.any {
                        stops.park(&mut state, &mut servo);
                    }
                }
            }
            for _ in 0..experiment.timing.substeps {
                state = self.rk4_step(&state, &servo.voltage_v, &stops.stopped, h);
            }
        }
        stops.outcome
    }

    /// `Servo::update` of every lane towards `setpoint_rad` (`started`: not the first update);
    /// `false` when some lane's error or error rate overflowed (then see its stored values).
    #[inline(always)]
    fn update_servos(
        &self,
        servo: &mut ServoLanes<N>,
        setpoint_rad: f64,
        angles_rad: &[f64; N],
        started: bool,
        dt_s: f64,
    ) -> bool {
        let mut finite = true;
        for lane in 0..N {
            let error = setpoint_rad - angles_rad[lane];
            let a = self.filter_a[lane];
            let rate = if started {
                a * servo.error_rate_rad_s[lane] + (1.0 - a) * (error - servo.previous_error_rad[lane]) / dt_s
            } else {
                0.0
            };
            finite &= error.is_finite() & rate.is_finite();
            let raw = self.kp[lane] * error + self.kd[lane] * rate;
            // `raw.clamp(-limit, limit)` as selects (NaN stays NaN), which vectorise.
            let limit = self.limit_v[lane];
            let low = if raw < -limit { -limit } else { raw };
            servo.voltage_v[lane] = if low > limit { limit } else { low };
            servo.previous_error_rad[lane] = error;
            servo.error_rate_rad_s[lane] = rate;
        }
        finite
    }

    /// `MotorModel::rk4_step` of every lane: the same stages, in the same order.
    #[inline(always)]
    fn rk4_step(
        &self,
        state: &LaneState<N>,
        voltage_v: &[f64; N],
        stopped: &[bool; N],
        h: f64,
    ) -> LaneState<N> {
        let k1 = self.derivative(state, voltage_v, stopped);
        let k2 = self.derivative(&add_scaled(state, 0.5 * h, &k1), voltage_v, stopped);
        let k3 = self.derivative(&add_scaled(state, 0.5 * h, &k2), voltage_v, stopped);
        let k4 = self.derivative(&add_scaled(state, h, &k3), voltage_v, stopped);
        let h6 = h / 6.0;
        let combine = |x: &[f64; N], a: &[f64; N], b: &[f64; N], c: &[f64; N], d: &[f64; N]| {
            let mut out = [0.0; N];
            for lane in 0..N {
                out[lane] = h6.mul_add(a[lane] + 2.0 * (b[lane] + c[lane]) + d[lane], x[lane]);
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
    fn derivative(&self, state: &LaneState<N>, voltage_v: &[f64; N], stopped: &[bool; N]) -> LaneState<N> {
        let [k1, k2, k3, k4, k5, k6, k7, k8] = &self.k;
        let omega = &state.velocity_rad_s;
        let current = &state.current_a;
        let mut argument = [0.0; N];
        for lane in 0..N {
            argument[lane] = -k4[lane] * omega[lane].abs();
        }
        let stribeck = exp_lanes(&argument);
        let sign = self.sign(omega, stopped);
        let mut rate = LaneState { angle_rad: *omega, velocity_rad_s: [0.0; N], current_a: [0.0; N] };
        for lane in 0..N {
            let friction = k3[lane].mul_add(stribeck[lane], k2[lane]) * sign[lane];
            rate.velocity_rad_s[lane] =
                k5[lane].mul_add(current[lane], (-k1[lane]).mul_add(omega[lane], -friction));
            rate.current_a[lane] = (-k8[lane])
                .mul_add(current[lane], (-k7[lane]).mul_add(omega[lane], k6[lane] * voltage_v[lane]));
        }
        rate
    }

    /// [`super::smooth_sign`] of every lane: when every running lane has `|ω| ≥ 22 ε` (almost
    /// always; a stopped lane, parked at rest, does not count), `±1` by a vector `copysign`, the same
    /// bits as [`super::smooth_sign`] (`tanh(ω/ε)` rounds to `±1` whichever side of
    /// [`TANH_SATURATION`] the quotient's rounding puts it: `tanh` is 1 in `f64` from 19.1); else
    /// `tanh(ω/ε)` of every lane by [`tanh_lanes`] (within its few ulp of libm's; exactly `±1` again
    /// for the saturated lanes, so a lane's value never depends on its neighbours).
    #[inline(always)]
    fn sign(&self, omega: &[f64; N], stopped: &[bool; N]) -> [f64; N] {
        let mut saturated = true;
        for lane in 0..N {
            saturated &= (omega[lane].abs() >= self.saturation_rad_s[lane]) | stopped[lane];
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
        out.angle_rad[lane] = h.mul_add(rate.angle_rad[lane], state.angle_rad[lane]);
        out.velocity_rad_s[lane] = h.mul_add(rate.velocity_rad_s[lane], state.velocity_rad_s[lane]);
        out.current_a[lane] = h.mul_add(rate.current_a[lane], state.current_a[lane]);
    }
    out
}

#[cfg(test)]
#[path = "lockstep_tests.rs"]
mod tests;
