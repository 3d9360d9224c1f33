//! `parapose._core.RobotModel`: the validated robot and its kinematics, NumPy in and out.
//!
//! Batch methods release the GIL while they compute. Statuses come back as small integer codes
//! (the `#[repr(u8)]` values of the core enums); `parapose.robot` turns them into typed errors.

use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, ToPyArray};
use parapose_core::kinematics::{
    self, FeasibilityLimits, FkBatchMode, FkBatchSample, FkOptions, FkStatus, IkSolution, KinematicsError,
    PoseAssessment, SingularityTolerances,
};
use parapose_core::model::{IkBranch, LegSpec, ModelError, RobotModel as CoreModel, RobotSpec, LEG_COUNT};
use parapose_core::{presets, Pose};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{checked_six, flat_to_array, matrix, rows, rows_to_array, strict_joints, vector};
use crate::errors::{kinematics_error, model_error};

/// A validated, immutable 6-RSS robot (SI units).
#[pyclass(module = "parapose._core", name = "RobotModel", frozen)]
pub struct PyRobotModel {
    model: CoreModel,
}

fn branch_of(code: i8) -> PyResult<Option<IkBranch>> {
    match code {
        0 => Ok(None),
        1 => Ok(Some(IkBranch::Plus)),
        -1 => Ok(Some(IkBranch::Minus)),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "ik_branch: {other} is not a branch; use 1 (plus), -1 (minus) or 0 (pick at home)"
        ))),
    }
}

type IkArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<u8>>);

fn ik_arrays<'py>(py: Python<'py>, solutions: &[IkSolution]) -> PyResult<IkArrays<'py>> {
    let angles: Vec<[f64; LEG_COUNT]> = solutions.iter().map(|s| s.angles_rad).collect();
    let margins: Vec<[f64; LEG_COUNT]> = solutions.iter().map(|s| s.margins).collect();
    let status: Vec<u8> = solutions.iter().flat_map(|s| s.status.map(|x| x as u8)).collect();
    Ok((rows_to_array(py, angles)?, rows_to_array(py, margins)?, flat_to_array(py, status, LEG_COUNT)?))
}

#[pymethods]
impl PyRobotModel {
    /// Build and validate a robot from per-leg arrays in SI units.
    #[new]
    #[pyo3(signature = (base_joints, crank_axes, crank_references, theta0, l_z, l_bt, l_at, platform_joints, joint_limits, ik_branch, home, tool=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        base_joints: PyReadonlyArray2<'_, f64>,
        crank_axes: PyReadonlyArray2<'_, f64>,
        crank_references: PyReadonlyArray2<'_, f64>,
        theta0: PyReadonlyArray1<'_, f64>,
        l_z: PyReadonlyArray1<'_, f64>,
        l_bt: PyReadonlyArray1<'_, f64>,
        l_at: PyReadonlyArray1<'_, f64>,
        platform_joints: PyReadonlyArray2<'_, f64>,
        joint_limits: PyReadonlyArray2<'_, f64>,
        ik_branch: PyReadonlyArray1<'_, i8>,
        home: PyReadonlyArray1<'_, f64>,
        tool: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let base: [[f64; 3]; LEG_COUNT] = matrix(&base_joints, "base_joints")?;
        let axes: [[f64; 3]; LEG_COUNT] = matrix(&crank_axes, "crank_axes")?;
        let references: [[f64; 3]; LEG_COUNT] = matrix(&crank_references, "crank_references")?;
        let theta0: [f64; LEG_COUNT] = vector(&theta0, "theta0")?;
        let l_z: [f64; LEG_COUNT] = vector(&l_z, "l_z")?;
        let l_bt: [f64; LEG_COUNT] = vector(&l_bt, "l_bt")?;
        let l_at: [f64; LEG_COUNT] = vector(&l_at, "l_at")?;
        let platform: [[f64; 3]; LEG_COUNT] = matrix(&platform_joints, "platform_joints")?;
        let limits: [[f64; 2]; LEG_COUNT] = matrix(&joint_limits, "joint_limits")?;
        let branches = ik_branch.as_array();
        if branches.len() != LEG_COUNT {
            return Err(pyo3::exceptions::PyValueError::new_err("ik_branch: expected shape (6,)"));
        }
        let mut legs = [None; LEG_COUNT];
        for (i, leg) in legs.iter_mut().enumerate() {
            *leg = Some(LegSpec {
                base_joint_m: base[i],
                crank_axis: axes[i],
                crank_reference: references[i],
                theta0_rad: theta0[i],
                l_z_m: l_z[i],
                l_bt_m: l_bt[i],
                l_at_m: l_at[i],
                platform_joint_m: platform[i],
                joint_limits_rad: limits[i],
                ik_branch: branch_of(branches[i])?,
            });
        }
        let spec = RobotSpec {
            legs: legs.map(|leg| leg.expect("every leg was filled above")),
            home: vector(&home, "home")?,
            tool: tool.map(|t| vector(&t, "tool")).transpose()?,
        };
        CoreModel::new(&spec).map(|model| Self { model }).map_err(|e: ModelError| model_error(&e))
    }

    /// The built-in `thesis` robot of the Rust core (the same as the `thesis.toml` preset).
    #[staticmethod]
    fn builtin_thesis() -> PyResult<Self> {
        CoreModel::new(&presets::thesis_spec()).map(|model| Self { model }).map_err(|e| model_error(&e))
    }

    /// The kernel the batch IK runs on this CPU: `avx512`, `avx2` or `baseline` (SSE2 on x86-64).
    #[staticmethod]
    fn simd_level() -> &'static str {
        kinematics::SimdLevel::detected().name()
    }

    /// IK of `(N, 6)` poses: `(angles (N, 6) rad, margins (N, 6), status (N, 6) uint8)`.
    fn ik<'py>(&self, py: Python<'py>, poses: PyReadonlyArray2<'py, f64>) -> PyResult<IkArrays<'py>> {
        let poses = rows::<6>(&poses, "poses")?;
        let mut solutions = vec![IkSolution::default(); poses.len()];
        py.detach(|| kinematics::inverse_kinematics_batch(&self.model, poses, &mut solutions));
        ik_arrays(py, &solutions)
    }

    /// The fast path of `Robot.ik(poses)` (strict): the angles, rad, of a float64 `(6,)` pose or
    /// C-contiguous `(N, 6)` poses, shaped alike, checked (finite, at most `max_abs`) and solved in
    /// one pass; None whenever the batch path must decide (another type or shape, a value to
    /// refuse, a leg not ok), which then returns or raises what it always did.
    fn ik_strict<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
        max_abs: f64,
    ) -> Option<Bound<'py, PyAny>> {
        strict_joints(py, poses, max_abs, |poses, angles| {
            kinematics::inverse_kinematics_angles_batch(&self.model, poses, angles)
        })
    }

    /// The per-call fast path of `Robot.fk(theta)` (guess: the home pose, or a float64 `(6,)`
    /// array): the pose `(6,)`, or None whenever the batch path must decide (as [`Self::ik_one`],
    /// and an angle outside the joint limits, a solve that does not converge).
    #[pyo3(signature = (theta, guess, max_abs))]
    fn fk_one<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        guess: Option<&Bound<'py, PyAny>>,
        max_abs: f64,
    ) -> Option<Bound<'py, PyArray1<f64>>> {
        let theta = checked_six(theta, max_abs)?;
        let guess = match guess {
            None => self.model.home(),
            Some(guess) => Pose::from_array(checked_six(guess, max_abs)?),
        };
        if !self.model.legs().iter().zip(theta).all(|(leg, angle)| leg.within_limits(angle)) {
            return None;
        }
        // Robot.fk's batch call: a chained batch of one starts from the guess with the defaults.
        let mut sample = [FkBatchSample::default()];
        let options = FkOptions::default();
        kinematics::forward_kinematics_batch(
            &self.model,
            &[theta],
            &guess,
            FkBatchMode::Chained,
            &options,
            &mut sample,
        );
        (sample[0].status == FkStatus::Converged).then(|| sample[0].pose.to_pyarray(py))
    }

    /// The per-call fast path of `Robot.jacobian(pose)`: `dtheta/dpose` `(6, 6)`, or None whenever
    /// the checked path must decide (as [`Self::ik_one`], and a pose without a Jacobian).
    fn jacobian_one<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        max_abs: f64,
    ) -> Option<Bound<'py, PyArray2<f64>>> {
        let pose = Pose::from_array(checked_six(pose, max_abs)?);
        let j = kinematics::jacobians(&self.model, &pose).ok()?;
        let rows: Vec<[f64; 6]> = (0..6).map(|r| std::array::from_fn(|c| j.joint_rates[(r, c)])).collect();
        rows_to_array(py, rows).ok()
    }

    /// FK of `(N, 6)` angles: `(poses (N, 6), iterations (N,) uint32, status (N,) uint8)`.
    #[pyo3(signature = (angles, guess, chained=true, max_iterations=50, tolerance_m=1e-14, verify_tolerance_rad=1e-9))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        angles: PyReadonlyArray2<'py, f64>,
        guess: PyReadonlyArray1<'py, f64>,
        chained: bool,
        max_iterations: u32,
        tolerance_m: f64,
        verify_tolerance_rad: f64,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<u32>>, Bound<'py, PyArray1<u8>>)> {
        let angles = rows::<6>(&angles, "angles")?;
        let guess = Pose::from_array(vector(&guess, "guess")?);
        let options = FkOptions { max_iterations, tolerance_m, verify_tolerance_rad, ..FkOptions::default() };
        let mode = if chained { FkBatchMode::Chained } else { FkBatchMode::Cold };
        let mut samples = vec![FkBatchSample::default(); angles.len()];
        py.detach(|| {
            kinematics::forward_kinematics_batch(&self.model, angles, &guess, mode, &options, &mut samples)
        });
        let poses: Vec<[f64; 6]> = samples.iter().map(|s| s.pose).collect();
        let iterations: Vec<u32> = samples.iter().map(|s| s.iterations).collect();
        let status: Vec<u8> = samples.iter().map(|s| s.status as u8).collect();
        Ok((rows_to_array(py, poses)?, iterations.to_pyarray(py), status.to_pyarray(py)))
    }

    /// Jacobians at one pose: `(dtheta/dpose (6, 6), J_x (6, 6), diag J_theta (6,))`.
    #[allow(clippy::type_complexity)]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>)> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        let j =
            kinematics::jacobians(&self.model, &pose).map_err(|e: KinematicsError| kinematics_error(&e))?;
        let to_rows = |m: &nalgebra::Matrix6<f64>| -> Vec<[f64; 6]> {
            (0..6).map(|r| std::array::from_fn(|c| m[(r, c)])).collect()
        };
        let joint_rates = to_rows(&j.joint_rates);
        let platform = to_rows(&j.platform);
        Ok((
            rows_to_array(py, joint_rates)?,
            rows_to_array(py, platform)?,
            j.actuator.as_slice().to_pyarray(py),
        ))
    }

    /// Assess `(N, 6)` poses: `(angles, margins, status, condition (N,), parallel_condition (N,))`.
    #[allow(clippy::type_complexity)]
    fn assess<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<u8>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let poses = rows::<6>(&poses, "poses")?;
        let mut assessments = vec![PoseAssessment::default(); poses.len()];
        py.detach(|| kinematics::assess_batch(&self.model, poses, &mut assessments));
        let solutions: Vec<IkSolution> = assessments.iter().map(|a| a.ik).collect();
        let (angles, margins, status) = ik_arrays(py, &solutions)?;
        let condition: Vec<f64> = assessments.iter().map(|a| a.conditioning.joint_rates).collect();
        let parallel: Vec<f64> = assessments.iter().map(|a| a.conditioning.platform).collect();
        Ok((angles, margins, status, condition.to_pyarray(py), parallel.to_pyarray(py)))
    }

    /// Singularity of one pose: `(kind, serial_legs, min_margin, parallel_condition)`; kind 0 none,
    /// 1 serial, 2 parallel, 3 both.
    #[pyo3(signature = (pose, serial_margin=1e-6, parallel_condition=1e6))]
    fn singularity(
        &self,
        pose: PyReadonlyArray1<'_, f64>,
        serial_margin: f64,
        parallel_condition: f64,
    ) -> PyResult<(u8, [bool; LEG_COUNT], f64, f64)> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        let tolerances = SingularityTolerances { serial_margin, parallel_condition };
        let report =
            kinematics::singularity(&self.model, &pose, &tolerances).map_err(|e| kinematics_error(&e))?;
        Ok((report.kind as u8, report.serial_legs, report.min_margin, report.parallel_condition))
    }

    /// Check a trajectory of `(N, 6)` poses (and optional `(N,)` times, s); returns a dict with
    /// `first_failure` (None or `(sample, leg or None, reason, value)`), `failing_samples`,
    /// `worst_margin`, `worst_condition`, `max_joint_speed` (each `(value, sample)`).
    #[pyo3(signature = (poses, times=None, min_margin=0.0, max_condition=f64::INFINITY, max_joint_speed=f64::INFINITY))]
    fn check_trajectory<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        times: Option<PyReadonlyArray1<'py, f64>>,
        min_margin: f64,
        max_condition: f64,
        max_joint_speed: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let poses = rows::<6>(&poses, "poses")?;
        let times_view = times
            .as_ref()
            .map(|t| t.as_slice())
            .transpose()
            .map_err(|_| pyo3::exceptions::PyValueError::new_err("times: array must be C-contiguous"))?;
        if let Some(t) = times_view {
            if t.len() != poses.len() {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "times: expected {} values (one per pose), got {}",
                    poses.len(),
                    t.len()
                )));
            }
        }
        let limits = FeasibilityLimits { min_margin, max_condition, max_joint_speed_rad_s: max_joint_speed };
        let mut assessments = vec![PoseAssessment::default(); poses.len()];
        let check = py.detach(|| {
            kinematics::assess_batch(&self.model, poses, &mut assessments);
            kinematics::check_trajectory(&assessments, times_view, &limits)
        });
        let out = PyDict::new(py);
        let failure = check.first_failure.map(|f| (f.sample, f.leg, f.reason.name(), f.value));
        out.set_item("first_failure", failure)?;
        out.set_item("failing_samples", check.failing_samples)?;
        out.set_item("worst_margin", check.worst_margin)?;
        out.set_item("worst_condition", check.worst_condition)?;
        out.set_item("max_joint_speed", check.max_joint_speed_rad_s)?;
        Ok(out)
    }

    /// Platform joints `A_i = p + R a_i` in the base frame at `pose` (6,), `(6, 3)` m.
    fn platform_points<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        self.leg_vectors(py, |leg| pose.transform_point(&leg.platform_joint_m).into())
    }

    /// Crank tips `T_i` in the base frame for actuator angles `theta` (6,) rad, `(6, 3)` m.
    fn crank_tips<'py>(
        &self,
        py: Python<'py>,
        theta: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let theta: [f64; LEG_COUNT] = vector(&theta, "theta")?;
        let tips: Vec<[f64; 3]> =
            self.model.legs().iter().zip(theta).map(|(leg, angle)| leg.crank_tip(angle).into()).collect();
        rows_to_array(py, tips)
    }

    /// Base joints `B_i`, `(6, 3)` m.
    #[getter]
    fn base_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_vectors(py, |leg| leg.base_joint_m.into())
    }

    /// Platform joints `a_i` in the platform frame, `(6, 3)` m.
    #[getter]
    fn platform_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_vectors(py, |leg| leg.platform_joint_m.into())
    }

    /// Unit crank axes `u_i`, `(6, 3)`.
    #[getter]
    fn crank_axes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_vectors(py, |leg| leg.crank_axis.into())
    }

    /// Unit crank reference directions `e1_i`, `(6, 3)`.
    #[getter]
    fn crank_references<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_vectors(py, |leg| leg.e1.into())
    }

    /// Crank lengths `L_BT,i`, `(6,)` m.
    #[getter]
    fn crank_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.l_bt_m)
    }

    /// Coupler lengths `L_AT,i`, `(6,)` m.
    #[getter]
    fn coupler_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.l_at_m)
    }

    /// Crank plane offsets `L_z,i` along the axes, `(6,)` m.
    #[getter]
    fn crank_offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.l_z_m)
    }

    /// Crank directions at zero actuator angle `theta0_i`, `(6,)` rad.
    #[getter]
    fn theta0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.theta0_rad)
    }

    /// Joint limits `(6, 2)` rad, columns min and max.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let limits: Vec<[f64; 2]> = self.model.legs().iter().map(|leg| leg.joint_limits_rad).collect();
        rows_to_array(py, limits)
    }

    /// Resolved IK branches `(6,)`: +1 plus, −1 minus.
    #[getter]
    fn ik_branch<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i8>> {
        let branches: Vec<i8> = self.model.legs().iter().map(|leg| leg.ik_branch.sign() as i8).collect();
        branches.to_pyarray(py)
    }

    /// Home pose `(6,)`, m and rad.
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.home().to_array().to_pyarray(py)
    }

    /// Tool frame relative to the platform frame `(6,)`, or None.
    #[getter]
    fn tool<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.model.tool().map(|t| t.to_array().to_pyarray(py))
    }

    /// Mean platform-joint radius, m (scales rotations in condition numbers).
    #[getter]
    fn platform_radius(&self) -> f64 {
        self.model.platform_radius_m()
    }
}

impl PyRobotModel {
    /// The validated core model, for the other bindings.
    pub(crate) fn core(&self) -> &CoreModel {
        &self.model
    }

    fn leg_vectors<'py>(
        &self,
        py: Python<'py>,
        field: impl Fn(&parapose_core::model::Leg) -> [f64; 3],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let values: Vec<[f64; 3]> = self.model.legs().iter().map(field).collect();
        rows_to_array(py, values)
    }

    fn leg_scalars<'py>(
        &self,
        py: Python<'py>,
        field: impl Fn(&parapose_core::model::Leg) -> f64,
    ) -> Bound<'py, PyArray1<f64>> {
        let values: Vec<f64> = self.model.legs().iter().map(field).collect();
        values.to_pyarray(py)
    }
}
