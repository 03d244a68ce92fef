//! The box as a 6-DOF free body: the post-impact QP treats it as an unactuated robot
//! (thesis sec 2.4). Generalised velocity ν = [ᵂv_c; ᵂω] (velocity of the centre of mass and
//! angular velocity, both in world coordinates); M ν̇ + h = Σ Jᵀ f.

use super::spatial::{skew, Pose};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

#[derive(Clone, Debug)]
pub struct BoxModel {
    pub mass: f64,
    /// Full edge lengths (x, y, z) in the box frame; the contact faces are ±y.
    pub size: Vector3<f64>,
    /// Inertia about the centre in box axes (uniform density).
    pub inertia: Matrix3<f64>,
    pub gravity: Vector3<f64>,
}

impl BoxModel {
    pub fn new(mass: f64, size: Vector3<f64>, gravity: Vector3<f64>) -> BoxModel {
        let (x, y, z) = (size.x, size.y, size.z);
        let k = mass / 12.0;
        BoxModel {
            mass,
            size,
            inertia: Matrix3::from_diagonal(&Vector3::new(
                k * (y * y + z * z),
                k * (x * x + z * z),
                k * (x * x + y * y),
            )),
            gravity,
        }
    }

    /// Mass matrix diag(m I, ᵂI) for the world orientation `r` of the box.
    pub fn mass_matrix(&self, pose: &Pose) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let iw = pose.r * self.inertia * pose.r.transpose();
        for k in 0..3 {
            m[(k, k)] = self.mass;
        }
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&iw);
        m
    }

    /// Bias forces h = [−m g; ω × ᵂI ω].
    pub fn bias(&self, pose: &Pose, omega: &Vector3<f64>) -> Vector6<f64> {
        let iw = pose.r * self.inertia * pose.r.transpose();
        let lin = -self.gravity * self.mass;
        let ang = omega.cross(&(iw * omega));
        Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
    }

    /// World-aligned Jacobian of the frame at world point `p` fixed to the box:
    /// [ṗ; ω] = J ν with J = [I, −(p − c)^; 0, I].
    pub fn point_jacobian(&self, pose: &Pose, p: &Vector3<f64>) -> Matrix6<f64> {
        let mut j = Matrix6::identity();
        let r = p - pose.p;
        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&r)));
        j
    }

    /// J̇ν of the point `p`: [ω × (ω × (p − c)); 0].
    pub fn point_jdot_nu(
        &self,
        pose: &Pose,
        omega: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> Vector6<f64> {
        let r = p - pose.p;
        let a = omega.cross(&omega.cross(&r));
        Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0)
    }
}
