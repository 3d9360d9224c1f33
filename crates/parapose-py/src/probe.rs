//! `_core.probe_tracker`: connect to a motion-capture tracker for a while and report every rigid
//! body it streams (the registry's `TrackerConfig::probe`), for `parapose tracker probe`.

use std::time::Duration;

use parapose_rt::drivers::mocap::{BodyReport, ProbeReport};
use parapose_rt::drivers::{TrackerProbeError, MOCAP_TRACKER_KINDS};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::drivers::tracker_config;
use crate::run_error::{invalid, refused};

/// How long a probe may listen, s.
const PROBE_DURATION_S: (f64, f64) = (0.1, 600.0);

fn body_dict<'py>(py: Python<'py>, body: &BodyReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", body.id)?;
    d.set_item("name", body.name.as_deref())?;
    d.set_item("frames_seen", body.frames_seen)?;
    d.set_item("frames_tracked", body.frames_tracked)?;
    d.set_item("rate_hz", body.rate_hz)?;
    d.set_item("interval_jitter_s", body.interval_jitter_s)?;
    d.set_item("latency_s", body.latency_s)?;
    d.set_item("last_pose", body.last_pose.map(|p| p.to_vec()))?;
    Ok(d)
}

fn report_dict<'py>(py: Python<'py>, report: &ProbeReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("protocol", report.protocol)?;
    d.set_item("version", &report.version)?;
    d.set_item("frames", report.frames)?;
    d.set_item("refused", report.refused)?;
    d.set_item("frame_gaps", report.frame_gaps)?;
    let bodies = PyList::empty(py);
    for body in &report.bodies {
        bodies.append(body_dict(py, body)?)?;
    }
    d.set_item("bodies", bodies)?;
    d.set_item("diagnoses", report.diagnoses.clone())?;
    Ok(d)
}

/// Listen to the motion-capture tracker of `tracker` (a run file's tracker dict; its body keys
/// are not needed) for `duration_s` seconds (GIL released) and report what it streams.
///
/// Raises `RunError`: `invalid_argument` for a bad dict, a duration outside 0.1 … 600 s or a kind
/// that streams no rigid bodies; `tracker_unavailable` when the tracker cannot be reached or
/// refuses the connection (the message says why and what to change).
#[pyfunction]
pub fn probe_tracker<'py>(
    py: Python<'py>,
    tracker: &Bound<'py, PyAny>,
    duration_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (low, high) = PROBE_DURATION_S;
    if !(low..=high).contains(&duration_s) {
        return Err(invalid(format!("probe duration {duration_s} s: give {low} to {high} s")));
    }
    let config = tracker_config(Some(tracker))?;
    let report = py.detach(|| config.probe(Duration::from_secs_f64(duration_s))).map_err(|e| match e {
        TrackerProbeError::NotMotionCapture { .. } => invalid(e.to_string()),
        TrackerProbeError::Open(open) => refused("tracker_unavailable", open.to_string()),
    })?;
    report_dict(py, &report)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(probe_tracker, m)?)?;
    m.add("MOCAP_TRACKER_KINDS", MOCAP_TRACKER_KINDS.to_vec())?;
    Ok(())
}
