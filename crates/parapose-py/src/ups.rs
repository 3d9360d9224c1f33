//! `parapose._core.UpsModel`: the validated 6-UPS (Stewart) robot and its kinematics, NumPy in
//! and out. Joint values are strut readings in m (the RSS `RobotModel`'s are crank angles in rad).

use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, ToPyArray};
use parapose_core::kinematics::ups::{
    self, UpsFeasibilityLimits, UpsFkOptions, UpsIkSolution, UpsPoseAssessment,
};
use parapose_core::kinematics::{self, Conditioning, SingularityTolerances};
use parapose_core::model::LEG_COUNT;
use parapose_core::model_ups::{UpsLeg, UpsLegSpec, UpsModel as CoreModel, UpsSpec};
use parapose_core::{presets, Pose};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{flat_to_array, matrix, rows, rows_to_array, strict_joints, vector};
use crate::errors::{kinematics_error, model_error};

/// A validated, immutable 6-UPS robot (SI units).
#[pyclass(module = "parapose._core", name = "UpsModel", frozen)]
pub struct PyUpsModel {
    model: CoreModel,
}

type UpsIkArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<u8>>,
);

fn ik_arrays<'py>(py: Python<'py>, solutions: &[UpsIkSolution]) -> PyResult<UpsIkArrays<'py>> {
    let joints: Vec<[f64; LEG_COUNT]> = solutions.iter().map(|s| s.joints_m()).collect();
    let base: Vec<[f64; LEG_COUNT]> = solutions.iter().map(|s| s.legs.map(|l| l.base_cone_rad())).collect();
    let platform: Vec<[f64; LEG_COUNT]> =
        solutions.iter().map(|s| s.legs.map(|l| l.platform_cone_rad())).collect();
    let status: Vec<u8> = solutions.iter().flat_map(|s| s.status().map(|x| x as u8)).collect();
    Ok((
        rows_to_array(py, joints)?,
        rows_to_array(py, base)?,
        rows_to_array(py, platform)?,
        flat_to_array(py, status, LEG_COUNT)?,
    ))
}

/// A neutral axis row: NaN in every component means "the strut direction at home".
fn neutral_axis(row: [f64; 3]) -> Option<[f64; 3]> {
    if row.iter().all(|v| v.is_nan()) {
        None
    } else {
        Some(row)
    }
}

#[pymethods]
impl PyUpsModel {
    /// Build and validate a 6-UPS robot from per-leg arrays in SI units. A neutral-axis row of
    /// three NaN means the strut direction at home.
    #[new]
    #[pyo3(signature = (base_joints, platform_joints, strut_offsets, strokes, base_cone_limits, platform_cone_limits, base_neutral_axes, platform_neutral_axes, home, tool=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        base_joints: PyReadonlyArray2<'_, f64>,
        platform_joints: PyReadonlyArray2<'_, f64>,
        strut_offsets: PyReadonlyArray1<'_, f64>,
        strokes: PyReadonlyArray2<'_, f64>,
        base_cone_limits: PyReadonlyArray1<'_, f64>,
        platform_cone_limits: PyReadonlyArray1<'_, f64>,
        base_neutral_axes: PyReadonlyArray2<'_, f64>,
        platform_neutral_axes: PyReadonlyArray2<'_, f64>,
        home: PyReadonlyArray1<'_, f64>,
        tool: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let base: [[f64; 3]; LEG_COUNT] = matrix(&base_joints, "base_joints")?;
        let platform: [[f64; 3]; LEG_COUNT] = matrix(&platform_joints, "platform_joints")?;
        let offsets: [f64; LEG_COUNT] = vector(&strut_offsets, "strut_offsets")?;
        let strokes: [[f64; 2]; LEG_COUNT] = matrix(&strokes, "strokes")?;
        let base_cones: [f64; LEG_COUNT] = vector(&base_cone_limits, "base_cone_limits")?;
        let platform_cones: [f64; LEG_COUNT] = vector(&platform_cone_limits, "platform_cone_limits")?;
        let base_axes: [[f64; 3]; LEG_COUNT] = matrix(&base_neutral_axes, "base_neutral_axes")?;
        let platform_axes: [[f64; 3]; LEG_COUNT] = matrix(&platform_neutral_axes, "platform_neutral_axes")?;
        let legs = std::array::from_fn(|i| UpsLegSpec {
            base_joint_m: base[i],
            platform_joint_m: platform[i],
            strut_offset_m: offsets[i],
            stroke_m: strokes[i],
            base_cone_limit_rad: base_cones[i],
            platform_cone_limit_rad: platform_cones[i],
            base_neutral_axis: neutral_axis(base_axes[i]),
            platform_neutral_axis: neutral_axis(platform_axes[i]),
        });
        let tool = tool.map(|t| vector::<6>(&t, "tool")).transpose()?;
        let spec = UpsSpec { legs, home: vector(&home, "home")?, tool };
        CoreModel::new(&spec).map(|model| Self { model }).map_err(|e| model_error(&e))
    }

    /// The built-in `linuxcnc-hexapod` robot of the Rust core (the same as its TOML preset).
    #[staticmethod]
    fn builtin_linuxcnc_hexapod() -> PyResult<Self> {
        CoreModel::new(&presets::linuxcnc_hexapod_spec())
            .map(|model| Self { model })
            .map_err(|e| model_error(&e))
    }

    /// IK of `(N, 6)` poses: `(joints (N, 6) m, base_cone (N, 6) rad, platform_cone (N, 6) rad,
    /// status (N, 6) uint8)`.
    fn ik<'py>(&self, py: Python<'py>, poses: PyReadonlyArray2<'py, f64>) -> PyResult<UpsIkArrays<'py>> {
        let poses = rows::<6>(&poses, "poses")?;
        let mut solutions = vec![UpsIkSolution::default(); poses.len()];
        py.detach(|| kinematics::ups_inverse_kinematics_batch(&self.model, poses, &mut solutions));
        ik_arrays(py, &solutions)
    }

    /// The fast path of `StewartRobot.ik(poses)` (strict): the strut readings, m, of a float64
    /// `(6,)` pose or C-contiguous `(N, 6)` poses, shaped alike, checked (finite, at most
    /// `max_abs`) and solved in one pass; None whenever the batch path must decide (another type or
    /// shape, a value to refuse, a leg outside its stroke or cones).
    fn ik_strict<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
        max_abs: f64,
    ) -> Option<Bound<'py, PyAny>> {
        strict_joints(py, poses, max_abs, |poses, joints| {
            kinematics::ups_joints_strict_batch(&self.model, poses, joints)
        })
    }

    /// FK of `(N, 6)` joints (m): `(poses (N, 6), iterations (N,) uint32, status (N,) uint8)`;
    /// `chained`: each sample starts from the previous solution (the guess after a failure).
    /// A failed sample's pose is NaN.
    #[pyo3(signature = (joints, guess, chained=true, max_iterations=30, tolerance_m=1e-14, verify_tolerance_m=1e-11))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        guess: PyReadonlyArray1<'py, f64>,
        chained: bool,
        max_iterations: u32,
        tolerance_m: f64,
        verify_tolerance_m: f64,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<u32>>, Bound<'py, PyArray1<u8>>)> {
        let joints = rows::<6>(&joints, "joints")?;
        let guess = Pose::from_array(vector(&guess, "guess")?);
        let options =
            UpsFkOptions { max_iterations, tolerance_m, verify_tolerance_m, ..UpsFkOptions::default() };
        let (poses, iterations, status) = py.detach(|| {
            let mut start = guess;
            let mut out = (Vec::with_capacity(joints.len()), Vec::new(), Vec::new());
            for sample in joints {
                match ups::forward_kinematics(&self.model, sample, &start, &options) {
                    Ok(solution) => {
                        out.0.push(solution.pose.to_array());
                        out.1.push(solution.iterations);
                        out.2.push(0u8);
                        if chained {
                            start = solution.pose;
                        }
                    }
                    Err(failure) => {
                        out.0.push([f64::NAN; 6]);
                        out.1.push(failure.iterations);
                        out.2.push(failure.status as u8);
                    }
                }
            }
            out
        });
        Ok((rows_to_array(py, poses)?, iterations.to_pyarray(py), status.to_pyarray(py)))
    }

    /// Jacobians at one pose: `(dq/dpose (6, 6) m/m and m/rad, line Jacobian (6, 6): rows
    /// [n_i, (R a_i) x n_i])`.
    #[allow(clippy::type_complexity)]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        let j = ups::jacobians(&self.model, &pose).map_err(|e| kinematics_error(&e))?;
        let to_rows = |m: &nalgebra::Matrix6<f64>| -> Vec<[f64; 6]> {
            (0..6).map(|r| std::array::from_fn(|c| m[(r, c)])).collect()
        };
        Ok((rows_to_array(py, to_rows(&j.joint_rates))?, rows_to_array(py, to_rows(&j.line))?))
    }

    /// Assess `(N, 6)` poses: `(joints, base_cone, platform_cone, status, condition (N,),
    /// parallel_condition (N,))`.
    #[allow(clippy::type_complexity)]
    fn assess<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<u8>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let assessments = self.assessments(py, &poses)?;
        let solutions: Vec<UpsIkSolution> = assessments.iter().map(|a| a.ik).collect();
        let (joints, base, platform, status) = ik_arrays(py, &solutions)?;
        let condition: Vec<f64> = assessments.iter().map(|a| a.conditioning.joint_rates).collect();
        let parallel: Vec<f64> = assessments.iter().map(|a| a.conditioning.platform).collect();
        Ok((joints, base, platform, status, condition.to_pyarray(py), parallel.to_pyarray(py)))
    }

    /// Singularity of one pose: `(kind, parallel_condition)`; kind 0 none, 2 parallel.
    #[pyo3(signature = (pose, parallel_condition=1e6))]
    fn singularity(&self, pose: PyReadonlyArray1<'_, f64>, parallel_condition: f64) -> PyResult<(u8, f64)> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        let tolerances = SingularityTolerances { parallel_condition, ..SingularityTolerances::default() };
        let report = ups::singularity(&self.model, &pose, &tolerances).map_err(|e| kinematics_error(&e))?;
        Ok((report.kind as u8, report.parallel_condition))
    }

    /// Check a trajectory of `(N, 6)` poses (and optional `(N,)` times, s); returns a dict with
    /// `first_failure` (None or `(sample, leg or None, reason, value, limit)`), `failing_samples`,
    /// `worst_stroke_margin` (m), `worst_base_cone`, `worst_platform_cone` (rad),
    /// `worst_condition`, `max_joint_speed` (m/s), each `(value, sample)`.
    #[pyo3(signature = (poses, times=None, max_condition=f64::INFINITY, max_joint_speed=f64::INFINITY))]
    fn check_trajectory<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        times: Option<PyReadonlyArray1<'py, f64>>,
        max_condition: f64,
        max_joint_speed: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let assessments = self.assessments(py, &poses)?;
        let times_view = times
            .as_ref()
            .map(|t| t.as_slice())
            .transpose()
            .map_err(|_| PyValueError::new_err("times: array must be C-contiguous"))?;
        if let Some(t) = times_view {
            if t.len() != assessments.len() {
                return Err(PyValueError::new_err(format!(
                    "times: expected {} values (one per pose), got {}",
                    assessments.len(),
                    t.len()
                )));
            }
        }
        let limits = UpsFeasibilityLimits { max_condition, max_joint_speed_m_s: max_joint_speed };
        let check = py.detach(|| ups::check_trajectory(&self.model, &assessments, times_view, &limits));
        let out = PyDict::new(py);
        let failure = check.first_failure.map(|f| (f.sample, f.leg, f.reason.name(), f.value, f.limit));
        out.set_item("first_failure", failure)?;
        out.set_item("failing_samples", check.failing_samples)?;
        out.set_item("worst_stroke_margin", check.worst_stroke_margin_m)?;
        out.set_item("worst_base_cone", check.worst_base_cone_rad)?;
        out.set_item("worst_platform_cone", check.worst_platform_cone_rad)?;
        out.set_item("worst_condition", check.worst_condition)?;
        out.set_item("max_joint_speed", check.max_joint_speed_m_s)?;
        Ok(out)
    }

    /// Platform joints `A_i = p + R a_i` in the base frame at `pose` (6,), `(6, 3)` m.
    fn platform_points<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = Pose::from_array(vector(&pose, "pose")?);
        self.leg_rows(py, |leg| pose.transform_point(&leg.platform_joint_m).into())
    }

    /// Base joints `B_i`, `(6, 3)` m.
    #[getter]
    fn base_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_rows(py, |leg| leg.base_joint_m.into())
    }

    /// Platform joints `a_i` in the platform frame, `(6, 3)` m.
    #[getter]
    fn platform_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_rows(py, |leg| leg.platform_joint_m.into())
    }

    /// Neutral axes of the base joints (resolved), base frame, `(6, 3)`.
    #[getter]
    fn base_neutral_axes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_rows(py, |leg| leg.base_neutral_axis.into())
    }

    /// Neutral axes of the platform joints (resolved), platform frame, `(6, 3)`.
    #[getter]
    fn platform_neutral_axes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.leg_rows(py, |leg| leg.platform_neutral_axis.into())
    }

    /// Strut offsets, `(6,)` m.
    #[getter]
    fn strut_offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.strut_offset_m)
    }

    /// Strokes `(q_min, q_max)`, `(6, 2)` m.
    #[getter]
    fn strokes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_to_array(py, self.model.legs().iter().map(|leg| leg.stroke_m).collect())
    }

    /// Cone limits of the base joints, `(6,)` rad.
    #[getter]
    fn base_cone_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.base_cone_limit_rad)
    }

    /// Cone limits of the platform joints, `(6,)` rad.
    #[getter]
    fn platform_cone_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.leg_scalars(py, |leg| leg.platform_cone_limit_rad)
    }

    /// Home pose `(6,)`, m and rad.
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.home().to_array().to_pyarray(py)
    }

    /// Tool frame `(6,)` relative to the platform frame, or None.
    #[getter]
    fn tool<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.model.tool().map(|t| t.to_array().to_pyarray(py))
    }

    /// Mean distance of the platform joints from the platform origin, m.
    #[getter]
    fn platform_radius(&self) -> f64 {
        self.model.platform_radius_m()
    }
}

impl PyUpsModel {
    /// The validated core model, for the other bindings.
    pub(crate) fn core(&self) -> &CoreModel {
        &self.model
    }

    fn assessments(
        &self,
        py: Python<'_>,
        poses: &PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Vec<UpsPoseAssessment>> {
        let poses = rows::<6>(poses, "poses")?;
        let unassessed = UpsPoseAssessment {
            ik: UpsIkSolution::default(),
            conditioning: Conditioning { joint_rates: f64::INFINITY, platform: f64::INFINITY },
        };
        let mut assessments = vec![unassessed; poses.len()];
        py.detach(|| kinematics::ups_assess_batch(&self.model, poses, &mut assessments));
        Ok(assessments)
    }

    fn leg_rows<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(&UpsLeg) -> [f64; 3],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_to_array(py, self.model.legs().iter().map(f).collect())
    }

    fn leg_scalars<'py>(&self, py: Python<'py>, f: impl Fn(&UpsLeg) -> f64) -> Bound<'py, PyArray1<f64>> {
        self.model.legs().iter().map(f).collect::<Vec<f64>>().to_pyarray(py)
    }
}
