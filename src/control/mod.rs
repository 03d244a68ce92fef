//! The task-based reference-spreading controller (thesis sec 3.4).
//!
//! The controller reads a [`SensorReading`], updates its own [`Model`] at the sensed joint
//! state, builds the QP of its current [`Mode`] from task/constraint plug-ins
//! ([`tasks`]), solves it ([`qp`]) and returns joint torques τ = M q̈ + h (eq 2.29b). It never
//! touches the simulator.
//!
//! # Modes
//! - [`Mode::Ante`] (sec 3.4.2, eq 3.79): position, orientation and direction tasks of both
//!   arms on the extended ante-impact references, joint torque limits.
//! - [`Mode::Intermediate`] (sec 3.4.3), from the first detected impact until full surface
//!   contact on both pads: the ante-impact QP on the reference joint state (`open-loop`), on
//!   the measured q with the reference q̇ (`partial-open-loop`), or without feedback
//!   (`feedforward`, eq 3.80); it gives up after `intermediate_timeout`.
//! - [`Mode::Post`] (sec 3.4.4): the multi-robot QP of [`post`] (box as an unactuated robot,
//!   contact constraints, friction-cone weights, force task) on the post-impact references.
//!
//! The baselines [`Variant::NoRs`] (switch at the nominal τ whatever the contacts do) and
//! [`Variant::RsNoIntermediate`] (straight to post at the first impact) use the same QPs;
//! [`ControllerSettings::ante_only`] keeps the ante-impact mode throughout (the nominal run
//! that measures the impact).

/// Wall time of parts of one controller step (µs): the model updates (M, h, G, Jacobians,
/// J̇q̇; two in the open-loop intermediate mode) and the QP assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTiming {
    pub model_us: f64,
    pub assemble_us: f64,
}

/// `model.update` with its wall time added to `acc` (µs).
fn timed_update(model: &Model, data: &mut Data, q: &[VecJ; 2], dq: &[VecJ; 2], acc: &mut f64) {
    let start = std::time::Instant::now();
    model.update(data, q, dq);
    *acc += start.elapsed().as_secs_f64() * 1e6;
}

pub mod detect;
pub mod post;
pub mod qp;
pub mod tasks;

use crate::interface::PadContact;
use crate::interface::{SensorReading, TorqueCommand};
use crate::math::so3;
use crate::model::Pose;
use crate::model::{Data, Model, VecJ, LINK4, NJ, PAD_LINK};
use crate::scenario::Gains;
use crate::trajectory::reference::References;
use crate::trajectory::{R3Sample, S2Sample, So3Sample};
use detect::ContactCriteria;
use nalgebra::{Matrix3, Vector3};
use post::{
    post_layout, BoxDynamics, BoxOrientationTask, BoxPositionTask, ContactConstraint, ForceTask,
    LambdaNonNegative, PostFrame, PostSettings, PostTorqueLimits, LAMBDA_COL, N_LAMBDA, N_POST,
};
use qp::{Qp, QpConfig, QpReport, QpStatus};
use tasks::{
    Constraint, DirectionTask, OrientationTask, PositionTask, Task, TaskContext, TorqueLimits,
    VarLayout,
};

/// Controller mode (sec 3.4.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Ante,
    Intermediate,
    Post,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Ante => "ante",
            Mode::Intermediate => "intermediate",
            Mode::Post => "post",
        }
    }
}

/// Reference-spreading variants compared in the study. They differ only from the first impact
/// on (the intermediate and post-impact modes, sec 3.4.3–3.4.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Variant {
    /// Intermediate mode: the ante-impact QP on a reference joint state integrated from its own
    /// q̈ (sec 3.4.3, open loop).
    #[default]
    OpenLoop,
    /// Intermediate mode: the ante-impact QP on the measured q with the reference q̇.
    PartialOpenLoop,
    /// No reference spreading: references and QP switch from ante to post at the nominal τ,
    /// whatever the contacts do.
    NoRs,
    /// Reference spreading without an intermediate mode: straight to post at the first impact.
    RsNoIntermediate,
    /// Intermediate mode: the ante-impact QP on the measured state without the feedback terms
    /// (eq 3.80).
    Feedforward,
}

impl Variant {
    pub const ALL: [Variant; 5] = [
        Variant::OpenLoop,
        Variant::PartialOpenLoop,
        Variant::NoRs,
        Variant::RsNoIntermediate,
        Variant::Feedforward,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Variant::OpenLoop => "open-loop",
            Variant::PartialOpenLoop => "partial-open-loop",
            Variant::NoRs => "no-rs",
            Variant::RsNoIntermediate => "rs-no-intermediate",
            Variant::Feedforward => "feedforward",
        }
    }

    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.as_str() == s)
    }
}

/// Controller options.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Use the link-4 direction task (off: thesis Fig D.2).
    pub use_direction_task: bool,
    pub variant: Variant,
    /// Post-impact QP settings.
    pub post: PostSettings,
    /// Contact classification thresholds (impact and full-surface-contact detection).
    pub contact: ContactCriteria,
    /// Pad side (m) of the controller's contact model.
    pub pad_side: f64,
    /// Control period Δt (s).
    pub dt: f64,
    /// Nominal impact time τ (s): the `no-rs` switch time.
    pub tau: f64,
    /// End of the extended ante-impact reference (s): the intermediate mode gives up there.
    pub ante_tf: f64,
    /// Longest intermediate mode before giving up (s).
    pub intermediate_timeout: f64,
    /// Full surface contact must hold this many consecutive steps to end the intermediate mode.
    pub full_contact_steps: u32,
    /// Never leave the ante-impact mode (the nominal run that measures the impact).
    pub ante_only: bool,
    /// Fraction of the joint torque limits the QP may use.
    pub torque_limit_scale: f64,
    pub qp: QpConfig,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            use_direction_task: true,
            variant: Variant::OpenLoop,
            post: PostSettings::default(),
            contact: ContactCriteria::default(),
            pad_side: 0.20,
            dt: 1e-3,
            tau: 1.0,
            ante_tf: 1.33,
            intermediate_timeout: 0.2,
            full_contact_steps: 1,
            ante_only: false,
            torque_limit_scale: 1.0,
            qp: QpConfig::default(),
        }
    }
}

/// Actual and reference task quantities of one arm at the last step (for traces).
#[derive(Clone, Copy, Debug)]
pub struct ArmTelemetry {
    /// Pad-centre position and velocity (world).
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// world_from_pad and the pad's angular velocity.
    pub rot: Matrix3<f64>,
    pub angvel: Vector3<f64>,
    /// Link-4 direction vector and its velocity.
    pub dir: Vector3<f64>,
    pub dirvel: Vector3<f64>,
    pub ref_pos: R3Sample,
    pub ref_ori: So3Sample,
    pub ref_dir: S2Sample,
    /// ‖p − p_ref‖, ‖log(Rᵀ R_ref)‖, ‖u − u_ref‖.
    pub pos_err: f64,
    pub ori_err: f64,
    pub dir_err: f64,
}

impl Default for ArmTelemetry {
    fn default() -> Self {
        let z = Vector3::zeros();
        Self {
            pos: z,
            vel: z,
            rot: Matrix3::identity(),
            angvel: z,
            dir: z,
            dirvel: z,
            ref_pos: R3Sample {
                pos: z,
                vel: z,
                acc: z,
            },
            ref_ori: So3Sample {
                rot: Matrix3::identity(),
                angvel: z,
                angacc: z,
            },
            ref_dir: S2Sample {
                dir: z,
                dirvel: z,
                diracc: z,
            },
            pos_err: 0.0,
            ori_err: 0.0,
            dir_err: 0.0,
        }
    }
}

/// The ante-impact QP: its tasks, constraints and solver.
struct AnteStage {
    pos: [PositionTask; 2],
    ori: [OrientationTask; 2],
    dir: [DirectionTask; 2],
    torque: [TorqueLimits; 2],
    qp: Qp,
}

impl AnteStage {
    fn new(refs: &References, gains: &Gains, settings: &ControllerSettings) -> AnteStage {
        let r0 = [refs.ante_at(0, 0.0), refs.ante_at(1, 0.0)];
        let layout = VarLayout::joints_only();
        AnteStage {
            pos: [0, 1].map(|a| PositionTask {
                arm: a,
                gains: gains.position,
                reference: r0[a].pos,
            }),
            ori: [0, 1].map(|a| OrientationTask {
                arm: a,
                gains: gains.orientation,
                reference: r0[a].ori,
            }),
            dir: [0, 1].map(|a| DirectionTask {
                arm: a,
                gains: gains.direction,
                u_body: refs.u_body[a],
                reference: r0[a].dir,
            }),
            torque: [0, 1].map(|a| TorqueLimits {
                arm: a,
                scale: settings.torque_limit_scale,
            }),
            qp: Qp::new(layout, 0, 4 * NJ, 3, settings.qp.clone()),
        }
    }
}

/// The post-impact QP: tasks, constraints, per-step contact frame and solver.
struct PostStage {
    dir: [DirectionTask; 2],
    box_pos: BoxPositionTask,
    box_ori: BoxOrientationTask,
    force: ForceTask,
    frame: PostFrame,
    /// Pad poses in the box frame held by the contact constraints.
    rel_ref: [Pose; 2],
    qp: Qp,
}

impl PostStage {
    fn new(refs: &References, gains: &Gains, settings: &ControllerSettings) -> PostStage {
        let r = refs.post_at(0.0);
        PostStage {
            dir: [0, 1].map(|a| DirectionTask {
                arm: a,
                gains: gains.direction,
                u_body: refs.u_body[a],
                reference: r.dir[a],
            }),
            box_pos: BoxPositionTask {
                gains: settings.post.box_position,
                reference: r.box_pos,
                p: Vector3::zeros(),
                v: Vector3::zeros(),
            },
            box_ori: BoxOrientationTask {
                gains: settings.post.box_orientation,
                reference: r.box_ori,
                r: Matrix3::identity(),
                w: Vector3::zeros(),
            },
            force: ForceTask {
                weight: settings.post.force_weight,
                squeeze: settings.post.squeeze,
                normals: [Vector3::zeros(); 2],
                edges: [[[Vector3::zeros(); post::N_EDGES]; post::N_CORNERS]; 2],
            },
            frame: PostFrame::default(),
            rel_ref: [Pose::IDENTITY; 2],
            // equalities: box dynamics (6) + 2 contact constraints (12);
            // inequalities: 2 × 14 torque rows + 32 λ ≥ 0
            qp: Qp::new(post_layout(), 18, 4 * NJ + N_LAMBDA, 3, settings.qp.clone()),
        }
    }
}

/// Box quantities of the last post-impact step (for traces).
#[derive(Clone, Copy, Debug, Default)]
pub struct BoxTelemetry {
    pub active: bool,
    pub ref_pos: Option<R3Sample>,
    pub ref_ori: Option<So3Sample>,
    /// ‖p − p_ref‖ and ‖log(Rᵀ R_ref)‖ of the box.
    pub pos_err: f64,
    pub ori_err: f64,
    /// Normal force per pad commanded by the QP (N).
    pub qp_normal_force: [f64; 2],
    /// Box acceleration [a_c; ω̇] the QP planned (world).
    pub qp_box_acc: [f64; 6],
}

/// Mode switches of a run, as the controller saw them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModeEvents {
    /// Time the controller left the ante-impact mode (impact detected, or τ for `no-rs`).
    pub t_leave_ante: Option<f64>,
    /// Time it entered the post-impact mode.
    pub t_enter_post: Option<f64>,
    /// The intermediate mode timed out without full surface contact.
    pub gave_up: bool,
}

/// The controller (owns its model workspace, references, mode, intermediate reference joint
/// state and QPs).
pub struct Controller {
    model: Model,
    data: Data,
    /// Workspace at the intermediate mode's reference joint state.
    data_ref: Data,
    refs: References,
    gains: Gains,
    settings: ControllerSettings,
    mode: Mode,
    ante: AnteStage,
    post: PostStage,
    /// Reference joint state of the intermediate mode (integrated from its own q̈).
    q_ref: [VecJ; 2],
    dq_ref: [VecJ; 2],
    /// The previous sensor reading's joint state (the state before a detected impact).
    prev_q: [VecJ; 2],
    prev_dq: [VecJ; 2],
    full_count: u32,
    events: ModeEvents,
    report: QpReport,
    timing: StepTiming,
    telemetry: [ArmTelemetry; 2],
    box_telemetry: BoxTelemetry,
    ddq: [VecJ; 2],
}

impl Controller {
    pub fn new(
        model: Model,
        references: References,
        gains: &Gains,
        settings: ControllerSettings,
    ) -> Controller {
        let ante = AnteStage::new(&references, gains, &settings);
        let post = PostStage::new(&references, gains, &settings);
        Controller {
            data: model.data(),
            data_ref: model.data(),
            model,
            refs: references,
            gains: gains.clone(),
            mode: Mode::Ante,
            settings,
            ante,
            post,
            q_ref: [VecJ::zeros(); 2],
            dq_ref: [VecJ::zeros(); 2],
            prev_q: [VecJ::zeros(); 2],
            prev_dq: [VecJ::zeros(); 2],
            full_count: 0,
            events: ModeEvents::default(),
            report: QpReport::default(),
            timing: StepTiming::default(),
            telemetry: [ArmTelemetry::default(); 2],
            box_telemetry: BoxTelemetry::default(),
            ddq: [VecJ::zeros(); 2],
        }
    }

    fn in_contact(&self, c: &PadContact) -> bool {
        self.settings.contact.in_contact(c)
    }

    /// Mode switching (sec 3.4.1) from the sensor reading only.
    fn switch_modes(&mut self, s: &SensorReading) {
        let st = &self.settings;
        let any_contact = self.in_contact(&s.pads[0]) || self.in_contact(&s.pads[1]);
        match self.mode {
            Mode::Ante => {
                if st.ante_only {
                    return;
                }
                let leave = match st.variant {
                    Variant::NoRs => s.t >= st.tau - 0.5 * st.dt,
                    _ => any_contact,
                };
                if leave {
                    self.events.t_leave_ante = Some(s.t);
                    match st.variant {
                        Variant::NoRs | Variant::RsNoIntermediate => self.enter_post(s),
                        _ => {
                            self.mode = Mode::Intermediate;
                            // the state before the impact: the previous reading
                            self.q_ref = self.prev_q;
                            self.dq_ref = self.prev_dq;
                            self.full_count = 0;
                        }
                    }
                }
            }
            Mode::Intermediate => {
                let full = (0..2).all(|a| st.contact.full_contact(&s.pads[a], st.pad_side));
                self.full_count = if full { self.full_count + 1 } else { 0 };
                if self.full_count >= st.full_contact_steps {
                    self.enter_post(s);
                } else {
                    let t0 = self.events.t_leave_ante.unwrap_or(s.t);
                    if s.t - t0 > st.intermediate_timeout || s.t > st.ante_tf {
                        self.events.gave_up = true;
                    }
                }
            }
            Mode::Post => {}
        }
    }

    fn enter_post(&mut self, s: &SensorReading) {
        self.mode = Mode::Post;
        self.events.t_enter_post = Some(s.t);
        let inv = s.box_pose.inverse();
        for a in 0..2 {
            let mut d = crate::model::ArmData::default();
            self.model.arms[a].forward_kinematics(&mut d, &s.q[a]);
            self.post.rel_ref[a] = inv.compose(&self.model.arms[a].pad_pose(&d));
        }
    }

    /// The model workspace at the measured joint state (timed).
    fn update_measured(&mut self, s: &SensorReading) {
        timed_update(
            &self.model,
            &mut self.data,
            &s.q,
            &s.dq,
            &mut self.timing.model_us,
        );
    }

    /// One control step: sensor reading in, joint torques out.
    pub fn step(&mut self, s: &SensorReading) -> TorqueCommand {
        self.timing = StepTiming::default();
        self.switch_modes(s);
        let cmd = match self.mode {
            Mode::Ante => {
                self.update_measured(s);
                self.ante_step(s.t, false, true)
            }
            Mode::Intermediate => self.intermediate_step(s),
            Mode::Post => {
                self.update_measured(s);
                self.post_step(s)
            }
        };
        self.prev_q = s.q;
        self.prev_dq = s.dq;
        cmd
    }

    /// The intermediate mode (sec 3.4.3): the ante-impact QP on the reference joint state
    /// (`open-loop`), on the measured q with the reference q̇ (`partial-open-loop`), or on the
    /// measured state without the feedback terms (`feedforward`, eq 3.80).
    fn intermediate_step(&mut self, s: &SensorReading) -> TorqueCommand {
        match self.settings.variant {
            Variant::Feedforward => {
                self.update_measured(s);
                self.ante_step(s.t, false, false)
            }
            v => {
                let q = if v == Variant::PartialOpenLoop {
                    s.q
                } else {
                    self.q_ref
                };
                timed_update(
                    &self.model,
                    &mut self.data_ref,
                    &q,
                    &self.dq_ref,
                    &mut self.timing.model_us,
                );
                let cmd = self.ante_step(s.t, true, true);
                // integrate the reference joint state from its own q̈ (semi-implicit Euler)
                let dt = self.settings.dt;
                for a in 0..2 {
                    self.dq_ref[a] += self.ddq[a] * dt;
                    self.q_ref[a] += self.dq_ref[a] * dt;
                }
                // telemetry shows the measured arm
                self.update_measured(s);
                self.update_telemetry();
                cmd
            }
        }
    }

    /// The ante-impact QP (eq 3.79) on `data` (or `data_ref`); `feedback` false drops the PD
    /// terms of every task (eq 3.80).
    fn ante_step(&mut self, t: f64, use_ref_state: bool, feedback: bool) -> TorqueCommand {
        let st = &mut self.ante;
        let g = &self.gains;
        let strip = |x: crate::scenario::TaskGains| {
            if feedback {
                x
            } else {
                crate::scenario::TaskGains {
                    kp: 0.0,
                    kd: 0.0,
                    weight: x.weight,
                }
            }
        };
        for a in 0..2 {
            let r = self.refs.ante_at(a, t);
            st.pos[a].reference = r.pos;
            st.ori[a].reference = r.ori;
            st.dir[a].reference = r.dir;
            st.pos[a].gains = strip(g.position);
            st.ori[a].gains = strip(g.orientation);
            st.dir[a].gains = strip(g.direction);
        }
        let data = if use_ref_state {
            &self.data_ref
        } else {
            &self.data
        };
        let layout = *st.qp.layout();
        let ctx = TaskContext {
            model: &self.model,
            data,
            layout: &layout,
        };
        let [p0, p1] = &st.pos;
        let [o0, o1] = &st.ori;
        let [d0, d1] = &st.dir;
        let all: [&dyn Task; 6] = [p0, o0, d0, p1, o1, d1];
        let tasks: &[&dyn Task] = if self.settings.use_direction_task {
            &all
        } else {
            &[p0, o0, p1, o1]
        };
        let [t0, t1] = &st.torque;
        let cons: [&dyn Constraint; 2] = [t0, t1];
        st.qp.assemble(&ctx, tasks, &cons);
        self.timing.assemble_us += st.qp.last_assemble_us();
        self.report = st.qp.solve();
        let mut cmd = TorqueCommand::default();
        for a in 0..2 {
            let d = &data.arms[a];
            if self.report.status.is_ok() {
                let x = st.qp.solution();
                let c0 = layout.arm_ddq[a];
                for j in 0..NJ {
                    self.ddq[a][j] = x[c0 + j];
                }
                cmd.tau[a] = d.mass_matrix * self.ddq[a] + d.nle;
            } else {
                self.ddq[a].fill(0.0);
                cmd.tau[a] = d.gravity;
            }
        }
        if !use_ref_state {
            self.update_telemetry();
        }
        self.box_telemetry.active = false;
        cmd
    }

    /// The post-impact multi-robot QP (eq 2.54 with the cost of eq 3.82).
    fn post_step(&mut self, s: &SensorReading) -> TorqueCommand {
        let layout = post_layout();
        let st = &mut self.post;
        let r = self.refs.post_at(s.t);
        {
            let ctx = TaskContext {
                model: &self.model,
                data: &self.data,
                layout: &layout,
            };
            st.frame.update(
                &ctx,
                &s.box_pose,
                &s.box_linvel,
                &s.box_angvel,
                &st.rel_ref,
                self.settings.pad_side,
                self.settings.post.friction,
            );
        }
        for a in 0..2 {
            st.dir[a].reference = r.dir[a];
            st.force.normals[a] = st.frame.pads[a].pose.r.column(2).into_owned();
            st.force.edges[a] = st.frame.pads[a].edges;
        }
        st.box_pos.reference = r.box_pos;
        st.box_pos.p = s.box_pose.p;
        st.box_pos.v = s.box_linvel;
        st.box_ori.reference = r.box_ori;
        st.box_ori.r = s.box_pose.r;
        st.box_ori.w = s.box_angvel;
        let ctx = TaskContext {
            model: &self.model,
            data: &self.data,
            layout: &layout,
        };
        let tasks: [&dyn Task; 5] = [&st.dir[0], &st.dir[1], &st.box_pos, &st.box_ori, &st.force];
        let tasks: &[&dyn Task] = if self.settings.use_direction_task {
            &tasks
        } else {
            &tasks[2..]
        };
        let dyn_c = BoxDynamics { frame: &st.frame };
        let dt = self
            .settings
            .post
            .contact_time_constant
            .unwrap_or(self.settings.dt);
        let k = self.settings.post.contact_err_gain;
        let c0 = ContactConstraint {
            arm: 0,
            frame: &st.frame,
            dt,
            err_gain: k,
        };
        let c1 = ContactConstraint {
            arm: 1,
            frame: &st.frame,
            dt,
            err_gain: k,
        };
        let scale = self.settings.torque_limit_scale;
        let l0 = PostTorqueLimits {
            arm: 0,
            frame: &st.frame,
            scale,
        };
        let l1 = PostTorqueLimits {
            arm: 1,
            frame: &st.frame,
            scale,
        };
        let cons: [&dyn Constraint; 6] = [&dyn_c, &c0, &c1, &l0, &l1, &LambdaNonNegative];
        st.qp.assemble(&ctx, tasks, &cons);
        self.timing.assemble_us += st.qp.last_assemble_us();
        self.report = st.qp.solve();
        let mut cmd = TorqueCommand::default();
        let mut lambda = [0.0; N_LAMBDA];
        let ok = self.report.status.is_ok();
        if ok {
            let x = st.qp.solution();
            lambda.copy_from_slice(&x.as_slice()[LAMBDA_COL..N_POST]);
            for k in 0..6 {
                self.box_telemetry.qp_box_acc[k] = x[post::BOX_COL + k];
            }
            for a in 0..2 {
                for j in 0..NJ {
                    self.ddq[a][j] = x[layout.arm_ddq[a] + j];
                }
            }
        }
        for a in 0..2 {
            let d = &self.data.arms[a];
            if ok {
                cmd.tau[a] =
                    d.mass_matrix * self.ddq[a] + d.nle + st.frame.contact_torque(a, &lambda);
            } else {
                self.ddq[a].fill(0.0);
                cmd.tau[a] = d.gravity;
            }
            let mut fnorm = 0.0;
            for c in 0..post::N_CORNERS {
                for e in 0..post::N_EDGES {
                    fnorm += st.force.normals[a].dot(&st.frame.pads[a].edges[c][e])
                        * lambda[(a * post::N_CORNERS + c) * post::N_EDGES + e];
                }
            }
            self.box_telemetry.qp_normal_force[a] = fnorm;
        }
        self.update_telemetry();
        for a in 0..2 {
            // in the post-impact mode a pad's reference is the pose the box reference implies
            // through the held contact (pad pose in the box frame captured at the switch)
            let rel = &self.post.rel_ref[a];
            let (rb, wb, dwb) = (r.box_ori.rot, r.box_ori.angvel, r.box_ori.angacc);
            let off = rb * rel.p;
            let tm = &mut self.telemetry[a];
            tm.ref_pos = R3Sample {
                pos: r.box_pos.pos + off,
                vel: r.box_pos.vel + wb.cross(&off),
                acc: r.box_pos.acc + dwb.cross(&off) + wb.cross(&wb.cross(&off)),
            };
            tm.ref_ori = So3Sample {
                rot: rb * rel.r,
                angvel: wb,
                angacc: dwb,
            };
            tm.ref_dir = r.dir[a];
            tm.pos_err = (tm.pos - tm.ref_pos.pos).norm();
            tm.ori_err = so3::log(&(tm.rot.transpose() * tm.ref_ori.rot)).norm();
            tm.dir_err = (tm.dir - r.dir[a].dir).norm();
        }
        let bt = &mut self.box_telemetry;
        bt.active = true;
        bt.ref_pos = Some(r.box_pos);
        bt.ref_ori = Some(r.box_ori);
        bt.pos_err = (s.box_pose.p - r.box_pos.pos).norm();
        bt.ori_err = so3::log(&(s.box_pose.r.transpose() * r.box_ori.rot)).norm();
        cmd
    }

    fn update_telemetry(&mut self) {
        let st = &self.ante;
        for a in 0..2 {
            let arm = &self.model.arms[a];
            let d = &self.data.arms[a];
            let pad = arm.pad_pose(d);
            let v = arm.point_velocity(d, PAD_LINK, &pad.p);
            let u = d.o_m[LINK4].r * self.refs.u_body[a];
            let tm = &mut self.telemetry[a];
            tm.pos = pad.p;
            tm.vel = Vector3::new(v[0], v[1], v[2]);
            tm.rot = pad.r;
            tm.angvel = Vector3::new(v[3], v[4], v[5]);
            tm.dir = u;
            tm.dirvel = d.omega[LINK4].cross(&u);
            tm.ref_pos = st.pos[a].reference;
            tm.ref_ori = st.ori[a].reference;
            tm.ref_dir = st.dir[a].reference;
            tm.pos_err = (tm.pos - tm.ref_pos.pos).norm();
            tm.ori_err = so3::log(&(pad.r.transpose() * tm.ref_ori.rot)).norm();
            tm.dir_err = (u - tm.ref_dir.dir).norm();
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn events(&self) -> ModeEvents {
        self.events
    }

    /// Whether the controller gave up (intermediate mode timed out): the run ends.
    pub fn gave_up(&self) -> bool {
        self.events.gave_up
    }

    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// Switches the direction task on or off from the next step on.
    pub fn set_direction_task(&mut self, on: bool) {
        self.settings.use_direction_task = on;
    }

    /// Report of the last QP solve.
    pub fn last_qp(&self) -> QpReport {
        self.report
    }

    pub fn last_qp_status(&self) -> QpStatus {
        self.report.status
    }

    /// Inequality rows the last exact (fast-path) solve held active.
    pub fn last_qp_active_constraints(&self) -> usize {
        self.report.active_constraints as usize
    }

    pub fn last_qp_iterations(&self) -> u32 {
        self.report.iterations
    }

    pub fn last_qp_solve_us(&self) -> f64 {
        self.report.solve_us
    }

    /// Wall time of the last step's model updates and QP assembly (for the benches).
    pub fn last_step_timing(&self) -> StepTiming {
        self.timing
    }

    /// Task quantities of the last step, per arm.
    pub fn telemetry(&self) -> &[ArmTelemetry; 2] {
        &self.telemetry
    }

    /// Box task quantities of the last step (post-impact mode).
    pub fn box_telemetry(&self) -> &BoxTelemetry {
        &self.box_telemetry
    }

    /// Joint accelerations chosen by the last QP (zero after a failure).
    pub fn last_ddq(&self) -> &[VecJ; 2] {
        &self.ddq
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn references(&self) -> &References {
        &self.refs
    }
}
