//! The part of the tracker–angle offset that changes with the pose: an exponentially weighted
//! ridge regression of the residuals on the angle pose (an on-line, first-order calibration).
//!
//! The offset `r = y − FK_model(θ_m)` between the tracker's pose and the angle pose is the model's
//! geometric error plus the potentiometers' zero offsets, mapped to the pose: it is a smooth
//! function of the pose, not a constant. On `thesis-experiment` (as-built plant, nominal model) its
//! z component sweeps 0.42 mm as the platform moves ±10 mm, at up to 0.23 mm/s; a running mean of
//! `r` follows that late, and the lag was the cascade's whole steady-state error. Near the
//! trajectory `r(a) ≈ r₀ + G (a − a_ref)` (the residual of that fit: 16 µm at most on that run),
//! so the estimator takes the slopes `G` from this regression, removes `G (a_j − a_ref)` from each
//! residual before its running mean (which then sees a nearly constant offset and keeps its step
//! detection), and adds `G (a_k − a_ref)` at the current angle pose: no lag from the motion.

/// Regressors: 1 (the intercept) and the six coordinates of the angle pose relative to the
/// reference, scaled by [`POSE_SCALE`].
pub const REGRESSORS: usize = 7;

/// One unit of each regressor: 10 mm on x, y, z and 10 mrad on the angles (the size of the
/// motions the slopes are learnt over), so that the ridge weighs every slope alike.
pub const POSE_SCALE: [f64; 6] = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01];

/// The ridge on each slope, in samples at one unit of its regressor: one sample's worth. It keeps
/// the slopes of directions the platform has not moved in at zero (the regressors of a trajectory
/// are often collinear: `thesis-experiment` moves in two independent directions of six) and pulls
/// them back to zero as the data that set them is forgotten while the platform holds still.
pub const SLOPE_RIDGE: f64 = 1.0;

/// The largest plausible gain of the slopes: the matrix `G` (6 × 6, the offset's change per pose
/// change, each in units of [`POSE_SCALE`]) is used only while its Frobenius norm, which bounds its
/// gain, is at most this; beyond it every slopes' term is dropped and the estimator falls back on a
/// constant offset. The joint loop also closes through the estimator (`a_k` moves `b̂`, `b̂` moves
/// the joints): a gain below 1 keeps that loop stable whatever its delays (small gain), and 0.25
/// leaves the margin. A geometric error gives a few hundredths (`thesis-experiment`: 0.09); a gain
/// near 1 means a tracker that does not see the platform move (a frozen or synthetic feed: the same
/// pose whatever the robot does), which would leave the joint loop with no sense of position.
pub const MAX_SLOPE: f64 = 0.25;

/// The degrees of freedom James–Stein's shrinkage of the slopes counts (the six slopes; see
/// [`OffsetSlopes::slope_term`]).
pub const SHRINKAGE_DOF: f64 = 6.0;

/// Exponentially weighted ridge regression of six residuals on one regressor vector
/// `φ(a) = [1, (a − a_ref) / POSE_SCALE]`: per axis, the coefficients `θ` (7) minimise
/// `Σ_i λ^(n−i) (r_i − θᵀ φ(a_i))² + SLOPE_RIDGE Σ_{slopes} θ²` (the intercept is not
/// penalised), solved after every sample by a Cholesky factorisation of the 7 × 7 normal
/// matrix. At a step of an axis's offset ([`restart_intercept`](Self::restart_intercept)) the
/// samples before it keep what they say about the slopes and lose what they say about the
/// intercept. `a_ref` is the first sample's pose. No allocation.
///
/// The six axes see the same regressors, so their normal matrices are one until an axis steps:
/// the axes that have not stepped share one matrix, updated and factorised once per sample
/// (`7²` updates and one `7³/6` Cholesky factorisation, then six substitutions); an axis gets its
/// own copy at its first step. The numbers are those of six separate regressions, bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetSlopes {
    forgetting: f64,
    reference: Option<[f64; 6]>,
    /// `Σ λ^(n−i) φ_i φ_iᵀ` (without the ridge) of every axis that has not stepped.
    shared_information: Normal,
    /// Per axis that has stepped, its own `Σ λ^(n−i) φ_i φ_iᵀ` (from the shared one at its step).
    own_information: [Option<Normal>; 6],
    /// Per axis, `Σ λ^(n−i) φ_i r_i`.
    moments: [[f64; REGRESSORS]; 6],
    coefficients: [[f64; REGRESSORS]; 6],
    /// Per axis, the slopes' evidence `Gᵀ S G` (m² · samples; see [`slope_term`](Self::slope_term)).
    evidence: [f64; 6],
    /// [`gain`](Self::gain) of the coefficients, kept with them (the tick reads it every sample).
    gain: f64,
}

/// A 7 × 7 normal matrix (or its Cholesky factor, lower triangle).
type Normal = [[f64; REGRESSORS]; REGRESSORS];

/// `information = λ · information + φ φᵀ`.
fn forget_and_add(information: &mut Normal, lambda: f64, phi: &[f64; REGRESSORS]) {
    for (row, &phi_row) in information.iter_mut().zip(phi) {
        for (cell, &phi_column) in row.iter_mut().zip(phi) {
            *cell = lambda * *cell + phi_row * phi_column;
        }
    }
}

/// The Cholesky factor `L` (lower triangle, `A = L Lᵀ`) of the ridge's normal matrix
/// `information + SLOPE_RIDGE · I_slopes`; `None` when it is not positive definite (no sample since
/// a restart: the intercept's pivot is 0; the ridge bounds the others).
fn ridge_factor(information: &Normal) -> Option<Normal> {
    let mut factor = *information;
    for (i, row) in factor.iter_mut().enumerate().skip(1) {
        row[i] += SLOPE_RIDGE;
    }
    for j in 0..REGRESSORS {
        let pivot = factor[j][j] - (0..j).map(|k| factor[j][k] * factor[j][k]).sum::<f64>();
        if !(pivot > 0.0 && pivot.is_finite()) {
            return None;
        }
        let diagonal = pivot.sqrt();
        factor[j][j] = diagonal;
        for i in j + 1..REGRESSORS {
            let dot: f64 = (0..j).map(|k| factor[i][k] * factor[j][k]).sum();
            factor[i][j] = (factor[i][j] - dot) / diagonal;
        }
    }
    Some(factor)
}

impl OffsetSlopes {
    /// A regression that forgets with a memory of `memory_samples` samples (`λ = 1 − 1/memory`;
    /// `>= 1`, infinite = never forgets).
    pub fn new(memory_samples: f64) -> Self {
        Self {
            forgetting: 1.0 - 1.0 / memory_samples.max(1.0),
            reference: None,
            shared_information: [[0.0; REGRESSORS]; REGRESSORS],
            own_information: [None; 6],
            moments: [[0.0; REGRESSORS]; 6],
            coefficients: [[0.0; REGRESSORS]; 6],
            evidence: [0.0; 6],
            gain: 0.0,
        }
    }

    /// The regressors of `pose` (m, rad); the reference is `pose` itself before the first sample.
    fn regressors(&self, pose: &[f64; 6]) -> [f64; REGRESSORS] {
        let reference = self.reference.unwrap_or(*pose);
        std::array::from_fn(
            |i| if i == 0 { 1.0 } else { (pose[i - 1] - reference[i - 1]) / POSE_SCALE[i - 1] },
        )
    }

    /// Take the residual `residual` (m, rad) observed at the angle pose `pose` (finite values).
    pub fn push(&mut self, pose: &[f64; 6], residual: &[f64; 6]) {
        if self.reference.is_none() {
            self.reference = Some(*pose);
        }
        let phi = self.regressors(pose);
        let lambda = self.forgetting;
        let shared = self.own_information.iter().any(Option::is_none);
        if shared {
            forget_and_add(&mut self.shared_information, lambda, &phi);
        }
        for ((own, moments), &r) in self.own_information.iter_mut().zip(&mut self.moments).zip(residual) {
            if let Some(information) = own {
                forget_and_add(information, lambda, &phi);
            }
            for (moment, &phi_row) in moments.iter_mut().zip(&phi) {
                *moment = lambda * *moment + phi_row * r;
            }
        }
        let shared_factor = if shared { ridge_factor(&self.shared_information) } else { None };
        for axis in 0..6 {
            let factor = match &self.own_information[axis] {
                Some(information) => ridge_factor(information),
                None => shared_factor,
            };
            if let Some(factor) = factor {
                self.solve(axis, &factor);
            }
        }
        self.gain = self
            .coefficients
            .iter()
            .zip(POSE_SCALE)
            .flat_map(|(row, scale)| row[1..].iter().map(move |g| (g / scale).powi(2)))
            .sum::<f64>()
            .sqrt();
    }

    /// The offset on `axis` stepped (detected by the running mean): its intercept becomes a new
    /// unknown. The samples so far are marginalised over their old intercept (the Schur
    /// complement of the intercept in the normal equations): what they say about the slopes is
    /// kept, unbiased by the step's size. The coefficients are kept until the next sample.
    pub fn restart_intercept(&mut self, axis: usize) {
        let information = self.own_information[axis].get_or_insert(self.shared_information);
        let moments = &mut self.moments[axis];
        let pivot = information[0][0];
        if pivot > 0.0 {
            let column: [f64; REGRESSORS] = std::array::from_fn(|i| information[i][0]);
            for i in 1..REGRESSORS {
                for j in 1..REGRESSORS {
                    information[i][j] -= column[i] * column[j] / pivot;
                }
                moments[i] -= column[i] * moments[0] / pivot;
            }
        }
        information[0] = [0.0; REGRESSORS];
        for row in information.iter_mut() {
            row[0] = 0.0;
        }
        moments[0] = 0.0;
    }

    /// The slopes' part of the offset at `pose` (m, rad), without the intercept, as far as the
    /// data supports it: per axis `G (pose − a_ref)` shrunk by James–Stein's positive part,
    /// `max(0, 1 − SHRINKAGE_DOF · σ² / W)`, where `W = Gᵀ S G` is the slopes' evidence (`S` the
    /// slopes' information: the Schur complement of the intercept in the ridge's normal matrix) and
    /// `σ` the residuals' white noise, `noise_sigma` (m, rad; 0 = no shrinkage). Under pure noise
    /// `W / σ²` is about χ² with at most six degrees of freedom, and the slopes are dropped; a
    /// geometric error along a trajectory seen through a tracker of tens of µm makes it thousands,
    /// and they pass whole. Zero before the first sample, and while the slopes' gain is beyond
    /// [`MAX_SLOPE`].
    pub fn slope_term(&self, pose: &[f64; 6], noise_sigma: &[f64; 6]) -> [f64; 6] {
        if self.gain() > MAX_SLOPE {
            return [0.0; 6];
        }
        let phi = self.regressors(pose);
        std::array::from_fn(|axis| {
            let term: f64 = (1..REGRESSORS).map(|i| self.coefficients[axis][i] * phi[i]).sum();
            let shrinkage = SHRINKAGE_DOF * noise_sigma[axis].powi(2);
            let evidence = self.evidence[axis];
            if evidence > shrinkage {
                term * (1.0 - shrinkage / evidence)
            } else {
                0.0
            }
        })
    }

    /// The Frobenius norm of the slopes' matrix `G` in units of [`POSE_SCALE`] (a bound of its
    /// gain; see [`MAX_SLOPE`]).
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// The coefficients of each axis: `[0]` the intercept (m, rad), `[1..7]` the slopes (m or rad
    /// per unit of [`POSE_SCALE`]).
    pub fn coefficients(&self) -> &[[f64; REGRESSORS]; 6] {
        &self.coefficients
    }

    /// Solve `axis`'s ridge normal equations with their Cholesky factor `factor` ([`ridge_factor`];
    /// a singular matrix has none and keeps the coefficients).
    fn solve(&mut self, axis: usize, factor: &Normal) {
        // L z = b, then Lᵀ x = z.
        let mut x = [0.0; REGRESSORS];
        for i in 0..REGRESSORS {
            let dot: f64 = (0..i).map(|k| factor[i][k] * x[k]).sum();
            x[i] = (self.moments[axis][i] - dot) / factor[i][i];
        }
        for i in (0..REGRESSORS).rev() {
            let dot: f64 = (i + 1..REGRESSORS).map(|k| factor[k][i] * x[k]).sum();
            x[i] = (x[i] - dot) / factor[i][i];
        }
        // Eliminating the intercept first, L's trailing block is the Cholesky factor of S:
        // Gᵀ S G = |L_ssᵀ G|².
        self.evidence[axis] =
            (1..REGRESSORS).map(|i| (i..REGRESSORS).map(|k| factor[k][i] * x[k]).sum::<f64>().powi(2)).sum();
        self.coefficients[axis] = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::stream_rng;
    use rand::RngExt;

    /// An independent solve of the same problem: the dense normal equations of the stored samples,
    /// by Gaussian elimination with partial pivoting. With `step = Some(n)`, samples `n..` have an
    /// intercept of their own (the regressors are `[1_before, 1_after, slopes]`).
    fn direct_solution(
        samples: &[([f64; 6], f64)],
        lambda: f64,
        reference: &[f64; 6],
        step: Option<usize>,
    ) -> Vec<f64> {
        let intercepts = if step.is_some() { 2 } else { 1 };
        let size = intercepts + 6;
        let mut a = vec![vec![0.0; size + 1]; size];
        for (index, (pose, residual)) in samples.iter().enumerate() {
            let weight = lambda.powi((samples.len() - 1 - index) as i32);
            let mut phi = vec![0.0; size];
            phi[usize::from(step.is_some_and(|n| index >= n))] = 1.0;
            for i in 0..6 {
                phi[intercepts + i] = (pose[i] - reference[i]) / POSE_SCALE[i];
            }
            for i in 0..size {
                for j in 0..size {
                    a[i][j] += weight * phi[i] * phi[j];
                }
                a[i][size] += weight * phi[i] * residual;
            }
        }
        for (i, row) in a.iter_mut().enumerate().skip(intercepts) {
            row[i] += SLOPE_RIDGE;
        }
        for column in 0..size {
            let pivot =
                (column..size).max_by(|&p, &q| a[p][column].abs().total_cmp(&a[q][column].abs())).unwrap();
            a.swap(column, pivot);
            let pivot_row = a[column].clone();
            for (index, row) in a.iter_mut().enumerate() {
                if index != column {
                    let factor = row[column] / pivot_row[column];
                    for (cell, pivot_value) in row.iter_mut().zip(&pivot_row).skip(column) {
                        *cell -= factor * pivot_value;
                    }
                }
            }
        }
        (0..size).map(|i| a[i][size] / a[i][i]).collect()
    }

    fn random_pose(rng: &mut impl RngExt) -> [f64; 6] {
        std::array::from_fn(|i| {
            if i < 3 {
                rng.random_range(-0.012..0.012)
            } else {
                rng.random_range(-0.02..0.02)
            }
        })
    }

    fn assert_close(value: &[f64], expected: &[f64]) {
        for (v, e) in value.iter().zip(expected) {
            assert!((v - e).abs() < 1e-12, "{value:?} vs {expected:?}");
        }
    }

    #[test]
    fn the_coefficients_solve_the_weighted_ridge_problem_and_a_restart_splits_the_intercept() {
        let mut rng = stream_rng(7, 0);
        let lambda = 1.0 - 1.0 / 50.0;
        let mut slopes = OffsetSlopes::new(50.0);
        let mut samples = Vec::new();
        for k in 0..200 {
            if k == 120 {
                slopes.restart_intercept(2);
            }
            let pose = random_pose(&mut rng);
            // Axis 2 steps by 2 mm at sample 120.
            let residual: [f64; 6] = std::array::from_fn(|axis| {
                rng.random_range(-1e-3..1e-3) + if axis == 2 && k >= 120 { 2e-3 } else { 0.0 }
            });
            slopes.push(&pose, &residual);
            samples.push((pose, residual));
        }
        let reference = samples[0].0;
        for axis in 0..6 {
            let series: Vec<([f64; 6], f64)> = samples.iter().map(|(p, r)| (*p, r[axis])).collect();
            let coefficients = slopes.coefficients()[axis];
            if axis == 2 {
                // The intercept is the one after the step; the slopes are those of both parts.
                let expected = direct_solution(&series, lambda, &reference, Some(120));
                assert_close(&coefficients[..1], &expected[1..2]);
                assert_close(&coefficients[1..], &expected[2..]);
            } else {
                assert_close(&coefficients, &direct_solution(&series, lambda, &reference, None));
            }
        }
    }

    /// The shared matrix is six regressions' bits: each axis of one regression with steps on axes
    /// 1 and 4 equals a regression fed that axis's residual on all six axes (and its steps on all
    /// six, so that it never shares with another axis's history).
    #[test]
    fn axes_share_one_matrix_until_their_step_and_a_step_stays_on_its_axis() {
        let mut rng = stream_rng(12, 0);
        let steps = [(60, 1), (90, 4), (150, 1)];
        let mut combined = OffsetSlopes::new(80.0);
        let mut alone: Vec<OffsetSlopes> = (0..6).map(|_| OffsetSlopes::new(80.0)).collect();
        for k in 0..220 {
            for &(_, axis) in steps.iter().filter(|(at, _)| *at == k) {
                combined.restart_intercept(axis);
                (0..6).for_each(|a| alone[axis].restart_intercept(a));
            }
            let pose = random_pose(&mut rng);
            let residual: [f64; 6] = std::array::from_fn(|_| rng.random_range(-1e-3..1e-3));
            combined.push(&pose, &residual);
            for (axis, regression) in alone.iter_mut().enumerate() {
                regression.push(&pose, &[residual[axis]; 6]);
            }
        }
        for (axis, regression) in alone.iter().enumerate() {
            assert_eq!(combined.coefficients()[axis], regression.coefficients()[axis], "axis {axis}");
            assert_eq!(combined.evidence[axis], regression.evidence[axis], "axis {axis}");
        }
        assert!(combined.own_information[1].is_some() && combined.own_information[4].is_some());
        assert_eq!(combined.own_information.iter().filter(|own| own.is_none()).count(), 4);
    }

    #[test]
    fn a_linear_offset_field_is_recovered() {
        let mut rng = stream_rng(8, 0);
        let intercept = [1e-3, -2e-3, 5e-4, 1e-3, 0.0, -1e-3];
        // Slopes, per metre or radian of each coordinate (rows) on each axis (columns).
        let gradient: [[f64; 6]; 6] =
            std::array::from_fn(|i| std::array::from_fn(|j| 0.01 * ((i + 2 * j) % 5) as f64 - 0.02));
        let field = |pose: &[f64; 6]| -> [f64; 6] {
            std::array::from_fn(|axis| {
                intercept[axis] + (0..6).map(|i| gradient[i][axis] * pose[i]).sum::<f64>()
            })
        };
        let mut slopes = OffsetSlopes::new(f64::INFINITY);
        let first = random_pose(&mut rng);
        slopes.push(&first, &field(&first));
        for _ in 0..2000 {
            let pose = random_pose(&mut rng);
            slopes.push(&pose, &field(&pose));
        }
        // The ridge (one sample) against ~1000 samples' information: a bias of about 1e-3 of the
        // change (~5e-4 m), inside 1 % of it.
        let probe = random_pose(&mut rng);
        let predicted_change = slopes.slope_term(&probe, &[0.0; 6]);
        for (axis, predicted) in predicted_change.iter().enumerate() {
            let true_change = field(&probe)[axis] - field(&first)[axis];
            assert!((predicted - true_change).abs() < 5e-6, "axis {axis}");
        }
    }

    #[test]
    fn a_platform_held_still_has_no_slopes() {
        let mut slopes = OffsetSlopes::new(100.0);
        let pose = [0.001, 0.002, 0.1185, 0.0, 0.01, 0.0];
        assert_eq!(slopes.slope_term(&[0.0; 6], &[0.0; 6]), [0.0; 6]);
        for k in 0..500 {
            slopes.push(&pose, &[1e-3 + 1e-5 * (k % 2) as f64; 6]);
        }
        assert_eq!(slopes.slope_term(&[0.0; 6], &[0.0; 6]), [0.0; 6], "no excitation, no slope");
        assert!((slopes.coefficients()[0][0] - 1.005e-3).abs() < 1e-6);
        // A restart without a sample after it keeps the coefficients.
        slopes.restart_intercept(0);
        slopes.restart_intercept(0);
        assert!((slopes.coefficients()[0][0] - 1.005e-3).abs() < 1e-6);
    }

    /// Residuals of pure noise (σ 0.7 mm, the thesis's chapter 4) on a moving platform: the
    /// unshrunk slopes' term is the noise fitted, the shrunk one keeps most of it out; a field
    /// well above the noise passes almost whole.
    #[test]
    fn the_slopes_are_shrunk_to_what_the_noise_allows() {
        let sigma = 7e-4;
        let mut rng = stream_rng(9, 0);
        let noise = rand_distr::Normal::new(0.0, sigma).unwrap();
        let (mut noise_only, mut with_field) = (OffsetSlopes::new(4000.0), OffsetSlopes::new(4000.0));
        let first = random_pose(&mut rng);
        let field = |pose: &[f64; 6]| 0.05 * (pose[0] - first[0]);
        for k in 0..4000 {
            let pose = if k == 0 { first } else { random_pose(&mut rng) };
            let residual: [f64; 6] =
                std::array::from_fn(|_| rand_distr::Distribution::sample(&noise, &mut rng));
            noise_only.push(&pose, &residual);
            with_field.push(&pose, &residual.map(|r| r + field(&pose)));
        }
        let (mut raw, mut shrunk, mut kept, mut expected) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..200 {
            let probe = random_pose(&mut rng);
            raw += noise_only.slope_term(&probe, &[0.0; 6]).iter().map(|v| v * v).sum::<f64>();
            shrunk += noise_only.slope_term(&probe, &[sigma; 6]).iter().map(|v| v * v).sum::<f64>();
            kept += with_field.slope_term(&probe, &[sigma; 6])[0].abs();
            expected += field(&probe).abs();
        }
        assert!(shrunk < 0.25 * raw, "shrunk {shrunk:e} vs raw {raw:e}");
        assert!(kept > 0.9 * expected && kept < 1.1 * expected, "{kept} vs {expected}");
    }

    /// A tracker that reports one pose whatever the robot does: the residual is `y − a`, `G = −I`
    /// (gain √6), which is no geometric error; the slopes' term is dropped. `G = 0.08 I` (gain
    /// 0.20) passes.
    #[test]
    fn a_tracker_that_does_not_see_the_motion_gives_no_slopes() {
        let mut rng = stream_rng(10, 0);
        let first = random_pose(&mut rng);
        let (mut frozen, mut plausible) = (OffsetSlopes::new(500.0), OffsetSlopes::new(500.0));
        for k in 0..500 {
            let pose = if k == 0 { first } else { random_pose(&mut rng) };
            frozen.push(&pose, &std::array::from_fn(|axis| first[axis] - pose[axis]));
            plausible.push(&pose, &std::array::from_fn(|axis| 0.08 * (pose[axis] - first[axis])));
        }
        let probe = random_pose(&mut rng);
        assert!((frozen.gain() - 6f64.sqrt()).abs() < 0.05, "{}", frozen.gain());
        assert_eq!(frozen.slope_term(&probe, &[0.0; 6]), [0.0; 6]);
        let term = plausible.slope_term(&probe, &[0.0; 6]);
        for (axis, value) in term.iter().enumerate() {
            let expected = 0.08 * (probe[axis] - first[axis]);
            // Within the ridge's bias (one sample against a few hundred).
            assert!(
                (value - expected).abs() < 0.01 * expected.abs() + 1e-9,
                "axis {axis}: {value} vs {expected}"
            );
        }
    }
}
