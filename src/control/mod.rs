//! The task-based reference-spreading controller (thesis sec 3.4).
//!
//! The controller reads a [`SensorReading`], updates its own [`Model`] at the sensed joint
//! state, builds the QP of its current [`Mode`] from task/constraint plug-ins
//! ([`tasks`]), solves it ([`qp`]) and returns joint torques τ = M q̈ + h (eq 2.29b). It never
//! touches the simulator.
//!
//! # Modes
//! Only the ante-impact mode (sec 3.4.2: position, orientation and direction tasks of both
//! arms, eq 3.79, joint torque limits) is implemented. [`Mode::Intermediate`] and
//! [`Mode::Post`] exist so that the impact-detection/mode-switch logic and their QPs (a later
//! issue) slot in as further arms of the `match` in [`Controller::step`]; until then the
//! controller never leaves [`Mode::Ante`], and a controller constructed with
//! [`ControllerSettings::initial_mode`] ≠ `Ante` runs the ante-impact mode (and reports
//! `Ante`). The reference-spreading [`Variant`]s only differ after an impact, so they have no
//! effect yet.

pub mod qp;
pub mod tasks;

use crate::interface::{SensorReading, TorqueCommand};
use crate::math::so3;
use crate::model::{Data, Model, VecJ, LINK4, NJ, PAD_LINK};
use crate::scenario::Gains;
use crate::trajectory::reference::References;
use crate::trajectory::{R3Sample, S2Sample, So3Sample};
use nalgebra::{Matrix3, Vector3};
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

/// Reference-spreading variants compared in the study. They differ only in the intermediate
/// and post-impact modes (not implemented yet: all behave identically for now).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Variant {
    /// Intermediate mode: open-loop feedforward of the post-impact reference (thesis default).
    #[default]
    OpenLoop,
    PartialOpenLoop,
    /// No reference spreading: track the ante reference through the impact.
    NoRs,
    /// Reference spreading without an intermediate mode.
    RsNoIntermediate,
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
    /// Mode to start in (see the module documentation: only `Ante` is implemented).
    pub initial_mode: Mode,
    /// Fraction of the joint torque limits the QP may use.
    pub torque_limit_scale: f64,
    pub qp: QpConfig,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            use_direction_task: true,
            variant: Variant::OpenLoop,
            initial_mode: Mode::Ante,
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

/// The controller (owns its model workspace, references, mode and QPs).
pub struct Controller {
    model: Model,
    data: Data,
    refs: References,
    settings: ControllerSettings,
    mode: Mode,
    ante: AnteStage,
    report: QpReport,
    telemetry: [ArmTelemetry; 2],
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
        Controller {
            data: model.data(),
            model,
            refs: references,
            // only the ante-impact mode exists so far (module documentation)
            mode: Mode::Ante,
            settings,
            ante,
            report: QpReport::default(),
            telemetry: [ArmTelemetry::default(); 2],
            ddq: [VecJ::zeros(); 2],
        }
    }

    /// One control step: sensor reading in, joint torques out.
    pub fn step(&mut self, s: &SensorReading) -> TorqueCommand {
        self.model.update(&mut self.data, &s.q, &s.dq);
        match self.mode {
            // Intermediate/Post: the later issue adds their stages here.
            Mode::Ante | Mode::Intermediate | Mode::Post => self.ante_step(s.t),
        }
    }

    fn ante_step(&mut self, t: f64) -> TorqueCommand {
        let st = &mut self.ante;
        for a in 0..2 {
            let r = self.refs.ante_at(a, t);
            st.pos[a].reference = r.pos;
            st.ori[a].reference = r.ori;
            st.dir[a].reference = r.dir;
        }
        let layout = *st.qp.layout();
        let ctx = TaskContext {
            model: &self.model,
            data: &self.data,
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
        self.report = st.qp.solve();
        let mut cmd = TorqueCommand::default();
        for a in 0..2 {
            let d = &self.data.arms[a];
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
        self.update_telemetry();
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

    pub fn last_qp_iterations(&self) -> u32 {
        self.report.iterations
    }

    pub fn last_qp_solve_us(&self) -> f64 {
        self.report.solve_us
    }

    /// Task quantities of the last step, per arm.
    pub fn telemetry(&self) -> &[ArmTelemetry; 2] {
        &self.telemetry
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
