//! The robot as a `foxglove.SceneUpdate` and its frames as `foxglove.FrameTransforms`
//! (docs/live-view.md): base, legs, platform, tool, the tracker's measured pose as a ghost and the
//! setpoint, all in the frame `base` (m). Built on the view's and the logger's threads, never in
//! the tick.
//!
//! What a leg draws comes from one function, [`leg_segments`] (per leg: its segments between
//! joint points); a robot kind with other legs (struts) adds its arm there.

use foxglove::messages::{
    line_primitive::Type as LineType, Color, CylinderPrimitive, FrameTransform, FrameTransforms,
    LinePrimitive, Point3, Pose as FoxPose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector3 as FoxVector3,
};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use parapose_core::{Pose, RobotModel, LEG_COUNT};

use super::records::TickRecord;

/// Topic of the scene (`foxglove.SceneUpdate`), live and in the log.
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the frames (`foxglove.FrameTransforms`), live and in the log.
pub const TRANSFORMS_TOPIC: &str = "/tf";

/// The frame every entity is drawn in.
pub const BASE_FRAME: &str = "base";
/// `base` → the pose estimate.
pub const PLATFORM_FRAME: &str = "platform";
/// `base` → the tracker's latest measured pose.
pub const TRACKER_FRAME: &str = "tracker";
/// `base` → the pose setpoint.
pub const SETPOINT_FRAME: &str = "setpoint";

/// Diameter of the drawn cranks, couplers and struts, m.
const LINK_DIAMETER_M: f64 = 0.006;
/// Diameter of the drawn joints, m.
const JOINT_DIAMETER_M: f64 = 0.012;

/// What a drawn segment of a leg is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum LegPart {
    /// From the base joint to the crank's circle centre (the crank's offset along its axis).
    Hub,
    /// The crank, from its centre to its tip (the actuated link of a 6-RSS leg).
    Crank,
    /// The coupler, from the crank's tip to the platform joint.
    Coupler,
}

/// One segment of a leg between two joint points, base frame, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegSegment {
    /// What it is.
    pub part: LegPart,
    /// Its start (towards the base), m.
    pub from_m: [f64; 3],
    /// Its end (towards the platform), m.
    pub to_m: [f64; 3],
}

/// Segments a leg draws (the longest kind: a 6-RSS leg's hub, crank and coupler).
pub const SEGMENTS_PER_LEG: usize = 3;

/// Per leg, the segments to draw at the joint angles `angles_rad` with the platform at `platform`
/// (base frame, m): a 6-RSS leg is its hub, crank and coupler. The one place that knows what a
/// leg looks like.
pub fn leg_segments(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    platform: &Pose,
) -> [[LegSegment; SEGMENTS_PER_LEG]; LEG_COUNT] {
    std::array::from_fn(|i| {
        let leg = &model.legs()[i];
        let tip = leg.crank_tip(angles_rad[i]);
        let joint = platform.transform_point(&leg.platform_joint_m);
        let segment = |part, from: Vector3<f64>, to: Vector3<f64>| LegSegment {
            part,
            from_m: from.into(),
            to_m: to.into(),
        };
        [
            segment(LegPart::Hub, leg.base_joint_m, leg.crank_centre_m),
            segment(LegPart::Crank, leg.crank_centre_m, tip),
            segment(LegPart::Coupler, tip, joint),
        ]
    })
}

/// What one scene shows, SI (pose `(x, y, z, α, β, γ)` in m and rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneState {
    /// When, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// The pose estimate (the drawn platform).
    pub pose_estimate: [f64; 6],
    /// The pose setpoint (drawn as an outline).
    pub pose_setpoint: [f64; 6],
    /// The measured joint angles, rad.
    pub joint_angles_rad: [f64; 6],
    /// The tracker's latest pose (drawn as a ghost), if a sample came.
    pub tracker_pose: Option<[f64; 6]>,
}

impl SceneState {
    /// Tick `record` drawn at `log_time_ns`, the tracker's latest pose as the ghost.
    pub fn of(record: &TickRecord, log_time_ns: u64, tracker_pose: Option<[f64; 6]>) -> Self {
        Self {
            log_time_ns,
            pose_estimate: record.pose_estimate,
            pose_setpoint: record.pose_setpoint,
            joint_angles_rad: record.joint_angles_rad,
            tracker_pose,
        }
    }
}

fn timestamp(log_time_ns: u64) -> Option<Timestamp> {
    // Seconds since the epoch fit u32 until 2106.
    let sec = u32::try_from(log_time_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Some(Timestamp::new(sec, (log_time_ns % 1_000_000_000) as u32))
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn quaternion(q: &UnitQuaternion<f64>) -> Option<Quaternion> {
    Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w })
}

fn fox_pose(position_m: Vector3<f64>, orientation: &UnitQuaternion<f64>) -> Option<FoxPose> {
    Some(FoxPose {
        position: Some(FoxVector3 { x: position_m.x, y: position_m.y, z: position_m.z }),
        orientation: quaternion(orientation),
    })
}

fn point(p: Vector3<f64>) -> Point3 {
    Point3 { x: p.x, y: p.y, z: p.z }
}

/// The orientation `R = Rz(γ) Ry(β) Rx(α)` of a pose as a unit quaternion.
fn orientation(pose: &Pose) -> UnitQuaternion<f64> {
    rotation_quaternion(&pose.rotation())
}

fn rotation_quaternion(rotation: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation))
}

/// A cylinder from `from` to `to` (its axis is the cylinder's z), diameter `diameter_m`.
fn cylinder(from: Vector3<f64>, to: Vector3<f64>, diameter_m: f64, rgba: [f64; 4]) -> CylinderPrimitive {
    let axis = to - from;
    let length_m = axis.norm();
    let turn = UnitQuaternion::rotation_between(&Vector3::z(), &axis)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    CylinderPrimitive {
        pose: fox_pose((from + to) / 2.0, &turn),
        size: Some(FoxVector3 { x: diameter_m, y: diameter_m, z: length_m }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: color(rgba[0], rgba[1], rgba[2], rgba[3]),
    }
}

fn sphere(centre: Vector3<f64>, diameter_m: f64, rgba: [f64; 4]) -> SpherePrimitive {
    SpherePrimitive {
        pose: fox_pose(centre, &UnitQuaternion::identity()),
        size: Some(FoxVector3 { x: diameter_m, y: diameter_m, z: diameter_m }),
        color: color(rgba[0], rgba[1], rgba[2], rgba[3]),
    }
}

/// A closed polygon through `points`.
fn outline(points: impl Iterator<Item = Vector3<f64>>, thickness_m: f64, rgba: [f64; 4]) -> LinePrimitive {
    LinePrimitive {
        r#type: LineType::LineLoop as i32,
        pose: fox_pose(Vector3::zeros(), &UnitQuaternion::identity()),
        thickness: thickness_m,
        scale_invariant: false,
        points: points.map(point).collect(),
        color: color(rgba[0], rgba[1], rgba[2], rgba[3]),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn entity(id: &str, log_time_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: timestamp(log_time_ns),
        frame_id: BASE_FRAME.into(),
        id: id.into(),
        ..Default::default()
    }
}

const BASE_RGBA: [f64; 4] = [0.45, 0.45, 0.5, 1.0];
const CRANK_RGBA: [f64; 4] = [0.95, 0.55, 0.1, 1.0];
const COUPLER_RGBA: [f64; 4] = [0.2, 0.5, 0.95, 1.0];
const PLATFORM_RGBA: [f64; 4] = [0.85, 0.85, 0.9, 1.0];
const TOOL_RGBA: [f64; 4] = [0.9, 0.2, 0.6, 1.0];
const GHOST_RGBA: [f64; 4] = [0.1, 0.9, 0.9, 0.35];
const SETPOINT_RGBA: [f64; 4] = [0.2, 0.9, 0.2, 0.8];

/// The platform's outline through its joints at `pose`.
fn platform_outline(model: &RobotModel, pose: &Pose, thickness_m: f64, rgba: [f64; 4]) -> LinePrimitive {
    outline(model.legs().iter().map(|leg| pose.transform_point(&leg.platform_joint_m)), thickness_m, rgba)
}

/// The scene: entities `base`, `legs`, `platform` (with the tool), `tracker_ghost` (when a
/// tracker sample came) and `setpoint`, all in `base`.
pub fn scene_update(model: &RobotModel, state: &SceneState) -> SceneUpdate {
    let t = state.log_time_ns;
    let estimate = Pose::from_array(state.pose_estimate);
    let legs = model.legs();

    let mut base = entity("base", t);
    base.lines.push(outline(legs.iter().map(|leg| leg.base_joint_m), 0.004, BASE_RGBA));
    base.spheres.extend(legs.iter().map(|leg| sphere(leg.base_joint_m, JOINT_DIAMETER_M, BASE_RGBA)));

    let mut drawn_legs = entity("legs", t);
    for segments in leg_segments(model, &state.joint_angles_rad, &estimate) {
        for segment in segments {
            let (from, to) = (Vector3::from(segment.from_m), Vector3::from(segment.to_m));
            let rgba = match segment.part {
                LegPart::Hub => BASE_RGBA,
                LegPart::Crank => CRANK_RGBA,
                LegPart::Coupler => COUPLER_RGBA,
            };
            drawn_legs.cylinders.push(cylinder(from, to, LINK_DIAMETER_M, rgba));
            if segment.part == LegPart::Coupler {
                drawn_legs.spheres.push(sphere(from, JOINT_DIAMETER_M, CRANK_RGBA));
                drawn_legs.spheres.push(sphere(to, JOINT_DIAMETER_M, PLATFORM_RGBA));
            }
        }
    }

    let mut platform = entity("platform", t);
    platform.lines.push(platform_outline(model, &estimate, 0.006, PLATFORM_RGBA));
    if let Some(tool) = model.tool() {
        let tip = estimate.transform_point(&tool.position_m);
        let tool_orientation = rotation_quaternion(&(estimate.rotation() * tool.rotation()));
        platform.cylinders.push(cylinder(estimate.position_m, tip, LINK_DIAMETER_M, TOOL_RGBA));
        platform.spheres.push(sphere(tip, JOINT_DIAMETER_M, TOOL_RGBA));
        let axis_end = tip + tool_orientation * Vector3::new(0.0, 0.0, 0.03);
        platform.cylinders.push(cylinder(tip, axis_end, LINK_DIAMETER_M / 2.0, TOOL_RGBA));
    }

    let mut entities = vec![base, drawn_legs, platform];
    if let Some(tracker_pose) = state.tracker_pose {
        let mut ghost = entity("tracker_ghost", t);
        ghost.lines.push(platform_outline(model, &Pose::from_array(tracker_pose), 0.01, GHOST_RGBA));
        entities.push(ghost);
    }
    let mut setpoint = entity("setpoint", t);
    setpoint.lines.push(platform_outline(
        model,
        &Pose::from_array(state.pose_setpoint),
        0.002,
        SETPOINT_RGBA,
    ));
    entities.push(setpoint);
    SceneUpdate { deletions: Vec::new(), entities }
}

fn transform(log_time_ns: u64, child: &str, pose: &[f64; 6]) -> FrameTransform {
    let pose = Pose::from_array(*pose);
    let p = pose.position_m;
    FrameTransform {
        timestamp: timestamp(log_time_ns),
        parent_frame_id: BASE_FRAME.into(),
        child_frame_id: child.into(),
        translation: Some(FoxVector3 { x: p.x, y: p.y, z: p.z }),
        rotation: quaternion(&orientation(&pose)),
    }
}

/// `base` → `platform` (the estimate), `base` → `tracker` (its latest pose, when one came),
/// `base` → `setpoint`.
pub fn frame_transforms(state: &SceneState) -> FrameTransforms {
    let t = state.log_time_ns;
    let mut transforms = vec![transform(t, PLATFORM_FRAME, &state.pose_estimate)];
    if let Some(tracker_pose) = &state.tracker_pose {
        transforms.push(transform(t, TRACKER_FRAME, tracker_pose));
    }
    transforms.push(transform(t, SETPOINT_FRAME, &state.pose_setpoint));
    FrameTransforms { transforms }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parapose_core::kinematics::inverse_kinematics;
    use parapose_core::presets::thesis_spec;

    fn thesis_model() -> RobotModel {
        RobotModel::new(&thesis_spec()).unwrap()
    }

    #[test]
    fn legs_meet_the_platform_at_the_ik_angles() {
        let model = thesis_model();
        let home = model.home();
        let angles = inverse_kinematics(&model, &home).angles_rad;
        for (leg, segments) in model.legs().iter().zip(leg_segments(&model, &angles, &home)) {
            let coupler = segments[2];
            let length_m = (Vector3::from(coupler.to_m) - Vector3::from(coupler.from_m)).norm();
            assert!((length_m - leg.l_at_m).abs() < 1e-9, "{length_m} vs {}", leg.l_at_m);
            assert_eq!(segments[0].from_m, <[f64; 3]>::from(leg.base_joint_m));
        }
    }

    #[test]
    fn quaternion_matches_the_rotation() {
        let pose = Pose::from_array([0.0, 0.0, 0.2, 0.1, -0.2, 0.3]);
        let q = orientation(&pose);
        let v = Vector3::new(0.3, -0.1, 0.7);
        assert!((q * v - pose.rotation() * v).norm() < 1e-12);
    }

    #[test]
    fn the_scene_has_every_part() {
        let model = thesis_model();
        let home = model.home().to_array();
        let angles = inverse_kinematics(&model, &model.home()).angles_rad;
        let state = SceneState {
            log_time_ns: 1_700_000_000_123_456_789,
            pose_estimate: home,
            pose_setpoint: home,
            joint_angles_rad: angles,
            tracker_pose: Some(home),
        };
        let scene = scene_update(&model, &state);
        let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["base", "legs", "platform", "tracker_ghost", "setpoint"]);
        assert_eq!(scene.entities[1].cylinders.len(), LEG_COUNT * SEGMENTS_PER_LEG);
        let frames = frame_transforms(&state);
        assert_eq!(frames.transforms.len(), 3);
        assert_eq!(frames.transforms[0].timestamp, Some(Timestamp::new(1_700_000_000, 123_456_789)));
    }
}
