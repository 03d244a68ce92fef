//! QP tasks and constraints as small plug-ins (thesis sec 2.3, 3.2.2–3.2.4).
//!
//! A [`Task`] writes its rows of the weighted cost ½ w ‖H χ + η‖² (eqs 2.26–2.28) into
//! buffers the QP owns; a [`Constraint`] writes rows of `A χ (=|≤) b`. Both only see a
//! [`TaskContext`] (the controller's model, its workspace filled at the current joint state,
//! and the layout of the decision variables χ), never the simulator.
//!
//! Each motion task is a PD law on an acceleration-level quantity that is affine in q̈:
//! `ÿ = J q̈ + J̇q̇`, target `ÿ* = ÿ_ref + kd (ẏ_ref − ẏ) + kp (y_ref − y)`, so
//! `H = J` and `η = J̇q̇ − ÿ*` (the rows the task would like to be zero).
//!
//! The post-impact mode adds more implementations ([`super::post_tasks`]: a force task, contact
//! constraints, box tasks) that act on further decision variables (box acceleration,
//! contact-force weights) declared in [`VarLayout`]; the assembly in [`super::qp`] is the same.

use crate::fields::{closed, section, DefaultValue, FieldSpec};
use crate::math::so3;
use crate::model::{Data, Jac, Model, LINK4, NJ, PAD_LINK};
use crate::trajectory::{R3Sample, S2Sample, So3Sample};
use nalgebra::{DMatrixViewMut, DVectorViewMut, Vector3};
use std::ops::Range;

section! {
    /// One task's PD gains and weight (table 4.3).
    #[derive(Copy)]
    pub struct TaskGains {
        kp: N => num, FieldSpec::num("1/s²", DefaultValue::Required,
            closed(0.0, 1e6, "a stiffness (1/s²)"))
            .doc("stiffness of the task's PD law");
        kd: N => num, FieldSpec::num("1/s", DefaultValue::Required,
            closed(0.0, 1e4, "a damping (1/s)"))
            .doc("damping of the task's PD law (thesis: 2√kp)");
        weight: N => num, FieldSpec::num("–", DefaultValue::Required,
            closed(0.0, 1e9, "a task weight"))
            .doc("task weight in the QP objective");
    }
}

/// Where each arm's joint accelerations sit in the decision vector χ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VarLayout {
    /// Total number of decision variables.
    pub n: usize,
    /// First column of arm a's q̈ (7 consecutive columns).
    pub arm_ddq: [usize; 2],
}

impl VarLayout {
    /// The q̈ columns of arm a.
    pub fn arm_columns(&self, a: usize) -> Range<usize> {
        self.arm_ddq[a]..self.arm_ddq[a] + NJ
    }

    /// χ = [q̈₁; q̈₂] (the ante-impact and intermediate modes).
    pub const fn joints_only() -> VarLayout {
        VarLayout {
            n: 2 * NJ,
            arm_ddq: [0, NJ],
        }
    }
}

/// Everything a task or constraint may read at one control step.
pub struct TaskContext<'a> {
    pub model: &'a Model,
    /// Filled by [`Model::update`] at the sensed (q, q̇).
    pub data: &'a Data,
    pub layout: &'a VarLayout,
}

/// One weighted least-squares task ½ w ‖H χ + η‖².
pub trait Task {
    /// Number of rows of H.
    fn dim(&self) -> usize;
    /// Task weight w.
    fn weight(&self) -> f64;
    /// Writes H (`dim × layout.n`, zeroed on entry in the declared [`Task::columns`], which
    /// are the only ones it may write) and η (`dim`).
    fn fill(
        &self,
        ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    );
    /// The columns of χ that H may touch (its sparsity; default: all).
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        0..layout.n
    }
}

/// Equality `A χ = b` or inequality `A χ ≤ b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintKind {
    Equality,
    Inequality,
}

/// A block of linear constraint rows.
pub trait Constraint {
    fn kind(&self) -> ConstraintKind;
    fn dim(&self) -> usize;
    /// Writes A (`dim × layout.n`, zeroed on entry) and b (`dim`).
    fn fill(
        &self,
        ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    );
    /// The columns of χ that A may touch (its sparsity; default: all).
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        0..layout.n
    }
}

/// Copies a 3×7 block of a Jacobian (rows `r0..r0+3`) into H at the arm's columns, scaled.
fn put_jac_rows(h: &mut DMatrixViewMut<'_, f64>, row: usize, col: usize, j: &Jac, r0: usize) {
    for r in 0..3 {
        for c in 0..NJ {
            h[(row + r, col + c)] = j[(r0 + r, c)];
        }
    }
}

/// Position task of the pad-centre point (on link 7) of one arm (eq 3.8).
#[derive(Clone, Debug)]
pub struct PositionTask {
    pub arm: usize,
    pub gains: TaskGains,
    /// Reference position / velocity / acceleration (world), set every step.
    pub reference: R3Sample,
}

impl Task for PositionTask {
    fn dim(&self) -> usize {
        3
    }
    fn weight(&self) -> f64 {
        self.gains.weight
    }
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        layout.arm_columns(self.arm)
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        let arm = &ctx.model.arms[self.arm];
        let d = &ctx.data.arms[self.arm];
        let p = arm.pad_pose(d).p;
        let mut j = Jac::zeros();
        arm.point_jacobian(d, PAD_LINK, &p, &mut j);
        put_jac_rows(h, 0, ctx.layout.arm_ddq[self.arm], &j, 0);
        let v = arm
            .point_velocity(d, PAD_LINK, &p)
            .fixed_rows::<3>(0)
            .into_owned();
        let bias = arm
            .point_jdot_qdot(d, PAD_LINK, &p)
            .fixed_rows::<3>(0)
            .into_owned();
        let r = &self.reference;
        let target = r.acc + (r.vel - v) * self.gains.kd + (r.pos - p) * self.gains.kp;
        let e = bias - target;
        for k in 0..3 {
            eta[k] = e[k];
        }
    }
}

/// Orientation task of the pad frame of one arm: PD on SO(3) (eq 3.15, Appendix A eq A.13):
/// `ω̇_B* = ω̇_D − ω_B × (ω_D − ω_B) + kd (ω_D − ω_B) + kp R_B log(R_Bᵀ R_D)^∨`.
#[derive(Clone, Debug)]
pub struct OrientationTask {
    pub arm: usize,
    pub gains: TaskGains,
    /// Reference orientation (world_from_pad), angular velocity and acceleration (world).
    pub reference: So3Sample,
}

impl Task for OrientationTask {
    fn dim(&self) -> usize {
        3
    }
    fn weight(&self) -> f64 {
        self.gains.weight
    }
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        layout.arm_columns(self.arm)
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        let arm = &ctx.model.arms[self.arm];
        let d = &ctx.data.arms[self.arm];
        let pad = arm.pad_pose(d);
        let mut j = Jac::zeros();
        arm.point_jacobian(d, PAD_LINK, &pad.p, &mut j);
        put_jac_rows(h, 0, ctx.layout.arm_ddq[self.arm], &j, 3);
        let w_b = d.omega[PAD_LINK];
        let bias = d.domega_bias[PAD_LINK];
        let r = &self.reference;
        let dw = r.angvel - w_b;
        let log_e = so3::log(&(pad.r.transpose() * r.rot));
        let target = r.angacc - w_b.cross(&dw) + dw * self.gains.kd + pad.r * log_e * self.gains.kp;
        let e = bias - target;
        for k in 0..3 {
            eta[k] = e[k];
        }
    }
}

/// Direction task of the link-4 vector `u = R_link4 u_body` of one arm (eq 3.20–3.23):
/// `ü = ω̇ × u + ω × (ω × u)`, so `H = −[u]× J_ω(link 4)` and `η = −u × (J̇q̇)_ω + ω × (ω × u) − ü*`.
#[derive(Clone, Debug)]
pub struct DirectionTask {
    pub arm: usize,
    pub gains: TaskGains,
    /// The body vector in link-4 coordinates.
    pub u_body: Vector3<f64>,
    /// Reference direction, its velocity and acceleration (world), set every step.
    pub reference: S2Sample,
}

impl Task for DirectionTask {
    fn dim(&self) -> usize {
        3
    }
    fn weight(&self) -> f64 {
        self.gains.weight
    }
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        layout.arm_columns(self.arm)
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        let d = &ctx.data.arms[self.arm];
        let col = ctx.layout.arm_ddq[self.arm];
        let u = d.o_m[LINK4].r * self.u_body;
        // ω̇ × u = −u × ω̇; the angular Jacobian column of joint c ≤ 4 is its world axis z_c.
        for c in 0..=LINK4 {
            let hc = -u.cross(&d.z[c]);
            for r in 0..3 {
                h[(r, col + c)] = hc[r];
            }
        }
        let w = d.omega[LINK4];
        let du = w.cross(&u);
        let drift = d.domega_bias[LINK4].cross(&u) + w.cross(&du);
        let r = &self.reference;
        let target = r.diracc + (r.dirvel - du) * self.gains.kd + (r.dir - u) * self.gains.kp;
        let e = drift - target;
        for k in 0..3 {
            eta[k] = e[k];
        }
    }
}

/// Joint torque limits of one arm for the free-motion modes, where τ = M q̈ + h (eq 2.29b):
/// `M q̈ ≤ τ_max − h` and `−M q̈ ≤ τ_max + h`. `scale` ∈ (0, 1] shrinks the limits.
#[derive(Clone, Debug)]
pub struct TorqueLimits {
    pub arm: usize,
    pub scale: f64,
}

impl Constraint for TorqueLimits {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Inequality
    }
    fn dim(&self) -> usize {
        2 * NJ
    }
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        layout.arm_columns(self.arm)
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        torque_limit_rows(ctx, self.arm, self.scale, a, b);
    }
}

/// The rows `±M q̈ ≤ τ_max ∓ h` of one arm (the contact terms, if any, are added by the caller).
pub(crate) fn torque_limit_rows(
    ctx: &TaskContext,
    arm_index: usize,
    scale: f64,
    a: &mut DMatrixViewMut<'_, f64>,
    b: &mut DVectorViewMut<'_, f64>,
) {
    let arm = &ctx.model.arms[arm_index];
    let d = &ctx.data.arms[arm_index];
    let col = ctx.layout.arm_ddq[arm_index];
    for r in 0..NJ {
        for c in 0..NJ {
            let m = d.mass_matrix[(r, c)];
            a[(r, col + c)] = m;
            a[(NJ + r, col + c)] = -m;
        }
        let lim = arm.max_torque[r] * scale;
        b[r] = lim - d.nle[r];
        b[NJ + r] = lim + d.nle[r];
    }
}
