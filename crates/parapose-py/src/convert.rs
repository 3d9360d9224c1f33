//! Conversions between NumPy arrays and the core's fixed-size types, in one place.
//!
//! The Python layer (`parapose.robot`) already coerces to C-contiguous float64 of the right shape
//! and rejects NaN where it matters; these functions check the shape again so that a direct
//! caller of `parapose._core` gets a `ValueError`, never a panic.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods, ToPyArray,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Borrow an `(N, C)` C-contiguous float64 array as `N` rows of `C` values.
pub fn rows<'a, const C: usize>(
    array: &'a PyReadonlyArray2<'_, f64>,
    name: &str,
) -> PyResult<&'a [[f64; C]]> {
    let shape = array.shape();
    if shape[1] != C {
        return Err(PyValueError::new_err(format!("{name}: expected shape (N, {C}), got {shape:?}")));
    }
    // `as_slice` accepts any contiguous layout: a Fortran-ordered array would be misread.
    if !array.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{name}: array must be C-contiguous (np.ascontiguousarray)"
        )));
    }
    let flat =
        array.as_slice().map_err(|_| PyValueError::new_err(format!("{name}: array must be C-contiguous")))?;
    let (chunks, rest) = flat.as_chunks::<C>();
    debug_assert!(rest.is_empty());
    Ok(chunks)
}

/// Read a 1-D float64 array of exactly `C` values.
pub fn vector<const C: usize>(array: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; C]> {
    let view = array.as_array();
    if view.len() != C {
        return Err(PyValueError::new_err(format!("{name}: expected shape ({C},), got ({},)", view.len())));
    }
    let mut out = [0.0; C];
    for (o, v) in out.iter_mut().zip(view.iter()) {
        *o = *v;
    }
    Ok(out)
}

/// The six values of a float64 `(6,)` array when each is finite and at most `max_abs` in
/// magnitude; None otherwise (any other object, dtype or shape too), never an error: the per-call
/// fast paths hand everything else to the checked path, which names what is wrong.
pub fn checked_six(value: &Bound<'_, PyAny>, max_abs: f64) -> Option<[f64; 6]> {
    let array = value.cast::<PyArray1<f64>>().ok()?.try_readonly().ok()?;
    let six: [f64; 6] = array.as_array().as_slice()?.try_into().ok()?;
    six.iter().all(|v| v.is_finite() && v.abs() <= max_abs).then_some(six)
}

/// The strict per-call path of both robot kinds' `ik(poses)`: the joint values that `solve` gives
/// for a float64 `(6,)` pose or C-contiguous `(N, 6)` poses, shaped alike, when every value is
/// finite and at most `max_abs` and `solve` says every leg is ok; None otherwise (the batch path
/// then returns or raises what it always did). `solve` fills the joints of the poses and says
/// whether all are ok; it runs without the GIL for a batch.
pub fn strict_joints<'py>(
    py: Python<'py>,
    poses: &Bound<'py, PyAny>,
    max_abs: f64,
    solve: impl Fn(&[[f64; 6]], &mut [[f64; 6]]) -> bool + Send + Sync,
) -> Option<Bound<'py, PyAny>> {
    if poses.cast::<PyArray1<f64>>().is_ok() {
        let pose = checked_six(poses, max_abs)?;
        let mut joints = [[0.0; 6]];
        return solve(&[pose], &mut joints).then(|| joints[0].to_pyarray(py).into_any());
    }
    let array = poses.cast::<PyArray2<f64>>().ok()?.try_readonly().ok()?;
    let poses = rows::<6>(&array, "poses").ok()?;
    if poses.is_empty() || !poses.as_flattened().iter().all(|v| v.is_finite() && v.abs() <= max_abs) {
        return None;
    }
    let mut joints = vec![[0.0; 6]; poses.len()];
    if !py.detach(|| solve(poses, &mut joints)) {
        return None;
    }
    rows_to_array(py, joints).ok().map(Bound::into_any)
}

/// Read an `(R, C)` float64 array of exactly `R` rows.
pub fn matrix<const R: usize, const C: usize>(
    array: &PyReadonlyArray2<'_, f64>,
    name: &str,
) -> PyResult<[[f64; C]; R]> {
    let view = array.as_array();
    if view.shape() != [R, C] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape ({R}, {C}), got {:?}",
            view.shape()
        )));
    }
    let mut out = [[0.0; C]; R];
    for ((r, c), v) in view.indexed_iter() {
        out[r][c] = *v;
    }
    Ok(out)
}

/// A new `(N, C)` float64 array that takes over `rows` without copying.
pub fn rows_to_array<'py, const C: usize>(
    py: Python<'py>,
    rows: Vec<[f64; C]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    flat_to_array(py, rows.into_flattened(), C)
}

/// A new `(N, C)` array of any element type that takes over a flat vector of `N * C` values.
pub fn flat_to_array<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    columns: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    use numpy::IntoPyArray;
    let row_count = flat.len() / columns;
    flat.into_pyarray(py).reshape([row_count, columns])
}
