//! The task-based reference-spreading controller (thesis sec 3.4).
//!
//! The controller reads a [`SensorReading`], updates its own [`Model`] at the sensed joint
//! state, builds the QP of its current [`Mode`] from task/constraint plug-ins
//! ([`tasks`]), solves it ([`qp`]) and returns joint torques τ = M q̈ + h (eq 2.29b). It never
//! touches the simulator.
//!
//! # Modes
//! Each mode is a state in [`modes`] that owns its tasks and QP; [`Controller::step`] returns
//! one [`StepOutput`] (torques, mode, QP report, timing).
//! - [`Mode::Ante`] (sec 3.4.2, eq 3.79; [`modes::ante`]): position, orientation and direction
//!   tasks of both arms on the extended ante-impact references, joint torque limits.
//! - [`Mode::Intermediate`] (sec 3.4.3; [`modes::intermediate`]), from the first detected impact until full surface
//!   contact on both pads: the ante-impact QP on the reference joint state (`open-loop`), on
//!   the measured q with the reference q̇ (`partial-open-loop`), or without feedback
//!   (`feedforward`, eq 3.80). After `intermediate_timeout` without full contact it enters the
//!   post-impact mode with the sensed contact set (`post_after_timeout`) or gives up (the thesis).
//! - [`Mode::Post`] (sec 3.4.4; [`modes::post`]): the multi-robot QP of [`post_tasks`] (box as an unactuated robot,
//!   contact constraints, friction-cone weights, force task) on the post-impact references; its
//!   command is blended in over `post_blend` at the entry and when a pad joins the contact set.
//!
//! The controllers (the rows of the controller registry, [`registry`]) differ in their
//! [`SwitchPolicy`] and in their [`strategies::ControllerStrategy`] (the intermediate or
//! interim mode's command, the post-impact references); the thesis's three differ in their
//! [`IntermediateSource`].
//! The baselines [`Variant::NoRs`] (switch at the nominal τ whatever the contacts do) and
//! [`Variant::RsNoIntermediate`] (straight to post at the first impact) use the same QPs;
//! [`ControllerSettings::ante_only`] keeps the ante-impact mode throughout (the nominal run
//! that measures the impact).

pub mod detect;
pub mod modes;
pub mod post_tasks;
pub mod qp;
pub mod registry;
pub mod settings;
pub mod strategies;
pub mod tasks;
pub mod telemetry;

pub use modes::ante::Feedback;
pub use modes::StepTiming;
pub use registry::{
    AnteFamily, ControllerEntry, IntermediateSource, SwitchPolicy, UnknownVariant, Variant,
    CONTROLLERS,
};
pub use settings::{Gains, PostSettings, Timing};
pub use strategies::ControllerStrategy;
pub use tasks::TaskGains;
pub use telemetry::{ArmTelemetry, BoxTelemetry, FeedbackTelemetry, TaskFeedback};

use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{Data, Model, VecJ};
use crate::trajectory::reference::References;
use detect::ContactCriteria;
use modes::ante::AnteMode;
use modes::intermediate::IntermediateMode;
use modes::post::PostMode;
use modes::timed_model;
use qp::{QpConfig, QpReport};

/// A controller's options: its variant (the registry row) and the settings of [`settings`].
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    pub variant: Variant,
    /// Use the link-4 direction task (off: thesis Fig D.2).
    pub use_direction_task: bool,
    /// The control period Δt, the nominal impact time τ (the `no-rs` switch time), the end of
    /// the extended ante-impact reference (where the intermediate mode gives up) and the
    /// mode-switch knobs (`intermediate_timeout`, `post_after_timeout`, `post_blend`,
    /// `contact_velocity_tc`).
    pub timing: Timing,
    /// Task gains and weights (table 4.3).
    pub gains: Gains,
    /// Post-impact QP settings.
    pub post: PostSettings,
    /// Contact classification thresholds (impact and full-surface-contact detection).
    pub contact: ContactCriteria,
    /// Pad side (m) of the controller's contact model.
    pub pad_side: f64,
    /// Full surface contact must hold this many consecutive steps to end the intermediate mode.
    pub full_contact_steps: u32,
    /// Never leave the ante-impact mode (the nominal run that measures the impact).
    pub ante_only: bool,
    /// Fraction of the joint torque limits the QP may use.
    pub torque_limit_scale: f64,
    pub qp: QpConfig,
}

impl ControllerSettings {
    /// A variant's settings with this timing and these gains, for pads of side `pad_side` and
    /// the friction coefficient `friction` (the scene's); everything else at its default.
    pub fn new(
        variant: Variant,
        timing: Timing,
        gains: Gains,
        pad_side: f64,
        friction: f64,
    ) -> Self {
        ControllerSettings {
            variant,
            use_direction_task: true,
            timing,
            gains,
            post: PostSettings::with_friction(friction),
            contact: ContactCriteria::default(),
            pad_side,
            full_contact_steps: 1,
            ante_only: false,
            torque_limit_scale: 1.0,
            qp: QpConfig::default(),
        }
    }
}

/// Controller mode (sec 3.4.1), written to the trace's `mode` column by [`Mode::as_str`] and
/// read back by [`FromStr`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    #[default]
    Ante,
    Intermediate,
    Post,
}

impl Mode {
    /// The modes in the order a run passes through them.
    pub const ALL: [Mode; 3] = [Mode::Ante, Mode::Intermediate, Mode::Post];

    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Ante => "ante",
            Mode::Intermediate => "intermediate",
            Mode::Post => "post",
        }
    }

    /// Position in [`Mode::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// A name that is not one of [`Mode::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller mode `{0}`: expected one of ante, intermediate, post")]
pub struct UnknownMode(pub String);

impl std::str::FromStr for Mode {
    type Err = UnknownMode;
    fn from_str(s: &str) -> Result<Mode, UnknownMode> {
        Mode::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| UnknownMode(s.to_string()))
    }
}

/// (1 − α) `from` + α `to`, per joint: the torque blend of the post-impact mode.
pub fn blended(from: &TorqueCommand, to: &TorqueCommand, alpha: f64) -> TorqueCommand {
    TorqueCommand {
        tau: [0, 1].map(|a| from.tau[a] + (to.tau[a] - from.tau[a]) * alpha),
    }
}

/// Mode switches of a run, as the controller saw them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModeEvents {
    /// Time the controller left the ante-impact mode (impact detected, or τ for `no-rs`).
    pub t_leave_ante: Option<f64>,
    /// Time it entered the post-impact mode.
    pub t_enter_post: Option<f64>,
    /// The intermediate mode timed out without full surface contact and the run gives up.
    pub gave_up: bool,
    /// The intermediate mode timed out and the controller entered the post-impact mode
    /// (`post_after_timeout`).
    pub timed_out: bool,
}

/// What one control step produced.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepOutput {
    /// The joint torques to apply.
    pub command: TorqueCommand,
    /// The mode the step ran in.
    pub mode: Mode,
    /// Status, iterations and wall time of the step's QP solve.
    pub qp: QpReport,
    /// Wall time of the step's model updates and QP assembly.
    pub timing: StepTiming,
}

/// Per-arm and box telemetry of the last step.
#[derive(Clone, Copy, Debug, Default)]
struct Telemetry {
    arms: [ArmTelemetry; 2],
    boxt: BoxTelemetry,
    feedback: FeedbackTelemetry,
}

/// The controller: its model and workspace at the measured state, references, settings, and
/// one state per mode ([`modes`]) that owns its tasks and QP; the shell every controller of
/// the registry shares, with the row's switch policy and strategy.
pub struct Controller {
    model: Model,
    /// Workspace at the measured joint state.
    data: Data,
    refs: References,
    settings: ControllerSettings,
    mode: Mode,
    ante: AnteMode,
    intermediate: IntermediateMode,
    post: PostMode,
    /// The previous sensor reading's joint state (the state before a detected impact).
    prev: ([VecJ; 2], [VecJ; 2]),
    events: ModeEvents,
    telemetry: Telemetry,
    /// The last command sent.
    last: TorqueCommand,
    /// The running torque blend: its start time and the command it starts from (the last
    /// command before the post-impact entry, or before a pad joined the contact set I_C).
    blend: Option<(f64, TorqueCommand)>,
    /// When the controller leaves the ante-impact mode (its registry row's).
    policy: SwitchPolicy,
    /// Its row's ante-impact family.
    family: AnteFamily,
    /// What it does from the first impact on (taken out while it runs a step: `None` only
    /// then).
    strategy: Option<Box<dyn ControllerStrategy>>,
    /// Whether the last step measured the arms ([`Controller::measure_arms`]) at the reading
    /// it acted on (`prev`).
    measured: bool,
}

impl Controller {
    /// The controller of `settings.variant`'s registry row.
    pub fn new(model: Model, references: References, settings: ControllerSettings) -> Controller {
        let entry = settings.variant.entry();
        Controller::with_entry(model, references, settings, entry)
    }

    /// The controller of a registry row (a row of [`CONTROLLERS`], or one built elsewhere,
    /// e.g. a test's example controller); `settings.variant` only labels its runs.
    pub fn with_entry(
        model: Model,
        references: References,
        settings: ControllerSettings,
        entry: &ControllerEntry,
    ) -> Controller {
        let ante = AnteMode::new(
            &references,
            &settings.gains,
            settings.torque_limit_scale,
            &settings.qp,
        );
        let post = PostMode::new(&references, &settings);
        Controller {
            data: model.data(),
            intermediate: IntermediateMode::new(&model),
            model,
            refs: references,
            mode: Mode::Ante,
            settings,
            ante,
            post,
            prev: ([VecJ::zeros(); 2], [VecJ::zeros(); 2]),
            events: ModeEvents::default(),
            telemetry: Telemetry::default(),
            last: TorqueCommand::default(),
            blend: None,
            policy: entry.switch,
            family: entry.ante,
            strategy: Some((entry.build)()),
            measured: false,
        }
    }

    /// This controller, still in the ante-impact mode, as the controller of another registry
    /// row of its ante-impact family would be at the same point (labelled `variant`): the same
    /// state, that row's switch policy and a new strategy of that row. Exact because up to the
    /// first switch the rows of one family command the same from the same readings, and a
    /// strategy that is [`ControllerStrategy::ante_stateless`] has no state of its own by then.
    /// `None` when that does not hold (another family, a strategy with ante-impact state, the
    /// ante-impact mode already left) or when a QP holds a Clarabel solver (its state is not
    /// copied).
    pub fn fork(&self, entry: &ControllerEntry, variant: Variant) -> Option<Controller> {
        let strategy = (entry.build)();
        let stateless = |s: &dyn ControllerStrategy| s.ante_stateless();
        if self.mode != Mode::Ante
            || self.events.t_leave_ante.is_some()
            || entry.ante != self.family
            || !self.strategy.as_deref().is_some_and(stateless)
            || !strategy.ante_stateless()
        {
            return None;
        }
        let mut settings = self.settings.clone();
        settings.variant = variant;
        Some(Controller {
            model: self.model.clone(),
            data: self.data.clone(),
            refs: self.refs.clone(),
            settings,
            mode: self.mode,
            ante: self.ante.try_clone()?,
            intermediate: self.intermediate.clone(),
            post: self.post.try_clone()?,
            prev: self.prev,
            events: self.events,
            telemetry: self.telemetry,
            last: self.last,
            blend: self.blend,
            policy: entry.switch,
            family: entry.ante,
            strategy: Some(strategy),
            measured: self.measured,
        })
    }

    /// Whether the controller would leave the ante-impact mode at the reading `s` under the
    /// switch policy `policy` (the first test of [`Controller::step`] in that mode).
    pub fn leaves_ante(&self, policy: SwitchPolicy, s: &SensorReading) -> bool {
        let st = &self.settings;
        if st.ante_only {
            return false;
        }
        match policy {
            SwitchPolicy::AtNominalTau => s.t >= st.timing.tau - 0.5 * st.timing.control_period,
            SwitchPolicy::AtFirstImpact | SwitchPolicy::ViaIntermediate => {
                st.contact.in_contact(&s.pads[0]) || st.contact.in_contact(&s.pads[1])
            }
        }
    }

    /// Whether the controller passes through an intermediate (interim) mode.
    pub fn has_intermediate_mode(&self) -> bool {
        self.policy == SwitchPolicy::ViaIntermediate
    }

    /// Mode switching (sec 3.4.1) from the sensor reading only.
    fn switch_modes(&mut self, s: &SensorReading) {
        let st = &self.settings;
        let t = &st.timing;
        match self.mode {
            Mode::Ante => {
                let policy = self.policy;
                let leave = self.leaves_ante(policy, s);
                if leave {
                    self.events.t_leave_ante = Some(s.t);
                    match policy {
                        SwitchPolicy::AtNominalTau | SwitchPolicy::AtFirstImpact => {
                            self.enter_post(s)
                        }
                        SwitchPolicy::ViaIntermediate => {
                            self.mode = Mode::Intermediate;
                            // the state before the impact: the previous reading
                            self.intermediate.enter(self.prev.0, self.prev.1);
                        }
                    }
                }
            }
            Mode::Intermediate => {
                let full = (0..2).all(|a| st.contact.full_contact(&s.pads[a], st.pad_side));
                if self
                    .intermediate
                    .full_contact_held(full, st.full_contact_steps)
                {
                    self.enter_post(s);
                } else {
                    let t0 = self.events.t_leave_ante.unwrap_or(s.t);
                    if s.t - t0 > t.intermediate_timeout || s.t > t.ante_tf {
                        if t.post_after_timeout {
                            self.events.timed_out = true;
                            self.enter_post(s);
                        } else {
                            self.events.gave_up = true;
                        }
                    }
                }
            }
            Mode::Post => {}
        }
    }

    fn enter_post(&mut self, s: &SensorReading) {
        self.blend = Some((s.t, self.last));
        self.mode = Mode::Post;
        self.events.t_enter_post = Some(s.t);
        self.post.enter(s, &self.settings);
    }

    /// The model workspace at the measured joint state (timed).
    fn update_measured(&mut self, s: &SensorReading, timing: &mut StepTiming) {
        timed_model(timing, || self.model.update(&mut self.data, &s.q, &s.dq));
    }

    /// The kinematics (FK, velocities) of the workspace at the measured joint state (timed):
    /// for the telemetry of a step whose QP ran on another state. M, h and G keep older values
    /// until the next [`Controller::update_measured`], which every mode runs before it reads
    /// them.
    fn measure_kinematics(&mut self, s: &SensorReading, timing: &mut StepTiming) {
        timed_model(timing, || {
            self.model.update_kinematics(&mut self.data, &s.q, &s.dq)
        });
    }

    /// One control step: sensor reading in, joint torques (and what the step did) out.
    pub fn step(&mut self, s: &SensorReading) -> StepOutput {
        let mut timing = StepTiming::default();
        self.measured = false;
        self.switch_modes(s);
        let (mut command, qp) = match self.mode {
            Mode::Ante => {
                let mut strategy = self.strategy.take().expect("the strategy is in place");
                let out = strategy.ante_step(self, s, &mut timing);
                self.strategy = Some(strategy);
                out
            }
            Mode::Intermediate => {
                let mut strategy = self.strategy.take().expect("the strategy is in place");
                let out = strategy.intermediate_step(self, s, &mut timing);
                self.strategy = Some(strategy);
                out
            }
            Mode::Post => {
                self.update_measured(s, &mut timing);
                self.post_step(s, &mut timing)
            }
        };
        if self.mode == Mode::Post {
            self.blend(s.t, &mut command);
        }
        self.reference_errors(s);
        self.prev = (s.q, s.dq);
        self.last = command;
        StepOutput {
            command,
            mode: self.mode,
            qp,
            timing,
        }
    }

    /// The torque blend of the post-impact mode: within `post_blend` after its entry, and after
    /// a pad joined the contact set I_C, the command is (1 − α) τ_from + α τ_post with
    /// α = (t − t_start + Δt)/post_blend, from the last command before (τ_from, held) to the
    /// post-impact QP's — a smooth transition into the post-impact mode, as van Steen et al.'s
    /// interim mode "smoothly transitions into the post-impact mode" (arXiv 2411.09870).
    /// The blend ends (and is dropped) once α reaches 1.
    fn blend(&mut self, t: f64, command: &mut TorqueCommand) {
        let Some((t0, from)) = &self.blend else {
            return;
        };
        let timing = &self.settings.timing;
        let alpha = (t - t0 + timing.control_period) / timing.post_blend;
        if alpha < 1.0 {
            *command = blended(from, command, alpha);
        } else {
            self.blend = None;
        }
    }

    /// The ante-impact QP (eq 3.79) on the measured state of `s` with the tasks' `feedback`
    /// (eq 3.80 without it): the model update, the QP, the telemetry and what its pad tasks fed
    /// back. A piece for strategies.
    pub fn ante_on_measured(
        &mut self,
        s: &SensorReading,
        feedback: Feedback,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        self.ante_on_measured_at(s, [s.t, s.t], feedback, timing)
    }

    /// [`Controller::ante_on_measured`] with each arm's references at its own time `t[a]`
    /// (a phase instead of the clock). A piece for strategies.
    pub fn ante_on_measured_at(
        &mut self,
        s: &SensorReading,
        t: [f64; 2],
        feedback: Feedback,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        self.update_measured(s, timing);
        self.ante_step(t, feedback, timing)
    }

    /// The ante-impact QP on the measured state (eq 3.79, or eq 3.80 without feedback), each
    /// arm's references at its time `t[a]`.
    fn ante_step(
        &mut self,
        t: [f64; 2],
        feedback: Feedback,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        self.ante.set_references_at(&self.refs, t, feedback);
        let use_dir = self.settings.use_direction_task;
        let out = self.ante.solve(&self.model, &self.data, use_dir, timing);
        self.ante_feedback_telemetry();
        out
    }

    /// The telemetry of an ante-impact QP step on the measured state, and what its pad tasks
    /// fed back (the measured errors; none without gains, eq 3.80).
    fn ante_feedback_telemetry(&mut self) {
        self.ante_telemetry();
        for a in 0..2 {
            let tm = &self.telemetry.arms[a];
            let g = self.ante.position_gains(a);
            self.telemetry.feedback.pads[a] = TaskFeedback::pd(&tm.ref_pos, &tm.pos, &tm.vel, &g);
        }
    }

    /// The post-impact multi-robot QP (eq 2.54 with the cost of eq 3.82).
    fn post_step(
        &mut self,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let mut strategy = self.strategy.take().expect("the strategy is in place");
        let (r, squeeze) = strategy.post_step_references(self, s);
        self.strategy = Some(strategy);
        self.post.set_squeeze(squeeze);
        let st = &self.settings;
        let before = self.post.contact_set();
        self.post
            .update(&self.model, &self.data, s, &r, &self.refs, st);
        if before != self.post.contact_set() {
            // a pad joined I_C: its contact rows and planned forces appear, blend again
            self.blend = Some((s.t, self.last));
        }
        let bt = &mut self.telemetry.boxt;
        let out = self.post.solve(&self.model, &self.data, st, timing, bt);
        self.measure_arms();
        for a in 0..2 {
            let (pos, ori) = self.post.pad_reference(a, &r);
            self.telemetry.arms[a].set_reference(pos, ori, r.dir[a]);
            // a pad outside I_C keeps its position task on the measured state
            let tm = &self.telemetry.arms[a];
            self.telemetry.feedback.pads[a] = match self.post.pad_position_gains(a) {
                Some(g) => TaskFeedback::pd(&tm.ref_pos, &tm.pos, &tm.vel, &g),
                None => TaskFeedback::NONE,
            };
        }
        self.telemetry.feedback.box_task = TaskFeedback::pd(
            &r.box_pos,
            &s.box_pose.p,
            &s.box_linvel,
            &self.settings.gains.position,
        );
        let bt = &mut self.telemetry.boxt;
        bt.active = true;
        bt.ref_pos = Some(r.box_pos);
        bt.ref_ori = Some(r.box_ori);
        bt.pos_err = (s.box_pose.p - r.box_pos.pos).norm();
        bt.ori_err = crate::math::so3::log(&(s.box_pose.r.transpose() * r.box_ori.rot)).norm();
        out
    }

    /// The measured task quantities of both arms (workspace at the measured state).
    fn measure_arms(&mut self) {
        for a in 0..2 {
            let arm = &self.model.arms[a];
            self.telemetry.arms[a].measure(arm, &self.data.arms[a], &self.refs.u_body[a]);
        }
        self.measured = true;
    }

    /// Telemetry of an ante-impact QP step: measured arms against the ante references.
    fn ante_telemetry(&mut self) {
        self.measure_arms();
        for a in 0..2 {
            let r = self.ante.references(a);
            self.telemetry.arms[a].set_reference(r.pos, r.ori, r.dir);
        }
        self.telemetry.boxt.active = false;
        self.telemetry.feedback.box_task = TaskFeedback::NONE;
    }

    /// The measured pad and box velocities of the step against both extended references
    /// (what either scheme would feed back), whatever the mode.
    fn reference_errors(&mut self, s: &SensorReading) {
        let fb = &mut self.telemetry.feedback;
        fb.vel_err_vs_ante_ref = (0..2)
            .map(|a| (self.refs.ante_at(a, s.t).pos.vel - self.telemetry.arms[a].vel).norm())
            .fold(0.0, f64::max);
        fb.vel_err_vs_post_ref = (self.refs.post_at(s.t).box_pos.vel - s.box_linvel).norm();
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

    /// Task quantities of the last step, per arm.
    pub fn telemetry(&self) -> &[ArmTelemetry; 2] {
        &self.telemetry.arms
    }

    /// Box task quantities of the last step (post-impact mode).
    pub fn box_telemetry(&self) -> &BoxTelemetry {
        &self.telemetry.boxt
    }

    /// The errors the position tasks fed back in the last step, and the measured state against
    /// both extended references.
    pub fn feedback_telemetry(&self) -> &FeedbackTelemetry {
        &self.telemetry.feedback
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The last step's measured task quantities of both arms, if that step measured them at
    /// the joint state (`q`, `dq`) bit for bit (the reading it acted on was that state: not so
    /// behind a noisy or delayed sensor).
    pub fn telemetry_at(&self, q: &[VecJ; 2], dq: &[VecJ; 2]) -> Option<&[ArmTelemetry; 2]> {
        let same = |x: &[VecJ; 2], y: &[VecJ; 2]| {
            x.iter().zip(y).all(|(u, v)| {
                u.iter()
                    .zip(v.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            })
        };
        (self.measured && same(&self.prev.0, q) && same(&self.prev.1, dq))
            .then_some(&self.telemetry.arms)
    }

    pub fn references(&self) -> &References {
        &self.refs
    }
}
