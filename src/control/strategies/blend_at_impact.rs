//! `blend-at-impact`: the reference spreading of IHMC's open-source stack
//! (`ihmc-open-robotics-software`, package `referenceSpreading`, `ReferenceSpreader.
//! blendImpactTrajectory`; docs/controllers/blend-at-impact.md). No interim mode: the
//! post-impact QP from the first detected impact t₁, its references blended over
//! T_b = 0.1 s (`BLEND_INTERVAL`) from the ones the ante-impact reference implies to the
//! post-impact ones. Positions and directions are blended, velocities and accelerations are the
//! post-impact reference's, as in the source.

use super::ControllerStrategy;
use crate::control::Controller;
use crate::math::s2;
use crate::trajectory::reference::{PostSample, References};

/// The source's blend interval T_b (s): `ReferenceSpreadingStateHelper.BLEND_INTERVAL`.
pub const BLEND_INTERVAL: f64 = 0.1;

/// The blend of the post-impact references over `interval` from the first impact.
#[derive(Clone, Copy, Debug)]
pub struct BlendAtImpact {
    /// T_b (s); 0: no blend (the post-impact reference from t₁, as `rs-no-intermediate`).
    pub interval: f64,
}

/// The registry row's constructor (T_b = 0.1 s, the source's).
pub fn build() -> Box<dyn ControllerStrategy> {
    Box::new(BlendAtImpact {
        interval: BLEND_INTERVAL,
    })
}

impl ControllerStrategy for BlendAtImpact {
    /// The default `ante_step`: no state before the switch.
    fn ante_stateless(&self) -> bool {
        true
    }

    fn post_references(&mut self, ctl: &Controller, t: f64) -> (PostSample, f64) {
        let refs = ctl.references();
        let squeeze = ctl.settings().post.squeeze;
        match ctl.events().t_leave_ante {
            Some(t1) => {
                let (r, alpha) = blended_post(refs, t, t1, self.interval);
                (r, alpha * squeeze)
            }
            None => (refs.post_at(t), squeeze),
        }
    }
}

/// The blend weight α = (t − t₁)/T_b, clamped to [0, 1] (1 for T_b = 0).
pub fn blend_alpha(t: f64, t1: f64, interval: f64) -> f64 {
    if interval > 0.0 {
        ((t - t1) / interval).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The post-impact sample at `t` blended from the first impact `t1` over `interval`, and α:
/// - box position p = p̂ + α (p_post − p̂), p̂(t) = ½ (p₁,ante(t) + p₂,ante(t)) the box centre
///   the two pads' ante-impact references imply (the pad offsets in box axes are ±o, so the
///   centre is the pads' midpoint); ṗ, p̈ the post reference's;
/// - link-4 directions u = slerp(u_ante(t), u_post(t); α) (eq 3.78), u̇ the post reference's
///   projected on the tangent plane at u, ü the post reference's;
/// - box orientation: the post reference's (the pads' ante orientations are constant, eqs
///   4.1/4.2, and imply the nominal box orientation, which the post reference starts from).
///
/// From α = 1 on the sample is `refs.post_at(t)` bit for bit.
pub fn blended_post(refs: &References, t: f64, t1: f64, interval: f64) -> (PostSample, f64) {
    let post = refs.post_at(t);
    let alpha = blend_alpha(t, t1, interval);
    if alpha >= 1.0 {
        return (post, 1.0);
    }
    let ante = [refs.ante_at(0, t), refs.ante_at(1, t)];
    let p_hat = 0.5 * (ante[0].pos.pos + ante[1].pos.pos);
    let mut r = post;
    r.box_pos.pos = p_hat + (post.box_pos.pos - p_hat) * alpha;
    for (rd, (an, pd)) in r.dir.iter_mut().zip(ante.iter().zip(&post.dir)) {
        let u = s2::slerp(&an.dir.dir, &pd.dir, alpha);
        rd.dir = u;
        rd.dirvel = s2::project_tangent(&u, &pd.dirvel);
    }
    (r, alpha)
}
