//! The extended reference task trajectories the controller consumes (thesis sec 3.3.1, 4.1, 4.3).
//!
//! - ante-impact: per arm the pad-centre position, the pad orientation and the direction of a
//!   body vector u on link 4, over [ante_t0, ante_tf] (past τ: the extension);
//! - post-impact: box position, box orientation and per arm the link-4 direction, over
//!   [post_t0, post_tf] (before the post-impact state time: the backward extension).
//!
//! The direction conditions away from t0 are derived from the kinematics: the thesis's
//! direction values come from its V-REP arm and are not reachable by this arm model together
//! with the pad pose, so at each such knot we solve IK for the pad pose and walk the
//! self-motion to the configuration whose link-4 vector is nearest the thesis's value, take u
//! there and u̇ from the minimum-norm joint velocity producing the pad's reference twist.

use super::{
    R3Conditions, R3Curve, R3Sample, S2Conditions, S2Curve, S2Sample, So3Conditions, So3Curve,
    So3Sample,
};
use crate::model::ik::{link4_direction, min_norm_velocity, nearest_on_self_motion, twist};
use crate::model::{ArmData, Model, Pose, VecJ, LINK4};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReferenceError {
    #[error("trajectory: {0}")]
    Trajectory(#[from] super::TrajectoryError),
    #[error("no inverse-kinematics solution within joint limits for {what}")]
    NoIk { what: String },
}

/// Three-knot conditions for a vector quantity: values at (t0, τ, tf).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knots {
    pub t0: Vector3<f64>,
    pub tau: Vector3<f64>,
    pub tf: Vector3<f64>,
}

/// Conditions of the extended ante-impact reference (tables 4.1, 4.2, eqs 4.1/4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct AnteSpec {
    pub t0: f64,
    pub tau: f64,
    pub tf: f64,
    /// Per arm: pad-centre position and velocity at the knots, acceleration at τ.
    pub pos: [Knots; 2],
    pub vel: [Knots; 2],
    pub acc_tau: [Vector3<f64>; 2],
    /// Per arm: constant pad orientation (world_from_pad).
    pub rot: [Matrix3<f64>; 2],
    /// Per arm: the thesis's direction values; t0 is used exactly (it defines the link-4
    /// body vector at the nominal q0), τ and tf only select the self-motion configuration.
    pub dir_thesis: [Knots; 2],
    /// Nominal initial joint angles (rad) per arm.
    pub q0: [VecJ; 2],
}

/// The post-impact task state at the state time (from the impact; see issue "full lift").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostState {
    pub box_pos: Vector3<f64>,
    pub box_vel: Vector3<f64>,
    pub box_rot: Matrix3<f64>,
    pub box_angvel: Vector3<f64>,
    /// Per arm link-4 direction and its velocity; `None`: derive from the kinematics.
    pub dir: Option<[(Vector3<f64>, Vector3<f64>); 2]>,
}

/// Conditions of the extended post-impact reference (tables 4.4–4.6).
#[derive(Clone, Debug, PartialEq)]
pub struct PostSpec {
    pub t0: f64,
    /// Time of the post-impact state (the middle knot; the thesis used 1.01 s).
    pub t_state: f64,
    pub tf: f64,
    pub box_pos_t0: Vector3<f64>,
    pub box_pos_tf: Vector3<f64>,
    pub box_vel_t0: Vector3<f64>,
    pub box_vel_tf: Vector3<f64>,
    pub box_acc_state: Vector3<f64>,
    pub box_rot_t0: Matrix3<f64>,
    pub box_rot_tf: Matrix3<f64>,
    pub box_angvel_t0: Vector3<f64>,
    pub box_angvel_tf: Vector3<f64>,
    pub state: PostState,
    /// Thesis direction values (t0, t_state, tf) guiding the self-motion choice.
    pub dir_thesis: [Knots; 2],
    /// Pad-centre offsets from the box centre in box axes (the contact-face centres), per arm.
    pub pad_offset_box: [Vector3<f64>; 2],
}

/// Extended ante-impact reference of one arm.
#[derive(Clone, Debug)]
pub struct ArmAnte {
    pub pos: R3Curve,
    pub ori: So3Curve,
    pub dir: S2Curve,
}

/// All reference curves and the link-4 body vectors.
#[derive(Clone, Debug)]
pub struct References {
    pub ante: [ArmAnte; 2],
    pub post_box_pos: R3Curve,
    pub post_box_ori: So3Curve,
    pub post_dir: [S2Curve; 2],
    /// Link-4 body vector of the direction task, per arm (link-4 coordinates).
    pub u_body: [Vector3<f64>; 2],
    /// Joint configurations at the derived knots (ante τ, ante tf, post t0, post tf) per arm.
    pub knot_q: [[VecJ; 4]; 2],
    /// Distance of the derived direction to the thesis's value at each derived knot.
    pub knot_dir_gap: [[f64; 4]; 2],
    /// Samples at the control steps (see [`References::with_sample_table`]); shared by the
    /// clones the runs of a sweep make.
    table: Option<Arc<SampleTable>>,
}

/// The references sampled at the plant's clock t₀ = 0, tₖ₊₁ = tₖ + Δt (the same floating-point
/// accumulation as [`crate::plant::Plant`]'s time), so that a controller step finds its
/// samples instead of evaluating the De Casteljau recursions. A lookup hits only when t equals
/// tₖ bit for bit, so the cache returns exactly what the evaluation would.
#[derive(Debug)]
struct SampleTable {
    dt: f64,
    t: Vec<f64>,
    ante: Vec<[AnteSample; 2]>,
    post: Vec<PostSample>,
}

impl SampleTable {
    fn index(&self, t: f64) -> Option<usize> {
        let k = (t / self.dt).round();
        if !(k >= 0.0 && k < self.t.len() as f64) {
            return None;
        }
        let k = k as usize;
        (self.t[k].to_bits() == t.to_bits()).then_some(k)
    }
}

/// Samples of the ante reference of one arm at t.
#[derive(Clone, Copy, Debug)]
pub struct AnteSample {
    pub pos: R3Sample,
    pub ori: So3Sample,
    pub dir: S2Sample,
}

/// Samples of the post reference at t.
#[derive(Clone, Copy, Debug)]
pub struct PostSample {
    pub box_pos: R3Sample,
    pub box_ori: So3Sample,
    pub dir: [S2Sample; 2],
}

impl References {
    /// The same references with their samples at the control steps of period `dt` up to
    /// `t_end` precomputed (a pure cache: `ante_at` / `post_at` return bit-identical values).
    /// The curves must not be changed afterwards (or the cache dropped with
    /// [`References::without_sample_table`]).
    pub fn with_sample_table(mut self, dt: f64, t_end: f64) -> References {
        self.table = None;
        if !(dt > 0.0 && t_end.is_finite() && t_end >= 0.0) {
            return self;
        }
        let n = (t_end / dt).ceil() as usize + 2;
        let mut tb = SampleTable {
            dt,
            t: Vec::with_capacity(n),
            ante: Vec::with_capacity(n),
            post: Vec::with_capacity(n),
        };
        let mut t = 0.0;
        for _ in 0..n {
            tb.t.push(t);
            tb.ante.push([self.ante_at(0, t), self.ante_at(1, t)]);
            tb.post.push(self.post_at(t));
            t += dt;
        }
        self.table = Some(Arc::new(tb));
        self
    }

    /// The references without the sample cache (every call evaluates the curves).
    pub fn without_sample_table(mut self) -> References {
        self.table = None;
        self
    }

    /// Whether a sample cache is attached.
    pub fn has_sample_table(&self) -> bool {
        self.table.is_some()
    }

    pub fn ante_at(&self, arm: usize, t: f64) -> AnteSample {
        if let Some(tb) = &self.table {
            if let Some(k) = tb.index(t) {
                return tb.ante[k][arm];
            }
        }
        let a = &self.ante[arm];
        AnteSample {
            pos: a.pos.eval(t),
            ori: a.ori.eval(t),
            dir: a.dir.eval(t),
        }
    }

    pub fn post_at(&self, t: f64) -> PostSample {
        if let Some(tb) = &self.table {
            if let Some(k) = tb.index(t) {
                return tb.post[k];
            }
        }
        PostSample {
            box_pos: self.post_box_pos.eval(t),
            box_ori: self.post_box_ori.eval(t),
            dir: [self.post_dir[0].eval(t), self.post_dir[1].eval(t)],
        }
    }
}

/// Margin kept from the joint limits when choosing knot configurations (rad).
pub const LIMIT_MARGIN: f64 = 0.1745; // 10°

/// Derived direction condition at a pad pose and twist: (u, u̇, q, gap to the thesis value).
#[allow(clippy::too_many_arguments)]
fn derive_direction(
    model: &Model,
    arm: usize,
    pad: &Pose,
    pad_twist: (&Vector3<f64>, &Vector3<f64>),
    seed: &VecJ,
    u_body: &Vector3<f64>,
    u_thesis: &Vector3<f64>,
    what: &str,
) -> Result<(Vector3<f64>, Vector3<f64>, VecJ, f64), ReferenceError> {
    let a = &model.arms[arm];
    let want = u_thesis.normalize();
    let (pt, _) =
        nearest_on_self_motion(a, pad, seed, u_body, &want, LIMIT_MARGIN).ok_or_else(|| {
            ReferenceError::NoIk {
                what: what.to_string(),
            }
        })?;
    let dq = min_norm_velocity(a, &pt.q, &twist(pad_twist.0, pad_twist.1));
    let (u, du) = link4_direction(a, &pt.q, &dq, u_body);
    Ok((u, du, pt.q, pt.distance))
}

/// One arm's ante-impact branch (sec 3.3.2): its curves, the direction u(τ), u̇(τ), and the
/// IK configurations and direction gaps at τ and t_f.
struct AnteArm {
    curves: ArmAnte,
    dir_tau: (Vector3<f64>, Vector3<f64>),
    q: [VecJ; 2],
    gap: [f64; 2],
}

/// The ante-impact branch of arm `a` (pad position eq 3.8, orientation eq 3.15, link-4
/// direction eq 3.20).
fn ante_arm(
    model: &Model,
    ante: &AnteSpec,
    a: usize,
    u_body: &Vector3<f64>,
) -> Result<AnteArm, ReferenceError> {
    let zero = Vector3::zeros();
    let r = ante.rot[a];
    let arm = crate::model::ARM_NAMES[a];
    let pad_tau = Pose::new(r, ante.pos[a].tau);
    let (u_tau, du_tau, q_tau, g_tau) = derive_direction(
        model,
        a,
        &pad_tau,
        (&ante.vel[a].tau, &zero),
        &ante.q0[a],
        u_body,
        &ante.dir_thesis[a].tau,
        &format!("{arm} ante pad pose at tau"),
    )?;
    let pad_tf = Pose::new(r, ante.pos[a].tf);
    let (u_f, du_f, q_f, g_f) = derive_direction(
        model,
        a,
        &pad_tf,
        (&ante.vel[a].tf, &zero),
        &q_tau,
        u_body,
        &ante.dir_thesis[a].tf,
        &format!("{arm} ante pad pose at tf"),
    )?;
    let pos = R3Curve::new(R3Conditions {
        t0: ante.t0,
        tau: ante.tau,
        tf: ante.tf,
        p0: ante.pos[a].t0,
        p_tau: ante.pos[a].tau,
        p_f: ante.pos[a].tf,
        v0: ante.vel[a].t0,
        v_tau: ante.vel[a].tau,
        v_f: ante.vel[a].tf,
        a_tau: ante.acc_tau[a],
    })?;
    let ori = So3Curve::new(So3Conditions {
        t0: ante.t0,
        tau: ante.tau,
        tf: ante.tf,
        r0: r,
        r_tau: r,
        r_f: r,
        w0: zero,
        w_tau: zero,
        w_f: zero,
    })?;
    let dir = S2Curve::new(S2Conditions {
        t0: ante.t0,
        tau: ante.tau,
        tf: ante.tf,
        u0: ante.dir_thesis[a].t0,
        u_tau,
        u_f,
        du0: zero,
        du_tau,
        du_f,
    })?;
    Ok(AnteArm {
        curves: ArmAnte { pos, ori, dir },
        dir_tau: (u_tau, du_tau),
        q: [q_tau, q_f],
        gap: [g_tau, g_f],
    })
}

/// The box's post-impact position and orientation curves through the post-impact state.
fn post_box_curves(post: &PostSpec) -> Result<(R3Curve, So3Curve), ReferenceError> {
    let st = &post.state;
    let box_pos = R3Curve::new(R3Conditions {
        t0: post.t0,
        tau: post.t_state,
        tf: post.tf,
        p0: post.box_pos_t0,
        p_tau: st.box_pos,
        p_f: post.box_pos_tf,
        v0: post.box_vel_t0,
        v_tau: st.box_vel,
        v_f: post.box_vel_tf,
        a_tau: post.box_acc_state,
    })?;
    let box_ori = So3Curve::new(So3Conditions {
        t0: post.t0,
        tau: post.t_state,
        tf: post.tf,
        r0: post.box_rot_t0,
        r_tau: st.box_rot,
        r_f: post.box_rot_tf,
        w0: post.box_angvel_t0,
        w_tau: st.box_angvel,
        w_f: post.box_angvel_tf,
    })?;
    Ok((box_pos, box_ori))
}

/// Arm `a`'s post-impact link-4 direction curve, with the IK configurations and direction
/// gaps at the post knots t0 and t_f. The pads hold the box at its reference pose; the pad
/// orientation is the ante pad orientation expressed relative to the box's.
fn post_direction(
    model: &Model,
    ante: &AnteSpec,
    post: &PostSpec,
    a: usize,
    u_body: &Vector3<f64>,
    ante_arm: &AnteArm,
) -> Result<(S2Curve, [VecJ; 2], [f64; 2]), ReferenceError> {
    let arm = crate::model::ARM_NAMES[a];
    let seed = &ante_arm.q[0];
    let off = post.pad_offset_box[a];
    let pad_pose_at =
        |bp: &Vector3<f64>, br: &Matrix3<f64>| Pose::new(br * ante.rot[a], bp + br * off);
    // the pad's pose and twist when the box has this pose and twist
    let pad_state = |bp, br: &Matrix3<f64>, bv: &Vector3<f64>, bw: &Vector3<f64>| {
        (pad_pose_at(bp, br), bv + bw.cross(&(br * off)))
    };
    let derive = |(p, v): (Pose, Vector3<f64>), w: &Vector3<f64>, u: &Vector3<f64>, what| {
        derive_direction(
            model,
            a,
            &p,
            (&v, w),
            seed,
            u_body,
            u,
            &format!("{arm} {what}"),
        )
    };
    let (u0, du0, q0p, g0) = derive(
        pad_state(
            &post.box_pos_t0,
            &post.box_rot_t0,
            &post.box_vel_t0,
            &post.box_angvel_t0,
        ),
        &post.box_angvel_t0,
        &post.dir_thesis[a].t0,
        "post pad pose at t0",
    )?;
    let (uf, duf, qfp, gf) = derive(
        pad_state(
            &post.box_pos_tf,
            &post.box_rot_tf,
            &post.box_vel_tf,
            &post.box_angvel_tf,
        ),
        &post.box_angvel_tf,
        &post.dir_thesis[a].tf,
        "post pad pose at tf",
    )?;
    let st = &post.state;
    let (us, dus) = match st.dir {
        Some(d) => d[a],
        None => {
            // consistent with the ante configuration at τ moving with the box state
            let (u, du, _, _) = derive(
                pad_state(&st.box_pos, &st.box_rot, &st.box_vel, &st.box_angvel),
                &st.box_angvel,
                &ante_arm.dir_tau.0,
                "post pad pose at the state time",
            )?;
            (u, du)
        }
    };
    let curve = S2Curve::new(S2Conditions {
        t0: post.t0,
        tau: post.t_state,
        tf: post.tf,
        u0,
        u_tau: us,
        u_f: uf,
        du0,
        du_tau: dus,
        du_f: duf,
    })?;
    Ok((curve, [q0p, qfp], [g0, gf]))
}

/// Build all references.
pub fn build(
    model: &Model,
    ante: &AnteSpec,
    post: &PostSpec,
) -> Result<References, ReferenceError> {
    let u_body: [Vector3<f64>; 2] = [0, 1].map(|a| {
        // body vector: u(0) of table 4.2 expressed in link 4 at the nominal q0
        let mut d = ArmData::default();
        model.arms[a].forward_kinematics(&mut d, &ante.q0[a]);
        d.o_m[LINK4].r.transpose() * ante.dir_thesis[a].t0.normalize()
    });
    let a0 = ante_arm(model, ante, 0, &u_body[0])?;
    let a1 = ante_arm(model, ante, 1, &u_body[1])?;
    let (post_box_pos, post_box_ori) = post_box_curves(post)?;
    let (d0, q0, g0) = post_direction(model, ante, post, 0, &u_body[0], &a0)?;
    let (d1, q1, g1) = post_direction(model, ante, post, 1, &u_body[1], &a1)?;
    let knot_q = [
        [a0.q[0], a0.q[1], q0[0], q0[1]],
        [a1.q[0], a1.q[1], q1[0], q1[1]],
    ];
    let knot_dir_gap = [
        [a0.gap[0], a0.gap[1], g0[0], g0[1]],
        [a1.gap[0], a1.gap[1], g1[0], g1[1]],
    ];
    Ok(References {
        ante: [a0.curves, a1.curves],
        post_box_pos,
        post_box_ori,
        post_dir: [d0, d1],
        u_body,
        knot_q,
        knot_dir_gap,
        table: None,
    })
}
