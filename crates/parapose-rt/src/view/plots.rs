//! The view's plot-ready topics: JSON messages (JSON Schema `parapose.view.*`), units in the field
//! names, built on the view's thread from the telemetry records (docs/live-view.md).

use serde_json::{json, Value};

use crate::safety::stop::StopReason;
use crate::telemetry::records::TickRecord;

/// The plot topics, each published at the scene's rate on `/plot/NAME` and at every tick on
/// `/plot/NAME/full` (sent only to a client that subscribes to it).
pub const PLOT_NAMES: [&str; 5] = ["pose_error", "joints", "tracker", "loop", "status"];

/// Indices into [`PLOT_NAMES`].
pub(super) const POSE_ERROR: usize = 0;
pub(super) const JOINTS: usize = 1;
pub(super) const TRACKER: usize = 2;
pub(super) const LOOP: usize = 3;

const NUMBER: &str = r#"{"type":["number","null"]}"#;
const INTEGER: &str = r#"{"type":"integer"}"#;
const TEXT: &str = r#"{"type":["string","null"]}"#;
const SIX: &str = r#"{"type":"array","items":{"type":["number","null"]},"minItems":6,"maxItems":6}"#;

/// The fields of each plot topic (name, JSON Schema of the value), after `timestamp`, `tick` and
/// `time_s`.
fn fields(plot: usize) -> &'static [(&'static str, &'static str)] {
    match plot {
        POSE_ERROR => &[
            ("x_mm", NUMBER),
            ("y_mm", NUMBER),
            ("z_mm", NUMBER),
            ("alpha_mrad", NUMBER),
            ("beta_mrad", NUMBER),
            ("gamma_mrad", NUMBER),
            ("position_norm_mm", NUMBER),
        ],
        JOINTS => &[("setpoints_deg", SIX), ("angles_deg", SIX), ("errors_deg", SIX), ("voltages_v", SIX)],
        TRACKER => &[("age_ms", NUMBER), ("rate_hz", NUMBER), ("samples", INTEGER)],
        LOOP => &[("period_error_us", NUMBER), ("compute_us", NUMBER)],
        _ => &[
            // status
            ("phase", TEXT),
            ("feedback", TEXT),
            ("actuator_flags", INTEGER),
            ("view_dropped", INTEGER),
            ("stop_code", TEXT),
            ("stop_message", TEXT),
        ],
    }
}

/// The JSON Schema of plot topic `plot`.
pub(super) fn schema(plot: usize) -> String {
    let mut properties = vec![
        r#""timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#
            .to_string(),
        format!(r#""tick":{INTEGER}"#),
        format!(r#""time_s":{NUMBER}"#),
    ];
    properties.extend(fields(plot).iter().map(|(name, kind)| format!(r#""{name}":{kind}"#)));
    format!(
        r#"{{"title":"parapose.view.{}","type":"object","properties":{{{}}}}}"#,
        PLOT_NAMES[plot],
        properties.join(",")
    )
}

/// What the plots need besides the tick record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct PlotContext {
    /// Tracker samples in the last second, Hz.
    pub tracker_rate_hz: f64,
    /// Tracker samples so far.
    pub tracker_samples: u64,
    /// Items the tick could not hand to the view (its ring was full).
    pub view_dropped: u64,
    /// The stop, once it came.
    pub stop: Option<StopReason>,
}

fn finite(value: f64) -> Value {
    if value.is_finite() {
        json!(value)
    } else {
        Value::Null
    }
}

fn scaled(values: &[f64; 6], scale: f64) -> Value {
    Value::Array(values.iter().map(|v| finite(v * scale)).collect())
}

/// The message of plot topic `plot` for tick `r`, log time `log_time_ns` (ns since the epoch).
pub(super) fn message(plot: usize, r: &TickRecord, context: &PlotContext, log_time_ns: u64) -> Value {
    let mut message = json!({
        "timestamp": {"sec": log_time_ns / 1_000_000_000, "nsec": log_time_ns % 1_000_000_000},
        "tick": r.tick,
        "time_s": finite(r.time_s),
    });
    let error: [f64; 6] = std::array::from_fn(|i| r.pose_setpoint[i] - r.pose_estimate[i]);
    let degrees = 180.0 / std::f64::consts::PI;
    let body = match plot {
        POSE_ERROR => json!({
            "x_mm": finite(error[0] * 1e3),
            "y_mm": finite(error[1] * 1e3),
            "z_mm": finite(error[2] * 1e3),
            "alpha_mrad": finite(error[3] * 1e3),
            "beta_mrad": finite(error[4] * 1e3),
            "gamma_mrad": finite(error[5] * 1e3),
            "position_norm_mm": finite(error[..3].iter().map(|e| e * e).sum::<f64>().sqrt() * 1e3),
        }),
        JOINTS => {
            let errors: [f64; 6] = std::array::from_fn(|i| r.joint_setpoints_rad[i] - r.joint_angles_rad[i]);
            json!({
                "setpoints_deg": scaled(&r.joint_setpoints_rad, degrees),
                "angles_deg": scaled(&r.joint_angles_rad, degrees),
                "errors_deg": scaled(&errors, degrees),
                "voltages_v": scaled(&r.voltages_v, 1.0),
            })
        }
        TRACKER => json!({
            "age_ms": finite(r.tracker_age_s * 1e3),
            "rate_hz": finite(context.tracker_rate_hz),
            "samples": context.tracker_samples,
        }),
        LOOP => json!({
            "period_error_us": finite(r.period_error_ns as f64 / 1e3),
            "compute_us": finite(r.compute_ns as f64 / 1e3),
        }),
        _ => json!({
            "phase": r.phase.name(),
            "feedback": r.feedback.name(),
            "actuator_flags": r.actuator_flags,
            "view_dropped": context.view_dropped,
            "stop_code": context.stop.map(|s| s.code.name()),
            "stop_message": context.stop.map(|s| s.to_string()),
        }),
    };
    if let (Value::Object(target), Value::Object(extra)) = (&mut message, body) {
        target.extend(extra);
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_and_names_the_messages_fields() {
        let record = TickRecord {
            tick: 7,
            time_s: 0.007,
            monotonic_ns: 0,
            phase: crate::telemetry::records::LoopPhase::Running,
            feedback: crate::safety::feedback::FeedbackMode::Fused,
            pose_setpoint: [0.001, 0.0, 0.2, 0.0, 0.0, 0.0],
            pose_estimate: [0.0, 0.0, 0.2, 0.0, 0.0, 0.0],
            joint_setpoints_rad: [0.1; 6],
            joint_angles_rad: [0.1; 6],
            voltages_v: [0.0; 6],
            actuator_flags: 0,
            tracker_age_s: f64::INFINITY,
            period_error_ns: 1500,
            compute_ns: 20_000,
        };
        for (plot, name) in PLOT_NAMES.iter().enumerate() {
            let schema: Value = serde_json::from_str(&schema(plot)).unwrap();
            let message = message(plot, &record, &PlotContext::default(), 1_000_000_123);
            let properties = schema["properties"].as_object().unwrap();
            let keys = message.as_object().unwrap();
            assert_eq!(properties.len(), keys.len(), "{name}");
            assert!(keys.keys().all(|k| properties.contains_key(k)), "{name}");
        }
        let error = message(POSE_ERROR, &record, &PlotContext::default(), 0);
        assert!((error["x_mm"].as_f64().unwrap() - 1.0).abs() < 1e-12);
        assert!(message(TRACKER, &record, &PlotContext::default(), 0)["age_ms"].is_null());
    }
}
