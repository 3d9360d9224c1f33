//! The report of a finished run as a Python dict (SI seconds): its stop, the loop's timing, the
//! real-time grants, the counts, the motion limits and peaks, the explained overruns and the log.

use parapose_rt::time::overruns::OVERRUN_HISTOGRAM_EDGES_NS;
use parapose_rt::time::timing::{DurationSummary, TimingSummary};
use parapose_rt::{OverrunCause, OverrunSummary, RunReport, StopCode};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use strum::VariantArray;

pub(crate) fn durations<'py>(py: Python<'py>, summary: &DurationSummary) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("p50_s", summary.p50_ns as f64 * 1e-9)?;
    out.set_item("p99_s", summary.p99_ns as f64 * 1e-9)?;
    out.set_item("max_s", summary.max_ns as f64 * 1e-9)?;
    out.set_item("mean_s", summary.mean_ns * 1e-9)?;
    Ok(out)
}

/// The loop timing (SI seconds) into `out`.
pub(crate) fn timing_items(out: &Bound<'_, PyDict>, timing: &TimingSummary) -> PyResult<()> {
    let py = out.py();
    out.set_item("ticks", timing.ticks)?;
    out.set_item("overruns", timing.overruns)?;
    out.set_item("max_overrun_s", timing.max_overrun_ns as f64 * 1e-9)?;
    out.set_item("skipped_deadlines", timing.skipped_deadlines)?;
    out.set_item("period_s", timing.period_ns as f64 * 1e-9)?;
    out.set_item("period_error", durations(py, &timing.period_error)?)?;
    out.set_item("lateness", durations(py, &timing.lateness)?)?;
    out.set_item("compute", durations(py, &timing.compute)?)?;
    Ok(())
}

pub(crate) fn report_dict<'py>(py: Python<'py>, report: &RunReport) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let stop = PyDict::new(py);
    let code = report.stop.code;
    // A failed log write: the OS error, which the stop's message names.
    let detail = match (code, &report.log) {
        (StopCode::LogWriteFailed, Some(log)) => log.error.clone(),
        _ => None,
    };
    stop.set_item("code", code.number())?;
    stop.set_item("name", code.name())?;
    match &detail {
        Some(detail) => stop.set_item("message", format!("{}: {detail}", code.message()))?,
        None => stop.set_item("message", code.message())?,
    }
    stop.set_item("detail", detail)?;
    stop.set_item("tick", report.stop.tick)?;
    stop.set_item("time_s", report.stop.time_s)?;
    stop.set_item("index", report.stop.index)?;
    stop.set_item("value", report.stop.value.is_finite().then_some(report.stop.value))?;
    stop.set_item("finished", code == StopCode::Finished)?;
    out.set_item("stop", stop)?;
    let timing = PyDict::new(py);
    timing_items(&timing, &report.timing)?;
    out.set_item("timing", timing)?;
    out.set_item("sched_fifo", report.realtime.fifo.to_string())?;
    out.set_item("memory_lock", report.realtime.memory_lock.to_string())?;
    out.set_item("ticks_run", report.ticks_run)?;
    out.set_item("angle_only_ticks", report.angle_only_ticks)?;
    out.set_item("tracker_samples_used", report.tracker_samples_used)?;
    out.set_item("commands_sent", report.commands_sent)?;
    out.set_item("missed_replies", report.missed_replies)?;
    out.set_item("telemetry_dropped", report.telemetry_dropped)?;
    out.set_item("final_estimate", PyList::new(py, report.final_estimate)?)?;
    let motion = PyDict::new(py);
    let limit = |value: f64| value.is_finite().then_some(value);
    motion.set_item("max_setpoint_rate_rad_s", limit(report.motion_limits.setpoint_rate_rad_s))?;
    motion.set_item("max_oscillation_rad", limit(report.motion_limits.oscillation_rad))?;
    motion.set_item("peak_setpoint_rate_rad_s", report.peak_setpoint_rate.value)?;
    motion.set_item("peak_setpoint_rate_joint", report.peak_setpoint_rate.joint)?;
    motion.set_item("peak_oscillation_rad", report.peak_oscillation.value)?;
    motion.set_item("peak_oscillation_joint", report.peak_oscillation.joint)?;
    out.set_item("motion", motion)?;
    out.set_item("overruns_explained", overruns_dict(py, &report.overruns)?)?;
    let log = match &report.log {
        None => None,
        Some(summary) => {
            let d = PyDict::new(py);
            d.set_item("path", summary.path.display().to_string())?;
            d.set_item("messages", summary.messages)?;
            d.set_item("ticks_received", summary.ticks_received)?;
            d.set_item("error", summary.error.clone())?;
            Some(d)
        }
    };
    out.set_item("log", log)?;
    Ok(out)
}

/// The explained overruns (SI seconds): counts by cause and the largest, each with its window's
/// figures (see `parapose_rt::time::overruns`).
fn overruns_dict<'py>(py: Python<'py>, summary: &OverrunSummary) -> PyResult<Bound<'py, PyDict>> {
    let s = |ns: u64| ns as f64 * 1e-9;
    let out = PyDict::new(py);
    out.set_item("threshold_s", s(summary.threshold_ns))?;
    out.set_item("count", summary.count)?;
    let by_cause = PyDict::new(py);
    for (cause, count) in OverrunCause::VARIANTS.iter().zip(summary.by_cause) {
        by_cause.set_item(cause.name(), count)?;
    }
    out.set_item("by_cause", by_cause)?;
    out.set_item("run_delay_available", summary.run_delay_available)?;
    let edges: Vec<f64> = OVERRUN_HISTOGRAM_EDGES_NS.iter().map(|ns| s(*ns)).collect();
    out.set_item("histogram_edges_s", edges)?;
    out.set_item("histogram", summary.histogram.to_vec())?;
    let largest = PyList::empty(py);
    for r in summary.largest.iter().flatten() {
        let d = PyDict::new(py);
        d.set_item("tick", r.tick)?;
        d.set_item("overrun_s", s(r.overrun_ns))?;
        d.set_item("lateness_s", s(r.lateness_ns))?;
        d.set_item("compute_s", s(r.compute_ns))?;
        d.set_item("cpu_s", s(r.cpu_ns))?;
        d.set_item("exchange_s", s(r.exchange_ns))?;
        d.set_item("run_delay_s", s(r.run_delay_ns))?;
        d.set_item("host_s", s(r.host_ns))?;
        d.set_item("vm_steal_s", s(r.vm_steal_ns))?;
        d.set_item("minor_faults", r.minor_faults)?;
        d.set_item("major_faults", r.major_faults)?;
        d.set_item("voluntary_switches", r.voluntary_switches)?;
        d.set_item("involuntary_switches", r.involuntary_switches)?;
        d.set_item("logger_backlog", r.logger_backlog)?;
        d.set_item("cause", r.cause.name())?;
        largest.append(d)?;
    }
    out.set_item("largest", largest)?;
    Ok(out)
}
