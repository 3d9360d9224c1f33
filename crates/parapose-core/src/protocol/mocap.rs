//! Motion-capture frames as the tracker protocols deliver them (NatNet, VRPN, QTM RT): rigid
//! bodies with an id, a position and a unit quaternion, converted by each decoder to SI and to a
//! z-up right-handed frame ([`UpAxis::to_z_up`]), held in a fixed-capacity [`MocapFrame`] so that
//! decoding never allocates; and the pose the runtime uses, the platform body's own
//! ([`MocapBody::pose`]) or relative to a reference body ([`MocapBody::pose_relative_to`]),
//! as `(x, y, z, α, β, γ)` with `R = Rz(γ)·Ry(β)·Rx(α)` (`crate::pose`).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// At most this many rigid bodies in one frame (a body past it is counted in
/// [`MocapFrame::overflowed`], not stored).
pub const MOCAP_MAX_BODIES: usize = 64;

/// How far `|q|` may be from 1 before a quaternion is refused rather than normalised (wire
/// formats carry 32-bit floats: their rounding is ~1e-7).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// One rigid body of a frame, in the tracker's frame converted to z-up and metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapBody {
    /// The protocol's id of the body (NatNet streaming id, VRPN sensor, QTM 6DOF index).
    pub id: i32,
    /// Position of the body's frame in the tracker's frame, m.
    pub position_m: [f64; 3],
    /// Orientation of the body's frame, unit quaternion `(w, x, y, z)`.
    pub quaternion_wxyz: [f64; 4],
    /// Whether the tracker saw the body in this frame (an untracked body is not a sample).
    pub tracked: bool,
}

/// Why a body's pose could not be used.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum MocapError {
    /// The tracker reports the body as not tracked in this frame.
    #[error("rigid body {id} is not tracked in this frame")]
    Untracked {
        /// The body's id.
        id: i32,
    },
    /// A position or quaternion component is NaN or infinite.
    #[error("rigid body {id}: a position or orientation component is not finite")]
    NonFinite {
        /// The body's id.
        id: i32,
    },
    /// The quaternion's norm is not 1 within [`QUATERNION_NORM_TOLERANCE`].
    #[error("rigid body {id}: the orientation quaternion has norm {norm}, not 1")]
    NotUnitQuaternion {
        /// The body's id.
        id: i32,
        /// Its norm.
        norm: f64,
    },
}

impl MocapError {
    /// The stable code (`untracked`, `non_finite`, `not_unit_quaternion`).
    pub fn code(&self) -> &'static str {
        self.into()
    }
}

impl MocapBody {
    /// An untracked body at the origin (a placeholder value; never a sample).
    pub const UNTRACKED: MocapBody =
        MocapBody { id: 0, position_m: [0.0; 3], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0], tracked: false };

    /// Its rotation and position, after the checks (tracked, finite, unit quaternion).
    fn frame(&self) -> Result<(UnitQuaternion<f64>, Vector3<f64>), MocapError> {
        let id = self.id;
        if !self.tracked {
            return Err(MocapError::Untracked { id });
        }
        let finite = self.position_m.iter().chain(&self.quaternion_wxyz).all(|v| v.is_finite());
        if !finite {
            return Err(MocapError::NonFinite { id });
        }
        let [w, x, y, z] = self.quaternion_wxyz;
        let quaternion = Quaternion::new(w, x, y, z);
        let norm = quaternion.norm();
        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(MocapError::NotUnitQuaternion { id, norm });
        }
        Ok((UnitQuaternion::from_quaternion(quaternion), Vector3::from(self.position_m)))
    }

    /// The body's pose in the tracker's frame, `(x, y, z, α, β, γ)`, m and rad.
    pub fn pose(&self) -> Result<[f64; 6], MocapError> {
        let (rotation, position) = self.frame()?;
        Ok(pose_array(&position, &rotation.to_rotation_matrix().into_inner()))
    }

    /// The body's pose in `reference`'s frame (`T_ref⁻¹ · T_body`), `(x, y, z, α, β, γ)`, m and
    /// rad: the platform relative to a body fixed to the robot's base removes the motion of the
    /// tracker's stand.
    pub fn pose_relative_to(&self, reference: &MocapBody) -> Result<[f64; 6], MocapError> {
        let (rotation, position) = self.frame()?;
        let (reference_rotation, reference_position) = reference.frame()?;
        let inverse = reference_rotation.inverse();
        let relative_position = inverse * (position - reference_position);
        let relative_rotation = inverse * rotation;
        Ok(pose_array(&relative_position, &relative_rotation.to_rotation_matrix().into_inner()))
    }
}

/// `(x, y, z, α, β, γ)` of a position and a rotation `R = Rz(γ)·Ry(β)·Rx(α)`; at `β = ±π/2`
/// (gimbal lock) `α = 0` and `γ` carries the rotation about z.
fn pose_array(position: &Vector3<f64>, rotation: &Matrix3<f64>) -> [f64; 6] {
    let beta = (-rotation[(2, 0)]).clamp(-1.0, 1.0).asin();
    let cos_beta = (rotation[(0, 0)].powi(2) + rotation[(1, 0)].powi(2)).sqrt();
    let (alpha, gamma) = if cos_beta > 1e-12 {
        (rotation[(2, 1)].atan2(rotation[(2, 2)]), rotation[(1, 0)].atan2(rotation[(0, 0)]))
    } else {
        (0.0, (-rotation[(0, 1)]).atan2(rotation[(1, 1)]))
    };
    [position.x, position.y, position.z, alpha, beta, gamma]
}

/// Which axis points up in the tracker's own frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::IntoStaticStr, strum::EnumString)]
#[strum(serialize_all = "snake_case")]
pub enum UpAxis {
    /// z up (Vicon, Qualisys, VRPN servers by default).
    #[default]
    Z,
    /// y up (OptiTrack Motive's default).
    Y,
}

impl UpAxis {
    /// A position (m) and quaternion `(w, x, y, z)` of this frame expressed in the z-up frame
    /// that shares its x axis: for y-up, a rotation of +90° about x, `(x, y, z) → (x, −z, y)`.
    pub fn to_z_up(self, position_m: [f64; 3], quaternion_wxyz: [f64; 4]) -> ([f64; 3], [f64; 4]) {
        match self {
            UpAxis::Z => (position_m, quaternion_wxyz),
            UpAxis::Y => {
                let [x, y, z] = position_m;
                // q' = c ⊗ q ⊗ c*, c = (cos 45°, sin 45°, 0, 0).
                let c = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
                let [w, qx, qy, qz] = quaternion_wxyz;
                let q = c.into_inner() * Quaternion::new(w, qx, qy, qz) * c.conjugate().into_inner();
                ([x, -z, y], [q.w, q.i, q.j, q.k])
            }
        }
    }
}

/// One frame of a motion-capture stream: its bodies (at most [`MOCAP_MAX_BODIES`]) and the
/// protocol's timing, when it has them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapFrame {
    /// The tracker's frame counter.
    pub frame_number: u64,
    /// When the tracker captured the frame, ns on the tracker's own clock (NatNet's camera
    /// mid-exposure timestamp, QTM's timestamp, VRPN's `msg_time`), if the protocol gives one.
    pub capture_ns: Option<u64>,
    /// From capture to the frame leaving the tracker, ns, if the protocol gives it (NatNet's
    /// transmit − mid-exposure timestamps).
    pub latency_ns: Option<u64>,
    /// Bodies past [`MOCAP_MAX_BODIES`] that were not stored.
    pub overflowed: u32,
    bodies: [MocapBody; MOCAP_MAX_BODIES],
    body_count: usize,
}

impl Default for MocapFrame {
    fn default() -> Self {
        MocapFrame {
            frame_number: 0,
            capture_ns: None,
            latency_ns: None,
            overflowed: 0,
            bodies: [MocapBody::UNTRACKED; MOCAP_MAX_BODIES],
            body_count: 0,
        }
    }
}

impl MocapFrame {
    /// Empty it for the next decode (keeps the storage).
    pub fn clear(&mut self) {
        self.frame_number = 0;
        self.capture_ns = None;
        self.latency_ns = None;
        self.overflowed = 0;
        self.body_count = 0;
    }

    /// Add a body; past [`MOCAP_MAX_BODIES`] it is counted in `overflowed` and `false` returned.
    pub fn push(&mut self, body: MocapBody) -> bool {
        match self.bodies.get_mut(self.body_count) {
            Some(slot) => {
                *slot = body;
                self.body_count += 1;
                true
            }
            None => {
                self.overflowed = self.overflowed.saturating_add(1);
                false
            }
        }
    }

    /// The bodies stored, in the order decoded.
    pub fn bodies(&self) -> &[MocapBody] {
        &self.bodies[..self.body_count]
    }

    /// The body with `id`, if the frame has it.
    pub fn body(&self, id: i32) -> Option<&MocapBody> {
        self.bodies().iter().find(|b| b.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::Pose;

    fn body(id: i32, pose: [f64; 6]) -> MocapBody {
        let p = Pose::from_array(pose);
        let q =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(p.rotation()));
        MocapBody {
            id,
            position_m: [pose[0], pose[1], pose[2]],
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
            tracked: true,
        }
    }

    fn assert_close(a: [f64; 6], b: [f64; 6]) {
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn a_body_gives_back_the_pose_its_quaternion_was_made_from() {
        for pose in [
            [0.1, -0.2, 0.3, 0.2, -0.4, 1.1],
            [0.0, 0.0, 0.0, -3.0, 1.2, 3.1],
            [1.0, 2.0, 3.0, 0.0, 0.0, 0.0],
        ] {
            assert_close(body(1, pose).pose().unwrap(), pose);
        }
    }

    #[test]
    fn gimbal_lock_keeps_the_rotation() {
        let b = body(1, [0.0, 0.0, 0.0, 0.3, std::f64::consts::FRAC_PI_2, 0.5]);
        let back = Pose::from_array(b.pose().unwrap()).rotation();
        let expected = Pose::from_array([0.0, 0.0, 0.0, 0.3, std::f64::consts::FRAC_PI_2, 0.5]).rotation();
        assert!((back - expected).norm() < 1e-9);
    }

    #[test]
    fn relative_pose_composes_back_to_the_absolute_one() {
        let reference = body(2, [0.5, -0.1, 0.2, 0.1, 0.2, -0.7]);
        let platform = body(1, [0.4, 0.3, 0.9, -0.2, 0.1, 0.4]);
        let relative = Pose::from_array(platform.pose_relative_to(&reference).unwrap());
        let r = Pose::from_array(reference.pose().unwrap());
        let position = r.rotation() * relative.position_m + r.position_m;
        let rotation = r.rotation() * relative.rotation();
        let absolute = Pose::from_array(platform.pose().unwrap());
        assert!((position - absolute.position_m).norm() < 1e-12);
        assert!((rotation - absolute.rotation()).norm() < 1e-12);
        assert_close(platform.pose_relative_to(&platform).unwrap(), [0.0; 6]);
    }

    #[test]
    fn untracked_non_finite_and_non_unit_bodies_are_refused_with_their_codes() {
        let good = body(3, [0.0; 6]);
        let codes = [
            MocapBody { tracked: false, ..good },
            MocapBody { position_m: [f64::NAN, 0.0, 0.0], ..good },
            MocapBody { quaternion_wxyz: [0.9, 0.0, 0.0, 0.0], ..good },
        ]
        .map(|b| b.pose().unwrap_err().code());
        assert_eq!(codes, ["untracked", "non_finite", "not_unit_quaternion"]);
        assert_eq!(
            good.pose_relative_to(&MocapBody { tracked: false, ..good }).unwrap_err().code(),
            "untracked"
        );
    }

    #[test]
    fn y_up_is_rotated_to_z_up() {
        // Motive: y up. A point 1 m up is (0, 1, 0) there and (0, 0, 1) z-up.
        let (p, q) = UpAxis::Y.to_z_up([0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]);
        assert!((p[2] - 1.0).abs() < 1e-15 && p[1].abs() < 1e-15);
        assert!((q[0] - 1.0).abs() < 1e-15, "identity stays identity: {q:?}");
        // A yaw about Motive's up axis (y) is a yaw about z.
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3);
        let (_, q) = UpAxis::Y.to_z_up([0.0; 3], [yaw.w, yaw.i, yaw.j, yaw.k]);
        let b = MocapBody { id: 0, position_m: [0.0; 3], quaternion_wxyz: q, tracked: true };
        assert_close(b.pose().unwrap(), [0.0, 0.0, 0.0, 0.0, 0.0, 0.3]);
        assert_eq!(UpAxis::Z.to_z_up([1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0]).0, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn a_frame_holds_its_capacity_and_counts_the_rest() {
        let mut frame = MocapFrame::default();
        for id in 0..(MOCAP_MAX_BODIES as i32 + 3) {
            frame.push(MocapBody { id, ..MocapBody::UNTRACKED });
        }
        assert_eq!(frame.bodies().len(), MOCAP_MAX_BODIES);
        assert_eq!(frame.overflowed, 3);
        assert_eq!(frame.body(5).map(|b| b.id), Some(5));
        assert!(frame.body(MOCAP_MAX_BODIES as i32).is_none());
        frame.clear();
        assert!(frame.bodies().is_empty() && frame.overflowed == 0);
    }
}
