//! `ViewServer`: the live view (parapose-rt's `ViewServer`, docs/live-view.md) for Python — started
//! before a run (a taken port refused there), handed to `start_run(view=...)`, or fed a log or a
//! simulation's arrays (`replay`).

use std::sync::Mutex;

use numpy::PyReadonlyArray2;
use parapose_rt::telemetry::records::{LoopPhase, TickRecord};
use parapose_rt::{
    FeedbackMode, TelemetryItem, TrackerRecord, TrackerSample, ViewError, ViewOptions, ViewServer, ViewStats,
    ViewTap,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::rows;
use crate::robot::PyRobotModel;
use crate::run_error::{invalid, refused};
use crate::sim_config::core_model;

/// A running live view; stops on `close()` (or when collected).
#[pyclass(name = "ViewServer", module = "parapose._core", frozen)]
pub struct PyViewServer {
    server: Mutex<Option<ViewServer>>,
}

fn view_error(error: ViewError) -> PyErr {
    match error {
        ViewError::Bind { .. } => refused("view_port_in_use", error.to_string()),
        ViewError::InvalidSetting { .. } => invalid(error.to_string()),
        ViewError::Server(_) => refused("view_failed", error.to_string()),
    }
}

fn stats_dict<'py>(py: Python<'py>, stats: ViewStats) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("ticks", stats.ticks)?;
    dict.set_item("scenes", stats.scenes)?;
    dict.set_item("dropped", stats.dropped)?;
    dict.set_item("clients", stats.clients)?;
    Ok(dict)
}

impl PyViewServer {
    /// A tap for a run on this machine's clock; `None` once closed.
    pub(crate) fn live_tap(&self) -> Option<ViewTap> {
        self.server.lock().ok()?.as_ref().map(ViewServer::live_tap)
    }
}

#[pymethods]
impl PyViewServer {
    #[new]
    #[pyo3(signature = (model, *, host = "127.0.0.1".to_string(), port = 8765, scene_rate_hz = 30.0, client_backlog = 1024))]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyRobotModel>,
        host: String,
        port: u16,
        scene_rate_hz: f64,
        client_backlog: usize,
    ) -> PyResult<Self> {
        let model = core_model(model)?;
        let options = ViewOptions { host, port, scene_rate_hz, client_backlog, ..ViewOptions::default() };
        let server = py.detach(|| ViewServer::start(model, options)).map_err(view_error)?;
        Ok(Self { server: Mutex::new(Some(server)) })
    }

    /// The TCP port it listens on (0 once closed).
    #[getter]
    fn port(&self) -> u16 {
        self.server.lock().ok().and_then(|s| s.as_ref().map(ViewServer::port)).unwrap_or(0)
    }

    /// `{"ticks", "scenes", "dropped", "clients"}` so far.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let stats =
            self.server.lock().ok().and_then(|s| s.as_ref().map(ViewServer::stats)).unwrap_or_default();
        stats_dict(py, stats)
    }

    /// Show recorded ticks at `speed` × real time (GIL released; returns when the last is handed
    /// over): `time_s` (N,) trajectory time, `log_time_ns` (N,) ns since the epoch, the poses
    /// (N, 6) m and rad, the joints (N, 6) rad; tracker samples `tracker_log_time_ns` (M,) with
    /// their poses (M, 6), optional.
    #[pyo3(signature = (time_s, log_time_ns, pose_setpoint, pose_estimate, joint_setpoints_rad, joint_angles_rad, tracker_log_time_ns = None, tracker_pose = None, *, speed = 1.0))]
    #[allow(clippy::too_many_arguments)] // the Python signature's arrays
    fn replay(
        &self,
        py: Python<'_>,
        time_s: Vec<f64>,
        log_time_ns: Vec<u64>,
        pose_setpoint: PyReadonlyArray2<'_, f64>,
        pose_estimate: PyReadonlyArray2<'_, f64>,
        joint_setpoints_rad: PyReadonlyArray2<'_, f64>,
        joint_angles_rad: PyReadonlyArray2<'_, f64>,
        tracker_log_time_ns: Option<Vec<u64>>,
        tracker_pose: Option<PyReadonlyArray2<'_, f64>>,
        speed: f64,
    ) -> PyResult<()> {
        let n = time_s.len();
        let setpoints = rows::<6>(&pose_setpoint, "pose_setpoint")?;
        let estimates = rows::<6>(&pose_estimate, "pose_estimate")?;
        let joint_setpoints = rows::<6>(&joint_setpoints_rad, "joint_setpoints_rad")?;
        let angles = rows::<6>(&joint_angles_rad, "joint_angles_rad")?;
        if [log_time_ns.len(), setpoints.len(), estimates.len(), joint_setpoints.len(), angles.len()]
            .iter()
            .any(|len| *len != n)
        {
            return Err(invalid(format!("replay: every tick array needs {n} rows (time_s has {n})")));
        }
        let tracker_times = tracker_log_time_ns.unwrap_or_default();
        let tracker_poses = match &tracker_pose {
            Some(poses) => rows::<6>(poses, "tracker_pose")?.to_vec(),
            None => Vec::new(),
        };
        if tracker_poses.len() != tracker_times.len() {
            return Err(invalid("replay: tracker_pose needs one row per tracker_log_time_ns".into()));
        }
        let mut items = Vec::with_capacity(n + tracker_times.len());
        let mut next_sample = 0;
        for k in 0..n {
            while next_sample < tracker_times.len() && tracker_times[next_sample] <= log_time_ns[k] {
                let sample = TrackerSample {
                    pose: tracker_poses[next_sample],
                    arrival_ns: tracker_times[next_sample],
                    sequence: next_sample as u64 + 1,
                    capture_ns: None,
                };
                items.push(TelemetryItem::Tracker(TrackerRecord { tick: k as u64, sample, accepted: true }));
                next_sample += 1;
            }
            items.push(TelemetryItem::Tick(TickRecord {
                tick: k as u64,
                time_s: time_s[k],
                monotonic_ns: log_time_ns[k],
                phase: LoopPhase::Running,
                feedback: FeedbackMode::Fused,
                pose_setpoint: setpoints[k],
                pose_estimate: estimates[k],
                joint_setpoints_rad: joint_setpoints[k],
                joint_angles_rad: angles[k],
                voltages_v: [f64::NAN; 6],
                actuator_flags: 0,
                tracker_age_s: f64::NAN,
                period_error_ns: 0,
                compute_ns: 0,
            }));
        }
        let guard =
            self.server.lock().map_err(|_| refused("view_failed", "the view's lock is poisoned".into()))?;
        let server = guard.as_ref().ok_or_else(|| invalid("the view is closed".into()))?;
        py.detach(|| server.replay(&items, speed)).map_err(view_error)
    }

    /// Stop the server once the runs and replays handed to it are shown; what it did.
    fn close<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let server = self.server.lock().ok().and_then(|mut s| s.take());
        let stats = match server {
            Some(server) => py.detach(|| server.finish()),
            None => ViewStats::default(),
        };
        stats_dict(py, stats)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyViewServer>()
}
