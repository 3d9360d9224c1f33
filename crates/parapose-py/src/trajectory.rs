//! The thesis trajectories, sampled at given times.

use numpy::{PyArray2, PyReadonlyArray1};
use parapose_core::trajectory::ThesisTrajectory;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use strum::VariantArray;

use crate::convert::rows_to_array;

fn preset(name: &str) -> PyResult<ThesisTrajectory> {
    name.parse::<ThesisTrajectory>().map_err(|_| {
        let names: Vec<&str> = ThesisTrajectory::VARIANTS.iter().map(|t| t.name()).collect();
        PyValueError::new_err(format!(
            "unknown thesis trajectory {name:?}; choose one of {}",
            names.join(", ")
        ))
    })
}

/// Names of the thesis trajectories.
#[pyfunction]
pub fn thesis_trajectory_names() -> Vec<&'static str> {
    ThesisTrajectory::VARIANTS.iter().map(|t| t.name()).collect()
}

/// Default duration of a thesis trajectory, s.
#[pyfunction]
pub fn thesis_trajectory_duration(name: &str) -> PyResult<f64> {
    Ok(preset(name)?.default_duration_s())
}

/// Poses `(N, 6)` (m, rad) of a thesis trajectory at times `(N,)` s.
#[pyfunction]
pub fn thesis_trajectory<'py>(
    py: Python<'py>,
    name: &str,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let trajectory = preset(name)?;
    let poses: Vec<[f64; 6]> = times.as_array().iter().map(|t| trajectory.pose_at(*t).to_array()).collect();
    rows_to_array(py, poses)
}
