//! The contact-force read-out shared by the pad reports and the platform support force.

use rapier3d_f64::math::Vector as RVec;
use rapier3d_f64::prelude::{ColliderHandle, ContactPair};
use rapier3d_f64::utils::OrthonormalBasis;

/// The force read-out of one solver contact of a pair (see "Sensing" in the module doc), as
/// acting on the body of one collider of the pair (`me`).
pub(super) struct ContactForce {
    /// Normal impulse over the step (N s; > 0: the contact pushes).
    pub(super) impulse: f64,
    /// Normal force magnitude (N).
    pub(super) normal: f64,
    /// Tangential force on `me` (world, N).
    pub(super) tangential: RVec,
    /// Total force on `me` (world, N).
    pub(super) total: RVec,
    /// The manifold point on `me`, in `me`'s collider frame.
    pub(super) local: RVec,
}

/// Visits the solver contacts of `pair` (totals of the step's substeps divided by `dt`): the
/// impulse on collider 1's body is `λₙ d + λ₁ t₁ + λ₂ t₂` with `d = −normal`,
/// `t₁ = d.orthonormal_vector()`, `t₂ = d × t₁`, sign-flipped when `me` is collider 2.
pub(super) fn for_each_contact_force(
    pair: &ContactPair,
    me: ColliderHandle,
    inv_dt: f64,
    mut f: impl FnMut(ContactForce),
) {
    let me_is_1 = pair.collider1 == me;
    let sign = if me_is_1 { 1.0 } else { -1.0 };
    for m in pair.solver_manifolds() {
        let dir1 = -m.data.normal;
        let t1 = dir1.orthonormal_vector();
        let t2 = dir1.cross(t1);
        for sc in &m.data.solver_contacts {
            let id = sc.contact_indices()[0] as usize;
            let Some(pt) = m.points.get(id) else { continue };
            let d = &pt.data;
            let tangential =
                (t1 * d.tangent_impulse[0] + t2 * d.tangent_impulse[1]) * (sign * inv_dt);
            let normal = d.impulse * inv_dt;
            f(ContactForce {
                impulse: d.impulse,
                normal,
                tangential,
                total: dir1 * (sign * normal) + tangential,
                local: if me_is_1 { pt.local_p1 } else { pt.local_p2 },
            });
        }
    }
}
