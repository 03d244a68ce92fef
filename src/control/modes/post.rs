//! The post-impact mode (sec 3.4.4): the multi-robot QP of [`crate::control::post_tasks`] (box as an
//! unactuated robot, contact constraints, friction-cone weights, force task) on the
//! post-impact references (eq 2.54 with the cost of eq 3.82).

use super::StepTiming;
use crate::control::post_tasks::{
    post_layout, BoxDynamics, BoxOrientationTask, BoxPositionTask, ContactConstraint, ForceTask,
    LambdaNonNegative, LambdaZero, PostFrame, PostTorqueLimits, BOX_COL, LAMBDA_COL, N_CORNERS,
    N_EDGES, N_LAMBDA, N_POST,
};
use crate::control::qp::{Qp, QpConfig, QpDims, QpReport};
use crate::control::tasks::{
    Constraint, DirectionTask, OrientationTask, PositionTask, Task, TaskContext,
};
use crate::control::telemetry::BoxTelemetry;
use crate::control::ControllerSettings;
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{Data, Model, Pose, VecJ, NJ};
use crate::trajectory::reference::{PostSample, References};
use crate::trajectory::{R3Sample, So3Sample};
use nalgebra::{Matrix3, Vector3};

/// The post-impact QP: tasks, per-step contact frame, the sensed contact set, held pad poses
/// and solvers.
pub struct PostMode {
    dir: [DirectionTask; 2],
    box_pos: BoxPositionTask,
    box_ori: BoxOrientationTask,
    force: ForceTask,
    /// Position and orientation tasks on the extended ante-impact references of the pads not
    /// yet in the contact set (they keep approaching the box as in the ante-impact mode).
    pad_pos: [PositionTask; 2],
    pad_ori: [OrientationTask; 2],
    frame: PostFrame,
    /// The contact set I_C (eq 2.54 sums the contact terms over the closed contacts): a pad
    /// joins at its first sensed contact (at or after the switch) and stays.
    in_set: [bool; 2],
    /// Pad poses in the box frame held by the contact constraints (captured when the pad
    /// joined I_C).
    rel_ref: [Pose; 2],
    /// Set by [`PostMode::enter`]: the next [`PostMode::update`] (the entry step's) captures
    /// `rel_ref` of both pads.
    capture_pending: bool,
    /// One QP per contact set (index `in_set[0] + 2 in_set[1]`; built on first use): a pad in
    /// I_C has its 6 contact rows, a pad outside has λ = 0.
    qps: [Option<Qp>; 4],
    qp_config: QpConfig,
    /// The times at which the pads outside I_C sample their ante-impact references (`None`:
    /// the clock's; a time-invariant controller sets its phases).
    pad_times: Option<[f64; 2]>,
}

/// The constraints of one step (they read the step's [`PostFrame`]).
struct PostConstraints<'f> {
    dynamics: BoxDynamics<'f>,
    contact: [ContactConstraint<'f>; 2],
    torque: [PostTorqueLimits<'f>; 2],
    zero: [LambdaZero; 2],
}

impl<'f> PostConstraints<'f> {
    fn new(frame: &'f PostFrame, settings: &ControllerSettings) -> PostConstraints<'f> {
        let dt = settings
            .post
            .contact_time_constant
            .unwrap_or(settings.timing.control_period);
        let err_gain = settings.post.contact_err_gain;
        let scale = settings.torque_limit_scale;
        PostConstraints {
            dynamics: BoxDynamics { frame },
            contact: [0, 1].map(|arm| ContactConstraint {
                arm,
                frame,
                dt,
                err_gain,
                vel_tc: settings.timing.contact_velocity_tc,
            }),
            torque: [0, 1].map(|arm| PostTorqueLimits { arm, frame, scale }),
            zero: [0, 1].map(|arm| LambdaZero { arm }),
        }
    }

    /// Equalities (box dynamics; per pad its contact rows if it is in I_C, else λ = 0), then
    /// inequalities (torque limits, λ ≥ 0).
    fn list(&self, in_set: [bool; 2]) -> [&dyn Constraint; 6] {
        let pad = |a: usize| -> &dyn Constraint {
            if in_set[a] {
                &self.contact[a]
            } else {
                &self.zero[a]
            }
        };
        let [l0, l1] = &self.torque;
        [&self.dynamics, pad(0), pad(1), l0, l1, &LambdaNonNegative]
    }
}

impl PostMode {
    pub fn new(refs: &References, settings: &ControllerSettings) -> PostMode {
        let r = refs.post_at(0.0);
        let (gains, post) = (&settings.gains, &settings.post);
        let dir = [0, 1].map(|a| DirectionTask {
            arm: a,
            gains: gains.direction,
            u_body: refs.u_body[a],
            reference: r.dir[a],
        });
        let box_pos = BoxPositionTask {
            gains: gains.position,
            reference: r.box_pos,
            p: Vector3::zeros(),
            v: Vector3::zeros(),
        };
        let box_ori = BoxOrientationTask {
            gains: gains.orientation,
            reference: r.box_ori,
            r: Matrix3::identity(),
            w: Vector3::zeros(),
        };
        let force = ForceTask {
            weight: post.force_weight,
            squeeze: post.squeeze,
            normals: [Vector3::zeros(); 2],
            edges: [[[Vector3::zeros(); N_EDGES]; N_CORNERS]; 2],
        };
        let (pad_pos, pad_ori) = super::ante::pad_tasks(refs, gains);
        PostMode {
            dir,
            box_pos,
            box_ori,
            force,
            pad_pos,
            pad_ori,
            frame: PostFrame::default(),
            in_set: [false; 2],
            rel_ref: [Pose::IDENTITY; 2],
            capture_pending: false,
            qps: [None, None, None, None],
            qp_config: settings.qp.clone(),
            pad_times: None,
        }
    }

    /// An exact copy, if its QPs can be copied ([`Qp::try_clone`]).
    pub fn try_clone(&self) -> Option<PostMode> {
        let mut qps: [Option<Qp>; 4] = [None, None, None, None];
        for (to, from) in qps.iter_mut().zip(&self.qps) {
            if let Some(q) = from {
                *to = Some(q.try_clone()?);
            }
        }
        Some(PostMode {
            dir: self.dir.clone(),
            box_pos: self.box_pos.clone(),
            box_ori: self.box_ori.clone(),
            force: self.force.clone(),
            pad_pos: self.pad_pos.clone(),
            pad_ori: self.pad_ori.clone(),
            frame: self.frame,
            in_set: self.in_set,
            rel_ref: self.rel_ref,
            capture_pending: self.capture_pending,
            pad_times: self.pad_times,
            qps,
            qp_config: self.qp_config.clone(),
        })
    }

    /// Starts the contact set I_C with the pads in sensed contact; the pad poses in the box
    /// frame that the contact constraints hold are captured by the entry step's
    /// [`PostMode::update`], from the workspace at the same measured state (no kinematics of
    /// its own).
    pub fn enter(&mut self, s: &SensorReading, settings: &ControllerSettings) {
        for a in 0..2 {
            self.in_set[a] = settings.contact.in_contact(&s.pads[a]);
        }
        self.capture_pending = true;
    }

    /// The force task's normal-force target per pad (eq 3.81; `post.squeeze` unless a
    /// strategy sets another).
    pub fn set_squeeze(&mut self, squeeze: f64) {
        self.force.squeeze = squeeze;
    }

    /// The times at which the pads outside I_C sample their ante-impact references from the
    /// next [`PostMode::update`] on (`None`: the clock's).
    pub fn set_pad_reference_times(&mut self, t: Option<[f64; 2]>) {
        self.pad_times = t;
    }

    /// The contact set I_C (see [`PostMode::enter`]).
    pub fn contact_set(&self) -> [bool; 2] {
        self.in_set
    }

    /// The step's contact set and frame, and the tasks' per-step state and references (the
    /// extended ante-impact references of `refs` only for the pads outside I_C).
    pub fn update(
        &mut self,
        model: &Model,
        data: &Data,
        s: &SensorReading,
        r: &PostSample,
        refs: &References,
        settings: &ControllerSettings,
    ) {
        if std::mem::take(&mut self.capture_pending) {
            let inv = s.box_pose.inverse();
            for a in 0..2 {
                self.rel_ref[a] = inv.compose(&model.arms[a].pad_pose(&data.arms[a]));
            }
        }
        for a in 0..2 {
            if !self.in_set[a] && settings.contact.in_contact(&s.pads[a]) {
                self.in_set[a] = true;
                let pad = model.arms[a].pad_pose(&data.arms[a]);
                self.rel_ref[a] = s.box_pose.inverse().compose(&pad);
            }
        }
        for a in (0..2).filter(|&a| !self.in_set[a]) {
            let r = refs.ante_at(a, self.pad_times.map_or(s.t, |t| t[a]));
            self.pad_pos[a].reference = r.pos;
            self.pad_ori[a].reference = r.ori;
        }
        let layout = post_layout();
        let ctx = TaskContext {
            model,
            data,
            layout: &layout,
        };
        self.frame.update(
            &ctx,
            &s.box_pose,
            &s.box_linvel,
            &s.box_angvel,
            &self.rel_ref,
            settings.pad_side,
            settings.post.friction,
        );
        for a in 0..2 {
            self.dir[a].reference = r.dir[a];
            self.force.normals[a] = self.frame.pads[a].pose.r.column(2).into_owned();
            self.force.edges[a] = self.frame.pads[a].edges;
        }
        self.box_pos.reference = r.box_pos;
        self.box_pos.p = s.box_pose.p;
        self.box_pos.v = s.box_linvel;
        self.box_ori.reference = r.box_ori;
        self.box_ori.r = s.box_pose.r;
        self.box_ori.w = s.box_angvel;
    }

    /// Assembles and solves the QP: τ = M q̈ + h + Σ J_cᵀ f_c (eq 2.42), or gravity
    /// compensation when it failed. Writes the QP's box acceleration and normal forces to `bt`.
    pub fn solve(
        &mut self,
        model: &Model,
        data: &Data,
        settings: &ControllerSettings,
        timing: &mut StepTiming,
        bt: &mut BoxTelemetry,
    ) -> (TorqueCommand, QpReport) {
        let layout = post_layout();
        let ctx = TaskContext {
            model,
            data,
            layout: &layout,
        };
        // the direction tasks (optional), box tasks, force task, then the pad tasks of the pads
        // outside I_C
        let mut tasks: [&dyn Task; 9] = [&self.force; 9];
        let mut n = 0;
        if settings.use_direction_task {
            tasks[0] = &self.dir[0];
            tasks[1] = &self.dir[1];
            n = 2;
        }
        tasks[n] = &self.box_pos;
        tasks[n + 1] = &self.box_ori;
        tasks[n + 2] = &self.force;
        n += 3;
        for a in 0..2 {
            if !self.in_set[a] {
                tasks[n] = &self.pad_pos[a];
                tasks[n + 1] = &self.pad_ori[a];
                n += 2;
            }
        }
        let tasks = &tasks[..n];
        let cons = PostConstraints::new(&self.frame, settings);
        let cons = cons.list(self.in_set);
        let config = &self.qp_config;
        let idx = self.in_set[0] as usize + 2 * self.in_set[1] as usize;
        let qp = self.qps[idx].get_or_insert_with(|| {
            Qp::new(post_layout(), QpDims::of(tasks, &cons), config.clone())
        });
        qp.assemble(&ctx, tasks, &cons);
        timing.assemble_us += qp.last_assemble_us();
        let report = qp.solve();
        let mut ddq = [VecJ::zeros(); 2];
        let mut lambda = [0.0; N_LAMBDA];
        let ok = report.status.is_ok();
        if ok {
            let x = qp.solution();
            lambda.copy_from_slice(&x.as_slice()[LAMBDA_COL..N_POST]);
            for k in 0..6 {
                bt.qp_box_acc[k] = x[BOX_COL + k];
            }
            for (dd, c0) in ddq.iter_mut().zip(layout.arm_ddq) {
                for j in 0..NJ {
                    dd[j] = x[c0 + j];
                }
            }
        }
        let mut cmd = TorqueCommand::default();
        for (a, dd) in ddq.iter().enumerate() {
            let d = &data.arms[a];
            cmd.tau[a] = if ok {
                d.mass_matrix * dd + d.nle + self.frame.contact_torque(a, &lambda)
            } else {
                d.gravity
            };
            bt.qp_normal_force[a] = self.force.normal_force(a, &lambda);
        }
        (cmd, report)
    }

    /// The gains of arm a's pad position task: `Some` for a pad outside I_C (which keeps
    /// approaching on its extended ante-impact reference), `None` in I_C (no pad task).
    pub fn pad_position_gains(&self, a: usize) -> Option<crate::control::tasks::TaskGains> {
        (!self.in_set[a]).then_some(self.pad_pos[a].gains)
    }

    /// Arm a's pad reference in the post-impact mode: for a pad in I_C the pose the box
    /// reference implies through the held contact (pad pose in the box frame captured when it
    /// joined), else its extended ante-impact reference (set by [`PostMode::update`]).
    pub fn pad_reference(&self, a: usize, r: &PostSample) -> (R3Sample, So3Sample) {
        if !self.in_set[a] {
            return (self.pad_pos[a].reference, self.pad_ori[a].reference);
        }
        let rel = &self.rel_ref[a];
        let (rb, wb, dwb) = (r.box_ori.rot, r.box_ori.angvel, r.box_ori.angacc);
        let off = rb * rel.p;
        let pos = R3Sample {
            pos: r.box_pos.pos + off,
            vel: r.box_pos.vel + wb.cross(&off),
            acc: r.box_pos.acc + dwb.cross(&off) + wb.cross(&wb.cross(&off)),
        };
        let ori = So3Sample {
            rot: rb * rel.r,
            angvel: wb,
            angacc: dwb,
        };
        (pos, ori)
    }
}
