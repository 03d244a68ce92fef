//! Rigid transforms and small spatial helpers (no physics).

use nalgebra::{Matrix3, Vector3};

/// A rigid transform `a_from_b`: maps coordinates in frame b to frame a,
/// `x_a = r * x_b + p` (rotation `r` = ᵃR_b, translation `p` = ᵃo_b).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(r: Matrix3<f64>, p: Vector3<f64>) -> Self {
        Self { r, p }
    }

    pub fn from_translation(p: Vector3<f64>) -> Self {
        Self {
            r: Matrix3::identity(),
            p,
        }
    }

    /// URDF convention: fixed-axis roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self {
            r: rpy_to_matrix(rpy),
            p: Vector3::from(xyz),
        }
    }

    /// `self * other` (a_from_b * b_from_c = a_from_c).
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }

    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose {
            r: rt,
            p: -(rt * self.p),
        }
    }

    #[inline]
    pub fn transform_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }
}

/// Rotation about a unit axis by `angle` (Rodrigues).
#[inline]
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// `w^`: the skew-symmetric matrix with `w^ x = w × x` (eq 2.5).
#[inline]
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

pub fn rpy_to_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    let rx = axis_angle(&Vector3::x(), rpy[0]);
    let ry = axis_angle(&Vector3::y(), rpy[1]);
    let rz = axis_angle(&Vector3::z(), rpy[2]);
    rz * ry * rx
}

/// Rotation angle ‖log R‖ of a rotation matrix, robust over [0, π].
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let s = 0.5
        * Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        )
        .norm();
    let c = 0.5 * (r.trace() - 1.0);
    s.atan2(c)
}
