//! The log's JSON: the Foxglove and Parapose JSON Schemas of its channels, and the writers of
//! their messages into a reused `String` (numbers with NaN and infinities as `null`, escaped
//! strings, timestamps, frame transforms with quaternions, the timing summary).

use std::fmt::Write as _;

use crate::time::timing::TimingSummary;

pub(super) const FRAME_TRANSFORM_SCHEMA: &str = r#"{"title":"foxglove.FrameTransform","description":"A transform between two reference frames in 3D space","type":"object","properties":{"timestamp":{"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","title":"foxglove.Vector3","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","title":"foxglove.Quaternion","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}"#;
pub(super) const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":{"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"level":{"title":"foxglove.LogLevel","type":"integer","oneOf":[{"title":"UNKNOWN","const":0},{"title":"DEBUG","const":1},{"title":"INFO","const":2},{"title":"WARNING","const":3},{"title":"ERROR","const":4},{"title":"FATAL","const":5}]},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#;
const TIME_PROPERTY: &str =
    r#""timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#;
pub(super) const SIX: &str =
    r#"{"type":"array","items":{"type":["number","null"]},"minItems":6,"maxItems":6}"#;
/// `parapose.TrackerSample`: no `timestamp` (the arrival is the log time and a field).
pub(super) const TRACKER_SAMPLE_SCHEMA: &str = concat!(
    r#"{"title":"parapose.TrackerSample","type":"object","properties":{"#,
    r#""tick":{"type":"integer"},"sequence":{"type":"integer"},"arrival_ns":{"type":"integer"},"#,
    r#""capture_ns":{"type":["integer","null"]},"accepted":{"type":"boolean"},"#,
    r#""pose":{"type":"array","items":{"type":["number","null"]},"minItems":6,"maxItems":6}}}"#
);

pub(super) fn object_schema(title: &str, properties: &[(&str, &str)]) -> String {
    let mut schema = format!(r#"{{"title":"{title}","type":"object","properties":{{{TIME_PROPERTY}"#);
    for (name, kind) in properties {
        let _ = write!(schema, r#","{name}":{kind}"#);
    }
    schema.push_str("}}");
    schema
}

/// `q = qz(γ) qy(β) qx(α)`, the quaternion of `R = Rz(γ) Ry(β) Rx(α)`, as `(x, y, z, w)`.
fn quaternion_xyzw(alpha_rad: f64, beta_rad: f64, gamma_rad: f64) -> [f64; 4] {
    let (sr, cr) = (alpha_rad / 2.0).sin_cos();
    let (sp, cp) = (beta_rad / 2.0).sin_cos();
    let (sy, cy) = (gamma_rad / 2.0).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// A JSON number, `null` when not finite (JSON has no NaN).
pub(super) fn number(out: &mut String, value: f64) {
    if value.is_finite() {
        let _ = write!(out, "{value}");
    } else {
        out.push_str("null");
    }
}

pub(super) fn array(out: &mut String, values: &[f64]) {
    out.push('[');
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        number(out, *v);
    }
    out.push(']');
}

pub(super) fn json_string(out: &mut String, text: &str) {
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

pub(super) fn timestamp(out: &mut String, log_time_ns: u64) {
    let _ = write!(
        out,
        r#""timestamp":{{"sec":{},"nsec":{}}}"#,
        log_time_ns / 1_000_000_000,
        log_time_ns % 1_000_000_000
    );
}

pub(super) fn frame_transform(out: &mut String, log_time_ns: u64, child: &str, pose: &[f64; 6]) {
    out.push('{');
    timestamp(out, log_time_ns);
    let _ = write!(out, r#","parent_frame_id":"base","child_frame_id":"{child}","translation":{{"x":"#);
    number(out, pose[0]);
    out.push_str(",\"y\":");
    number(out, pose[1]);
    out.push_str(",\"z\":");
    number(out, pose[2]);
    let [x, y, z, w] = quaternion_xyzw(pose[3], pose[4], pose[5]);
    out.push_str("},\"rotation\":{\"x\":");
    number(out, x);
    out.push_str(",\"y\":");
    number(out, y);
    out.push_str(",\"z\":");
    number(out, z);
    out.push_str(",\"w\":");
    number(out, w);
    out.push_str("}}");
}

pub(super) fn timing_json(out: &mut String, timing: &TimingSummary) {
    let d = |out: &mut String, name: &str, s: &crate::time::timing::DurationSummary| {
        let _ = write!(
            out,
            r#""{name}":{{"p50_ns":{},"p99_ns":{},"max_ns":{},"mean_ns":"#,
            s.p50_ns, s.p99_ns, s.max_ns
        );
        number(out, s.mean_ns);
        out.push('}');
    };
    let _ = write!(out, r#"{{"period_ns":{},"ticks":{},"#, timing.period_ns, timing.ticks);
    d(out, "period_error", &timing.period_error);
    out.push(',');
    d(out, "lateness", &timing.lateness);
    out.push(',');
    d(out, "compute", &timing.compute);
    let _ = write!(
        out,
        r#","overruns":{},"max_overrun_ns":{},"skipped_deadlines":{}}}"#,
        timing.overruns, timing.max_overrun_ns, timing.skipped_deadlines
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_matches_the_rotation_matrix() {
        let (a, b, g) = (0.3, -0.2, 1.1);
        let [x, y, z, w] = quaternion_xyzw(a, b, g);
        assert!(((x * x + y * y + z * z + w * w) - 1.0).abs() < 1e-12);
        let r = parapose_core::Pose::from_array([0.0, 0.0, 0.0, a, b, g]).rotation();
        // R from the quaternion.
        let q = [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((q[i][j] - r[(i, j)]).abs() < 1e-12, "{i}{j}");
            }
        }
    }

    #[test]
    fn json_has_no_nan_and_escapes_strings() {
        let mut out = String::new();
        array(&mut out, &[1.5, f64::NAN, f64::INFINITY]);
        assert_eq!(out, "[1.5,null,null]");
        out.clear();
        json_string(&mut out, "a\"b\\c\n");
        assert_eq!(out, r#""a\"b\\c\u000a""#);
    }
}
