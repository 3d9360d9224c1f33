//! Platform pose: position and fixed-axis roll/pitch/yaw.
//!
//! A pose is `(x, y, z, alpha, beta, gamma)`: the position of the platform frame origin `O'` in the
//! base frame `O` (m) and the rotation `R = Rz(gamma) · Ry(beta) · Rx(alpha)` (rad), thesis eq. 2.2.

use nalgebra::{Matrix3, Vector3, Vector6};

/// Platform pose in SI units: `position_m` (m) and `rpy_rad = (alpha, beta, gamma)` (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position of the platform frame origin in the base frame, m.
    pub position_m: Vector3<f64>,
    /// Roll `alpha` about x, pitch `beta` about y, yaw `gamma` about z, rad; `R = Rz·Ry·Rx`.
    pub rpy_rad: Vector3<f64>,
}

/// The rotation of a pose and its partial derivatives with respect to `alpha`, `beta`, `gamma`.
#[derive(Clone, Copy, Debug)]
pub struct RotationWithDerivatives {
    /// `R = Rz(gamma) Ry(beta) Rx(alpha)`.
    pub rotation: Matrix3<f64>,
    /// `[dR/dalpha, dR/dbeta, dR/dgamma]`, per rad.
    pub derivatives: [Matrix3<f64>; 3],
}

impl Pose {
    /// The pose `(x, y, z, alpha, beta, gamma)` in m and rad.
    pub fn from_array(values: [f64; 6]) -> Self {
        Self {
            position_m: Vector3::new(values[0], values[1], values[2]),
            rpy_rad: Vector3::new(values[3], values[4], values[5]),
        }
    }

    /// The pose as `(x, y, z, alpha, beta, gamma)` in m and rad.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.position_m.x,
            self.position_m.y,
            self.position_m.z,
            self.rpy_rad.x,
            self.rpy_rad.y,
            self.rpy_rad.z,
        ]
    }

    /// The pose as a 6-vector `(x, y, z, alpha, beta, gamma)`, m and rad.
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::from(self.to_array())
    }

    /// The pose of a 6-vector `(x, y, z, alpha, beta, gamma)`, m and rad.
    pub fn from_vector(values: &Vector6<f64>) -> Self {
        Self::from_array([values[0], values[1], values[2], values[3], values[4], values[5]])
    }

    /// True when all six components are finite.
    pub fn is_finite(&self) -> bool {
        self.position_m.iter().chain(self.rpy_rad.iter()).all(|v| v.is_finite())
    }

    /// The sines and cosines of `alpha`, `beta`, `gamma` (one `sin_cos` each), from which
    /// [`AngleTrig::rotation`] and [`AngleTrig::derivatives`] are built without further
    /// trigonometry.
    #[inline]
    pub fn angle_trig(&self) -> AngleTrig {
        let (sa, ca) = self.rpy_rad.x.sin_cos();
        let (sb, cb) = self.rpy_rad.y.sin_cos();
        let (sg, cg) = self.rpy_rad.z.sin_cos();
        AngleTrig { sa, ca, sb, cb, sg, cg }
    }

    /// The rotation matrix `R = Rz(gamma) Ry(beta) Rx(alpha)`.
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        self.angle_trig().rotation()
    }

    /// The rotation matrix and its three partial derivatives (for Jacobians), from one set of
    /// sines and cosines, in closed form.
    pub fn rotation_with_derivatives(&self) -> RotationWithDerivatives {
        let trig = self.angle_trig();
        let rotation = trig.rotation();
        RotationWithDerivatives { rotation, derivatives: trig.derivatives(&rotation) }
    }

    /// The point `p + R · local_m` of the platform (base frame, m) for a point given in the
    /// platform frame (m).
    pub fn transform_point(&self, local_m: &Vector3<f64>) -> Vector3<f64> {
        self.position_m + self.rotation() * local_m
    }
}

/// The sines and cosines of a pose's angles `alpha`, `beta`, `gamma` (dimensionless): one
/// evaluation of the trigonometry that the rotation and its derivatives share (the FK's Newton
/// iteration builds its residual, Jacobian and verification from one set per iterate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AngleTrig {
    /// `sin alpha`.
    pub sa: f64,
    /// `cos alpha`.
    pub ca: f64,
    /// `sin beta`.
    pub sb: f64,
    /// `cos beta`.
    pub cb: f64,
    /// `sin gamma`.
    pub sg: f64,
    /// `cos gamma`.
    pub cg: f64,
}

impl AngleTrig {
    /// `R = Rz(gamma) Ry(beta) Rx(alpha)` in closed form.
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let AngleTrig { sa, ca, sb, cb, sg, cg } = *self;
        #[rustfmt::skip]
        let rotation = Matrix3::new(
            cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
            sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
            -sb, cb * sa, cb * ca,
        );
        rotation
    }

    /// `[dR/dalpha, dR/dbeta, dR/dgamma]` (per rad) in closed form, given `rotation`, the
    /// [`AngleTrig::rotation`] of the same angles.
    #[inline]
    pub fn derivatives(&self, rotation: &Matrix3<f64>) -> [Matrix3<f64>; 3] {
        let AngleTrig { sa, ca, sb, cb, sg, cg } = *self;
        let zero = Vector3::zeros();
        // dR/dalpha = R · [x]× acting on columns: (0, R e3, −R e2).
        let d_alpha = Matrix3::from_columns(&[zero, rotation.column(2).into(), -rotation.column(1)]);
        #[rustfmt::skip]
        let d_beta = Matrix3::new(
            -cg * sb, cg * cb * sa, cg * cb * ca,
            -sg * sb, sg * cb * sa, sg * cb * ca,
            -cb, -sb * sa, -sb * ca,
        );
        // dR/dgamma = [z]× · R: rows (−R row 2, R row 1, 0).
        let d_gamma = Matrix3::from_rows(&[-rotation.row(1), rotation.row(0).into(), zero.transpose()]);
        [d_alpha, d_beta, d_gamma]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_derivatives_match_finite_differences() {
        let pose = Pose::from_array([0.01, -0.02, 0.12, 0.3, -0.2, 0.7]);
        let rd = pose.rotation_with_derivatives();
        let should_be_identity = rd.rotation.transpose() * rd.rotation;
        assert!((should_be_identity - Matrix3::identity()).abs().max() < 1e-15);
        assert!((rd.rotation.determinant() - 1.0).abs() < 1e-15);
        let h = 1e-7;
        for (k, derivative) in rd.derivatives.iter().enumerate() {
            let mut plus = pose;
            let mut minus = pose;
            plus.rpy_rad[k] += h;
            minus.rpy_rad[k] -= h;
            let fd = (plus.rotation() - minus.rotation()) / (2.0 * h);
            assert!((fd - derivative).abs().max() < 1e-8, "axis {k}");
        }
    }

    #[test]
    fn closed_form_rotation_equals_the_product_of_elementary_rotations() {
        let pose = Pose::from_array([0.0, 0.0, 0.0, 0.4, -1.1, 2.5]);
        let (a, b, g) = (pose.rpy_rad.x, pose.rpy_rad.y, pose.rpy_rad.z);
        let product = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), g)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), b)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), a);
        assert!((product.matrix() - pose.rotation()).abs().max() < 1e-15);
    }

    #[test]
    fn rotation_order_is_z_y_x() {
        // A pure yaw of 90 degrees maps x onto y.
        let yaw = Pose::from_array([0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let mapped = yaw.rotation() * Vector3::x();
        assert!((mapped - Vector3::y()).norm() < 1e-15);
        // Roll then yaw: Rz(90) Rx(90) maps y onto z, then z stays z.
        let roll_yaw =
            Pose::from_array([0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, std::f64::consts::FRAC_PI_2]);
        let mapped = roll_yaw.rotation() * Vector3::y();
        assert!((mapped - Vector3::z()).norm() < 1e-15);
    }
}
