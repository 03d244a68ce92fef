//! Inverse kinematics of the pad pose and a search along the arm's self-motion (elbow swivel),
//! used to derive direction-task conditions that the arm can actually follow (thesis sec 3.3,
//! made consistent with this project's arm model).

use super::arm::{ArmData, ArmModel, Jac, VecJ, LINK4, PAD_LINK};
use super::pose_error::pose_error;
use super::spatial::Pose;
use nalgebra::{SMatrix, SVector, Vector3, Vector6};

/// Newton/damped-least-squares IK for the pad pose. If `fixed` is `Some(j)`, joint j is held
/// at its seed value (the remaining six joints solve the 6D pose). Returns the joint angles
/// when the pose error falls below 1e-12.
pub fn solve_pad_pose(
    arm: &ArmModel,
    target: &Pose,
    seed: &VecJ,
    fixed: Option<usize>,
) -> Option<VecJ> {
    let mut q = *seed;
    let mut d = ArmData::default();
    let mut j = Jac::zeros();
    for _ in 0..200 {
        arm.forward_kinematics(&mut d, &q);
        let x = arm.pad_pose(&d);
        let e = pose_error(target, &x);
        if e.norm() < 1e-12 {
            return Some(q);
        }
        arm.point_jacobian(&d, PAD_LINK, &x.p, &mut j);
        if let Some(fj) = fixed {
            j.column_mut(fj).fill(0.0);
        }
        let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * 1e-10;
        let y = jjt.cholesky()?.solve(&e);
        let mut dq = j.transpose() * y;
        let n = dq.norm();
        if n > 0.3 {
            dq *= 0.3 / n;
        }
        q += dq;
    }
    None
}

/// Minimum-norm joint velocity producing the pad twist [ṗ; ω]: q̇ = Jᵀ (J Jᵀ)⁻¹ v.
pub fn min_norm_velocity(arm: &ArmModel, q: &VecJ, twist: &Vector6<f64>) -> VecJ {
    let mut d = ArmData::default();
    arm.forward_kinematics(&mut d, q);
    let x = arm.pad_pose(&d);
    let mut j = Jac::zeros();
    arm.point_jacobian(&d, PAD_LINK, &x.p, &mut j);
    let jjt = j * j.transpose();
    let y = jjt
        .cholesky()
        .expect("pad Jacobian has full row rank")
        .solve(twist);
    j.transpose() * y
}

/// World direction of the link-4 body vector `u_body` at q, and its velocity for q̇.
pub fn link4_direction(
    arm: &ArmModel,
    q: &VecJ,
    dq: &VecJ,
    u_body: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut d = ArmData::default();
    arm.forward_kinematics(&mut d, q);
    arm.forward_velocity(&mut d, dq);
    let u = d.o_m[LINK4].r * u_body;
    (u, d.omega[LINK4].cross(&u))
}

/// Whether every joint is inside its limits shrunk by `margin` (rad).
pub fn within_limits(arm: &ArmModel, q: &VecJ, margin: f64) -> bool {
    (0..q.len()).all(|i| q[i] >= arm.lower[i] + margin && q[i] <= arm.upper[i] - margin)
}

/// One point of the self-motion at a pad pose.
#[derive(Clone, Copy, Debug)]
pub struct SelfMotionPoint {
    pub q: VecJ,
    /// ‖u(q) − u_want‖.
    pub distance: f64,
}

/// Joint A3 (the elbow joint that parametrises the self-motion).
const A3: usize = 2;

/// Walk the self-motion at `target` (parametrised by joint A3, continuation from `seed`)
/// and return the configuration within limits (shrunk by `margin`) whose link-4 vector is
/// nearest `u_want`. Also returns the smallest distance over the whole walk, limits ignored.
pub fn nearest_on_self_motion(
    arm: &ArmModel,
    target: &Pose,
    seed: &VecJ,
    u_body: &Vector3<f64>,
    u_want: &Vector3<f64>,
    margin: f64,
) -> Option<(SelfMotionPoint, f64)> {
    let start = solve_pad_pose(arm, target, seed, None)?;
    let zero = VecJ::zeros();
    let dist = |q: &VecJ| (link4_direction(arm, q, &zero, u_body).0 - u_want).norm();
    let mut best: Option<SelfMotionPoint> = None;
    let mut overall = f64::INFINITY;
    let mut consider = |q: VecJ, best: &mut Option<SelfMotionPoint>| {
        let dd = dist(&q);
        overall = overall.min(dd);
        if within_limits(arm, &q, margin) && best.is_none_or(|b| dd < b.distance) {
            *best = Some(SelfMotionPoint { q, distance: dd });
        }
    };
    consider(start, &mut best);
    let step = 0.5f64.to_radians();
    for dir in [1.0, -1.0] {
        let mut q = start;
        loop {
            let mut s = q;
            s[A3] += dir * step;
            if s[A3] < arm.lower[A3] || s[A3] > arm.upper[A3] {
                break;
            }
            match solve_pad_pose(arm, target, &s, Some(A3)) {
                Some(qn) if (qn - q).amax() < 0.2 => {
                    q = qn;
                    consider(q, &mut best);
                }
                _ => break,
            }
        }
    }
    // refine around the best point with a golden-section search on A3
    let refined = refine_on_a3(arm, target, best?, step, margin, &dist);
    Some((refined, overall.min(refined.distance)))
}

/// Golden-section search on A3 in ±`step` around `b` (the self-motion walk's nearest point):
/// the nearest configuration within limits.
fn refine_on_a3(
    arm: &ArmModel,
    target: &Pose,
    b: SelfMotionPoint,
    step: f64,
    margin: f64,
    dist: &dyn Fn(&VecJ) -> f64,
) -> SelfMotionPoint {
    let (mut lo, mut hi) = (b.q[A3] - step, b.q[A3] + step);
    let eval = |a3: f64| {
        let mut s = b.q;
        s[A3] = a3;
        solve_pad_pose(arm, target, &s, Some(A3)).map(|q| (dist(&q), q))
    };
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut refined = b;
    for _ in 0..40 {
        let m1 = hi - g * (hi - lo);
        let m2 = lo + g * (hi - lo);
        match (eval(m1), eval(m2)) {
            (Some((d1, q1)), Some((d2, q2))) => {
                if d1 < d2 {
                    hi = m2;
                    if d1 < refined.distance && within_limits(arm, &q1, margin) {
                        refined = SelfMotionPoint {
                            q: q1,
                            distance: d1,
                        };
                    }
                } else {
                    lo = m1;
                    if d2 < refined.distance && within_limits(arm, &q2, margin) {
                        refined = SelfMotionPoint {
                            q: q2,
                            distance: d2,
                        };
                    }
                }
            }
            _ => break,
        }
    }
    refined
}

/// Fixed-size helper: a 6-vector from linear and angular parts.
pub fn twist(lin: &Vector3<f64>, ang: &Vector3<f64>) -> SVector<f64, 6> {
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}
