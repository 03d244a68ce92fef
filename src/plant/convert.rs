//! Conversions at the rapier boundary (glam-based math types) and mass properties.

use crate::model::description::Inertia;
use crate::model::Pose;
use nalgebra::{Matrix3, Vector3};
use rapier3d_f64::math::{Pose as RPose, Rotation, Vector as RVec};
use rapier3d_f64::prelude::MassProperties;

#[inline]
pub(super) fn to_rvec(v: &Vector3<f64>) -> RVec {
    RVec::new(v.x, v.y, v.z)
}

#[inline]
pub(super) fn from_rvec(v: RVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

pub(super) fn to_rmat(m: &Matrix3<f64>) -> rapier3d_f64::math::Matrix {
    let s = m.as_slice(); // column-major, as glam
    rapier3d_f64::math::Matrix::from_cols_array(&[
        s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8],
    ])
}

pub(super) fn to_rrot(m: &Matrix3<f64>) -> Rotation {
    Rotation::from_mat3(&to_rmat(m)).normalize()
}

pub(super) fn to_rpose(p: &Pose) -> RPose {
    RPose::from_parts(to_rvec(&p.p), to_rrot(&p.r))
}

pub(super) fn from_rpose(p: &RPose) -> Pose {
    let m = rapier3d_f64::math::Matrix::from_quat(p.rotation);
    Pose::new(
        Matrix3::from_column_slice(&m.to_cols_array()),
        from_rvec(p.translation),
    )
}

pub(super) fn mass_props(i: &Inertia) -> MassProperties {
    MassProperties::with_inertia_matrix(to_rvec(&i.com), i.mass, to_rmat(&i.inertia))
}
