//! The 6D pose error shared by the inverse kinematics and the post-impact contact constraint.

use super::spatial::Pose;
use crate::math::so3;
use nalgebra::Vector6;

/// 6D pose error [p* − p; log(R* Rᵀ)] (world) of `x` towards `target` (the contact Err of
/// eq 2.52; the IK residual).
pub fn pose_error(target: &Pose, x: &Pose) -> Vector6<f64> {
    let dp = target.p - x.p;
    let dr = so3::log(&(target.r * x.r.transpose()));
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
