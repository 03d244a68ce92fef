//! The rigid inelastic impact map of the combined arms + box system (controller model):
//! all pad–box contacts sticking after the impact,
//! ν⁺ = (I − M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹ J) ν⁻, with ν = [q̇₁; q̇₂; ν_box] and J the relative
//! 6D twist of each pad frame with respect to the box-fixed frame at the same place.

use super::arm::{ArmData, Jac, VecJ, PAD_LINK};
use super::spatial::Pose;
use super::Model;
use nalgebra::{SMatrix, SVector, Vector3};

/// Generalised velocity dimension: 7 + 7 + 6.
pub const NV: usize = 20;
pub type VecV = SVector<f64, NV>;

/// Post-impact generalised velocity predicted by the rigid impact map.
pub fn impact_map(
    model: &Model,
    q: &[VecJ; 2],
    dq: &[VecJ; 2],
    box_pose: &Pose,
    box_linvel: &Vector3<f64>,
    box_angvel: &Vector3<f64>,
) -> Option<VecV> {
    let mut mm = SMatrix::<f64, NV, NV>::zeros();
    let mut j = SMatrix::<f64, 12, NV>::zeros();
    let mut nu = VecV::zeros();
    let mut d = ArmData::default();
    let mut jp = Jac::zeros();
    for a in 0..2 {
        let arm = &model.arms[a];
        arm.forward_kinematics(&mut d, &q[a]);
        let mut m = super::MatJ::zeros();
        arm.crba(&d, &mut m);
        mm.fixed_view_mut::<7, 7>(7 * a, 7 * a).copy_from(&m);
        let pad = arm.pad_pose(&d);
        arm.point_jacobian(&d, PAD_LINK, &pad.p, &mut jp);
        j.fixed_view_mut::<6, 7>(6 * a, 7 * a).copy_from(&jp);
        let jb = model.box_body.point_jacobian(box_pose, &pad.p);
        j.fixed_view_mut::<6, 6>(6 * a, 14).copy_from(&(-jb));
        nu.fixed_rows_mut::<7>(7 * a).copy_from(&dq[a]);
    }
    mm.fixed_view_mut::<6, 6>(14, 14)
        .copy_from(&model.box_body.mass_matrix(box_pose));
    nu.fixed_rows_mut::<3>(14).copy_from(box_linvel);
    nu.fixed_rows_mut::<3>(17).copy_from(box_angvel);
    let minv = mm.cholesky()?.inverse();
    let jmj = j * minv * j.transpose();
    let lam = jmj.cholesky()?.solve(&(j * nu));
    Some(nu - minv * j.transpose() * lam)
}
