//! The tasks and constraints of the post-impact mode (sec 3.4.4; the mode itself is
//! [`super::modes::post`]): one multi-robot QP over both arms' q̈, the box
//! acceleration ν̇ (the box is an unactuated robot, sec 2.4) and the linearised friction-cone
//! weights λ ≥ 0 of the pad–box contact points (eqs 2.31, 2.42–2.54, 3.81, 3.82).
//!
//! χ = [q̈₁ (7); q̈₂ (7); ν̇_box (6); λ (2 pads × 4 corners × 4 cone edges)] — 52 variables.
//! The contact points are the four corners of each pad face; the force the pad exerts on the
//! box at corner c is f_c = Σ_μ λ_cμ r_cμ with r_cμ = (n + μ d_μ)/‖·‖ (d_μ = ±x, ±y of the pad),
//! so the cone's edges lie along the pad axes (one of them vertical at the thesis pose).
//! - arms: τ = M q̈ + h + Σ_c J_cᵀ f_c (the box pushes back with −f_c; eq 2.42);
//! - box:  M_b ν̇ + h_b = Σ_c J_b,cᵀ f_c (equality rows);
//! - contact (eq 2.52, per pad, 6 rows): (J ȧ-terms) with the Err/Δt stabilisation, see
//!   [`ContactConstraint`], for the pads in the sensed contact set I_C (eq 2.54); a pad outside
//!   it has λ = 0 ([`LambdaZero`]) and keeps its ante-impact pad tasks
//!   ([`crate::control::modes::post`]);
//! - tasks: direction tasks of both arms, box position and orientation tasks, force task;
//! - torque limits and λ ≥ 0.

use super::tasks::TaskGains;
use super::tasks::{Constraint, ConstraintKind, Task, TaskContext, VarLayout};
use crate::math::so3;
use crate::model::{pose_error, ArmData, ArmModel, BoxModel, Jac, Pose, NJ, PAD_LINK};
use crate::trajectory::{R3Sample, So3Sample};
use nalgebra::{DMatrixViewMut, DVectorViewMut, Matrix3, Matrix6, SMatrix, Vector3, Vector6};
use std::ops::Range;

/// Contact points per pad and edges per friction cone.
pub const N_CORNERS: usize = 4;
pub const N_EDGES: usize = 4;
/// First column of ν̇_box and of λ in χ.
pub const BOX_COL: usize = 2 * NJ;
pub const LAMBDA_COL: usize = BOX_COL + 6;
pub const N_LAMBDA: usize = 2 * N_CORNERS * N_EDGES;
/// Number of post-impact decision variables.
pub const N_POST: usize = LAMBDA_COL + N_LAMBDA;

pub const fn post_layout() -> VarLayout {
    VarLayout {
        n: N_POST,
        arm_ddq: [0, NJ],
    }
}

/// Index of the cone weight λ of (arm, corner, edge) within λ.
#[inline]
pub fn lambda_index(arm: usize, corner: usize, edge: usize) -> usize {
    (arm * N_CORNERS + corner) * N_EDGES + edge
}

/// Column of the cone weight λ of (arm, corner, edge) in χ.
#[inline]
pub fn lambda_col(arm: usize, corner: usize, edge: usize) -> usize {
    LAMBDA_COL + lambda_index(arm, corner, edge)
}

/// Per-pad kinematic quantities of one step.
#[derive(Clone, Copy, Debug)]
pub struct PadFrame {
    pub pose: Pose,
    /// 6×7 world-aligned Jacobian at the pad centre, its J̇q̇ and the pad twist.
    pub jac: Jac,
    pub jdqd: Vector6<f64>,
    pub twist: Vector6<f64>,
    /// Box Jacobian (6×6) at the pad centre, J̇ν there, and the box twist at the pad centre.
    pub jb: Matrix6<f64>,
    pub jbdnu: Vector6<f64>,
    pub box_twist: Vector6<f64>,
    /// Corner linear Jacobians (arm, 3×7) and box point Jacobians (3×6).
    pub corner_jac: [SMatrix<f64, 3, NJ>; N_CORNERS],
    pub corner_jb: [SMatrix<f64, 3, 6>; N_CORNERS],
    /// Cone edge directions of each corner (world; force on the box).
    pub edges: [[Vector3<f64>; N_EDGES]; N_CORNERS],
    /// Contact pose error [p_des − p; log(R_des Rᵀ)] (world).
    pub err: Vector6<f64>,
}

impl Default for PadFrame {
    fn default() -> Self {
        Self {
            pose: Pose::IDENTITY,
            jac: Jac::zeros(),
            jdqd: Vector6::zeros(),
            twist: Vector6::zeros(),
            jb: Matrix6::zeros(),
            jbdnu: Vector6::zeros(),
            box_twist: Vector6::zeros(),
            corner_jac: [SMatrix::zeros(); N_CORNERS],
            corner_jb: [SMatrix::zeros(); N_CORNERS],
            edges: [[Vector3::zeros(); N_EDGES]; N_CORNERS],
            err: Vector6::zeros(),
        }
    }
}

impl PadFrame {
    /// The corner Jacobians (arm and box) and the cone edges (world) at the pad's corners
    /// (`corners` and `local_edges` in pad coordinates); `self.pose` must be set.
    fn fill_corners(
        &mut self,
        arm: &ArmModel,
        d: &ArmData,
        bm: &BoxModel,
        box_pose: &Pose,
        corners: &[Vector3<f64>; N_CORNERS],
        local_edges: &[Vector3<f64>; N_EDGES],
    ) {
        let mut jc = Jac::zeros();
        for (c, corner) in corners.iter().enumerate() {
            let p = self.pose.transform_point(corner);
            arm.point_jacobian(d, PAD_LINK, &p, &mut jc);
            self.corner_jac[c] = jc.fixed_rows::<3>(0).into_owned();
            self.corner_jb[c] = bm
                .point_jacobian(box_pose, &p)
                .fixed_rows::<3>(0)
                .into_owned();
            for (e, le) in local_edges.iter().enumerate() {
                self.edges[c][e] = self.pose.r * le;
            }
        }
    }
}

/// Box state (from the motion-capture part of the sensor reading) and its dynamics.
#[derive(Clone, Copy, Debug)]
pub struct BoxFrame {
    pub pose: Pose,
    pub linvel: Vector3<f64>,
    pub angvel: Vector3<f64>,
    pub mass_matrix: Matrix6<f64>,
    pub bias: Vector6<f64>,
}

impl Default for BoxFrame {
    fn default() -> Self {
        Self {
            pose: Pose::IDENTITY,
            linvel: Vector3::zeros(),
            angvel: Vector3::zeros(),
            mass_matrix: Matrix6::zeros(),
            bias: Vector6::zeros(),
        }
    }
}

/// Everything the post-impact tasks read at one step (filled by [`PostFrame::update`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct PostFrame {
    pub pads: [PadFrame; 2],
    pub boxf: BoxFrame,
}

impl PostFrame {
    /// Fill the per-step quantities. `rel_ref[a]` is the pad pose in the box frame that the
    /// contact constraint holds (captured when the post-impact mode starts).
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    pub fn update(
        &mut self,
        ctx: &TaskContext,
        box_pose: &Pose,
        box_linvel: &Vector3<f64>,
        box_angvel: &Vector3<f64>,
        rel_ref: &[Pose; 2],
        pad_side: f64,
        friction: f64,
    ) {
        let bm = &ctx.model.box_body;
        self.boxf = BoxFrame {
            pose: *box_pose,
            linvel: *box_linvel,
            angvel: *box_angvel,
            mass_matrix: bm.mass_matrix(box_pose),
            bias: bm.bias(box_pose, box_angvel),
        };
        let nu = Vector6::new(
            box_linvel.x,
            box_linvel.y,
            box_linvel.z,
            box_angvel.x,
            box_angvel.y,
            box_angvel.z,
        );
        let hs = 0.5 * pad_side;
        let corners = [
            Vector3::new(hs, hs, 0.0),
            Vector3::new(-hs, hs, 0.0),
            Vector3::new(-hs, -hs, 0.0),
            Vector3::new(hs, -hs, 0.0),
        ];
        let local_edges = [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()]
            .map(|d| (Vector3::z() + d * friction).normalize());
        for a in 0..2 {
            let arm = &ctx.model.arms[a];
            let d = &ctx.data.arms[a];
            let pf = &mut self.pads[a];
            pf.pose = arm.pad_pose(d);
            arm.point_jacobian(d, PAD_LINK, &pf.pose.p, &mut pf.jac);
            pf.jdqd = arm.point_jdot_qdot(d, PAD_LINK, &pf.pose.p);
            pf.twist = arm.point_velocity(d, PAD_LINK, &pf.pose.p);
            pf.jb = bm.point_jacobian(box_pose, &pf.pose.p);
            pf.jbdnu = bm.point_jdot_nu(box_pose, box_angvel, &pf.pose.p);
            pf.box_twist = pf.jb * nu;
            pf.fill_corners(arm, d, bm, box_pose, &corners, &local_edges);
            pf.err = pose_error(&box_pose.compose(&rel_ref[a]), &pf.pose);
        }
    }

    /// Σ_c J_cᵀ f_c of arm a for the cone weights `lambda` (the contact torque in τ).
    pub fn contact_torque(&self, a: usize, lambda: &[f64]) -> SMatrix<f64, NJ, 1> {
        let pf = &self.pads[a];
        let mut tau = SMatrix::<f64, NJ, 1>::zeros();
        for c in 0..N_CORNERS {
            let mut f = Vector3::zeros();
            for e in 0..N_EDGES {
                f += pf.edges[c][e] * lambda[lambda_index(a, c, e)];
            }
            tau += pf.corner_jac[c].transpose() * f;
        }
        tau
    }
}

/// Box position task (eq 3.8 on the box centre): ν̇_lin = target.
#[derive(Clone, Debug)]
pub struct BoxPositionTask {
    pub gains: TaskGains,
    pub reference: R3Sample,
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
}

impl Task for BoxPositionTask {
    fn dim(&self) -> usize {
        3
    }
    fn weight(&self) -> f64 {
        self.gains.weight
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        BOX_COL..BOX_COL + 3
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        let r = &self.reference;
        let target = r.acc + (r.vel - self.v) * self.gains.kd + (r.pos - self.p) * self.gains.kp;
        for k in 0..3 {
            h[(k, BOX_COL + k)] = 1.0;
            eta[k] = -target[k];
        }
    }
}

/// Box orientation task (eq 3.15 / A.13 with B the box frame): ν̇_ang = target.
#[derive(Clone, Debug)]
pub struct BoxOrientationTask {
    pub gains: TaskGains,
    pub reference: So3Sample,
    pub r: Matrix3<f64>,
    pub w: Vector3<f64>,
}

impl Task for BoxOrientationTask {
    fn dim(&self) -> usize {
        3
    }
    fn weight(&self) -> f64 {
        self.gains.weight
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        BOX_COL + 3..BOX_COL + 6
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        let rf = &self.reference;
        let dw = rf.angvel - self.w;
        let target = rf.angacc - self.w.cross(&dw)
            + dw * self.gains.kd
            + self.r * so3::log(&(self.r.transpose() * rf.rot)) * self.gains.kp;
        for k in 0..3 {
            h[(k, BOX_COL + 3 + k)] = 1.0;
            eta[k] = -target[k];
        }
    }
}

/// Force task (eq 3.81): the normal force of each pad on the box equals `squeeze`.
#[derive(Clone, Debug)]
pub struct ForceTask {
    pub weight: f64,
    pub squeeze: f64,
    /// Pad normals (world), per arm.
    pub normals: [Vector3<f64>; 2],
    pub edges: [[[Vector3<f64>; N_EDGES]; N_CORNERS]; 2],
}

impl ForceTask {
    /// Σ_cμ (n · r_cμ) λ_cμ: the normal force pad a exerts on the box for the cone weights
    /// `lambda` (the task's row; eq 3.81).
    pub fn normal_force(&self, a: usize, lambda: &[f64]) -> f64 {
        let mut fnorm = 0.0;
        for c in 0..N_CORNERS {
            for e in 0..N_EDGES {
                fnorm += self.normals[a].dot(&self.edges[a][c][e]) * lambda[lambda_index(a, c, e)];
            }
        }
        fnorm
    }
}

impl Task for ForceTask {
    fn dim(&self) -> usize {
        2
    }
    fn weight(&self) -> f64 {
        self.weight
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        LAMBDA_COL..N_POST
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        for a in 0..2 {
            for c in 0..N_CORNERS {
                for e in 0..N_EDGES {
                    h[(a, lambda_col(a, c, e))] = self.normals[a].dot(&self.edges[a][c][e]);
                }
            }
            eta[a] = -self.squeeze;
        }
    }
}

/// Box equation of motion: M_b ν̇ − Σ J_bᵀ f = −h_b (6 equality rows).
pub struct BoxDynamics<'f> {
    pub frame: &'f PostFrame,
}

impl Constraint for BoxDynamics<'_> {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Equality
    }
    fn dim(&self) -> usize {
        6
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        BOX_COL..N_POST
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        let bf = &self.frame.boxf;
        for r in 0..6 {
            for c in 0..6 {
                a[(r, BOX_COL + c)] = bf.mass_matrix[(r, c)];
            }
            b[r] = -bf.bias[r];
        }
        for arm in 0..2 {
            let pf = &self.frame.pads[arm];
            for c in 0..N_CORNERS {
                for e in 0..N_EDGES {
                    let col = -(pf.corner_jb[c].transpose() * pf.edges[c][e]);
                    for r in 0..6 {
                        a[(r, lambda_col(arm, c, e))] = col[r];
                    }
                }
            }
        }
    }
}

/// Pad–box contact constraint of one arm (eq 2.52): the relative twist of the pad frame with
/// respect to the box-fixed frame at the same point, v_rel = J q̇ − J_b ν, is driven to
/// `k_err · Err / Δt` with the time constant T_v:
/// (J q̈ + J̇q̇ − J_b ν̇ − J̇_b ν) T_v + v_rel − k_err Err/Δt = 0
/// (the thesis: T_v = Δt, i.e. in one step).
pub struct ContactConstraint<'f> {
    pub arm: usize,
    pub frame: &'f PostFrame,
    pub dt: f64,
    pub err_gain: f64,
    /// T_v (s).
    pub vel_tc: f64,
}

impl Constraint for ContactConstraint<'_> {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Equality
    }
    fn dim(&self) -> usize {
        6
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        0..BOX_COL + 6
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        let pf = &self.frame.pads[self.arm];
        let col = ctx.layout.arm_ddq[self.arm];
        let v_rel = pf.twist - pf.box_twist;
        let rhs = (pf.err * (self.err_gain / self.dt) - v_rel) / self.vel_tc - pf.jdqd + pf.jbdnu;
        for r in 0..6 {
            for c in 0..NJ {
                a[(r, col + c)] = pf.jac[(r, c)];
            }
            for c in 0..6 {
                a[(r, BOX_COL + c)] = -pf.jb[(r, c)];
            }
            b[r] = rhs[r];
        }
    }
}

/// Joint torque limits with contact forces: |M q̈ + h + Σ J_cᵀ f_c| ≤ τ_max.
pub struct PostTorqueLimits<'f> {
    pub arm: usize,
    pub frame: &'f PostFrame,
    pub scale: f64,
}

impl Constraint for PostTorqueLimits<'_> {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Inequality
    }
    fn dim(&self) -> usize {
        2 * NJ
    }
    fn columns(&self, l: &VarLayout) -> Range<usize> {
        0..l.n
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        super::tasks::torque_limit_rows(ctx, self.arm, self.scale, a, b);
        let pf = &self.frame.pads[self.arm];
        for c in 0..N_CORNERS {
            for e in 0..N_EDGES {
                let g = pf.corner_jac[c].transpose() * pf.edges[c][e];
                let lc = lambda_col(self.arm, c, e);
                for r in 0..NJ {
                    a[(r, lc)] = g[r];
                    a[(NJ + r, lc)] = -g[r];
                }
            }
        }
    }
}

/// λ = 0 for the cone weights of a pad outside the contact set I_C (eq 2.54 sums the contact
/// forces over the closed contacts only): the QP may not plan a force on a pad that does not
/// touch the box.
pub struct LambdaZero {
    pub arm: usize,
}

impl Constraint for LambdaZero {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Equality
    }
    fn dim(&self) -> usize {
        N_CORNERS * N_EDGES
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        let first = lambda_col(self.arm, 0, 0);
        first..first + N_CORNERS * N_EDGES
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        let first = lambda_col(self.arm, 0, 0);
        for k in 0..N_CORNERS * N_EDGES {
            a[(k, first + k)] = 1.0;
            b[k] = 0.0;
        }
    }
}

/// λ ≥ 0 (eq 2.54c): −λ ≤ 0.
pub struct LambdaNonNegative;

impl Constraint for LambdaNonNegative {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Inequality
    }
    fn dim(&self) -> usize {
        N_LAMBDA
    }
    fn columns(&self, _l: &VarLayout) -> Range<usize> {
        LAMBDA_COL..N_POST
    }
    fn fill(
        &self,
        _ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        for k in 0..N_LAMBDA {
            a[(k, LAMBDA_COL + k)] = -1.0;
            b[k] = 0.0;
        }
    }
}
