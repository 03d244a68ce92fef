//! The controller's settings: what a scenario file sets ([`Timing`], `[timing]`; [`Gains`],
//! `[gains]`, table 4.3, of [`TaskGains`] each), declared here with their field table (name, unit, default, range,
//! doc: [`crate::fields`]), and the fixed settings of the post-impact QP ([`PostSettings`]),
//! gathered in [`ControllerSettings`]. `crate::scenario` maps files onto these types.

use super::detect::ContactCriteria;
use super::qp::QpConfig;
use super::registry::Variant;
use super::tasks::TaskGains;
use crate::fields::{closed, open, section, Allowed, DefaultValue, FieldSpec, Kind, MapFn};

/// Default control period (s).
pub const CONTROL_PERIOD: f64 = 1e-3;

fn d_period<N: From<f64>>() -> N {
    N::from(CONTROL_PERIOD)
}

/// Default time constant T_v of the contact constraint's relative-velocity law (s): chosen by
/// the A/B study in bench/README.md ("Reference spreading without input peaks"); the thesis's
/// formulation (the velocity cancelled in one step) is `CONTROL_PERIOD`.
pub const CONTACT_VELOCITY_TC: f64 = 0.02;

fn d_contact_tc<N: From<f64>>() -> N {
    N::from(CONTACT_VELOCITY_TC)
}

/// Default longest intermediate mode (s).
pub const INTERMEDIATE_TIMEOUT: f64 = 0.2;

fn d_intermediate_timeout<N: From<f64>>() -> N {
    N::from(INTERMEDIATE_TIMEOUT)
}

/// Default of `timing.post_after_timeout`: chosen by the A/B study in bench/README.md
/// ("Reference spreading without input peaks"); the thesis's formulation is `false` (the
/// intermediate mode lasts until full surface contact, sec 3.4.3).
pub const POST_AFTER_TIMEOUT: bool = true;

fn d_post_after_timeout() -> bool {
    POST_AFTER_TIMEOUT
}

/// Default torque blend window of the post-impact mode (s): chosen by the same study (beyond
/// it the RS variants' torque jump falls by at most 0.5 N m while the pad slip grows 1.5–5×);
/// the thesis's formulation (the post-impact command applied at once) is 0.
pub const POST_BLEND: f64 = 0.01;

fn d_post_blend<N: From<f64>>() -> N {
    N::from(POST_BLEND)
}

const fn time(doc: &'static str) -> FieldSpec {
    FieldSpec::num("s", DefaultValue::Required, closed(0.0, 60.0, "a time (s)")).doc(doc)
}

section! {
    /// Timing (s): the reference spans, the control period and the mode-switch knobs.
    /// Generic over the number type: `Timing<Num>` in a file, `Timing<f64>` resolved.
    #[derive(Copy)]
    pub struct Timing {
        tau: N => num, FieldSpec::num("s", DefaultValue::Required,
            Allowed::Rule("`ante_t0 < tau < ante_tf`, and `tau ≤ post_state_time`"))
            .doc("nominal impact time τ");
        ante_t0: N => num, time("start of the ante-impact reference");
        ante_tf: N => num, time("end of the extended ante-impact reference");
        post_t0: N => num, time("start of the backward-extended post-impact reference");
        post_state_time: N => num, FieldSpec::num("s", DefaultValue::Required,
            Allowed::Rule("`post_t0 < post_state_time < post_tf`"))
            .doc("time of the post-impact state (thesis: τ + 10 ms)");
        post_tf: N => num, time("end of the post-impact reference (and of a closed-loop run)");
        #[serde(default = "d_period")]
        control_period: N => num, FieldSpec::num("s", DefaultValue::Value(CONTROL_PERIOD),
            open(0.0, 0.01, "a control period (s)")).doc("control period = plant step");
        #[serde(default = "d_contact_tc")]
        contact_velocity_tc: N => num, FieldSpec::num("s", DefaultValue::Value(CONTACT_VELOCITY_TC),
            closed(1e-4, 1.0, "a time constant (s)"))
            .doc("T_v of the post-impact contact constraint: the pad–box relative twist is driven to its target with this time constant (eq 2.52 cancels it in one step: 0.001 is the thesis's formulation)");
        #[serde(default = "d_intermediate_timeout")]
        intermediate_timeout: N => num, FieldSpec::num("s", DefaultValue::Value(INTERMEDIATE_TIMEOUT),
            open(0.0, 10.0, "a duration (s)"))
            .doc("longest intermediate mode without full surface contact on both pads; then the run gives up (`no_full_contact`) or, with `post_after_timeout`, enters the post-impact mode");
        #[serde(default = "d_post_after_timeout")]
        post_after_timeout: bool => copy, FieldSpec::new(Kind::Bool, "–",
            DefaultValue::Flag(POST_AFTER_TIMEOUT), Allowed::Any)
            .doc("at `intermediate_timeout` (or the end of the extended ante-impact reference) enter the post-impact mode with the pads in sensed contact instead of giving up (false: the thesis's formulation, sec 3.4.3)");
        #[serde(default = "d_post_blend")]
        post_blend: N => num, FieldSpec::num("s", DefaultValue::Value(POST_BLEND),
            closed(0.0, 1.0, "a duration (s)"))
            .doc("torque blend of the post-impact mode: at its entry, and when a pad joins the sensed contact set, the command goes linearly from the last command before to the post-impact QP's over this window (0: at once, the thesis's formulation)");
    }
}

/// The gains of the three ante-impact tasks; the post-impact box position and orientation
/// tasks use the position and orientation gains.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: serde::Deserialize<'de> + From<f64> + Default")
)]
pub struct Gains<N = f64> {
    pub position: TaskGains<N>,
    pub orientation: TaskGains<N>,
    pub direction: TaskGains<N>,
}

impl<N> Gains<N> {
    /// Map every numeric field (with its path under `p`) to another number type.
    pub fn map<M>(&self, p: &str, f: MapFn<N, M>) -> Gains<M> {
        use crate::fields::join;
        Gains {
            position: self.position.map(&join(p, "position"), f),
            orientation: self.orientation.map(&join(p, "orientation"), f),
            direction: self.direction.map(&join(p, "direction"), f),
        }
    }
}

impl Gains<f64> {
    /// The tasks with their names (the `<task>` of `gains.<task>.kp`).
    pub fn tasks(&self) -> [(&'static str, &TaskGains); 3] {
        [
            ("position", &self.position),
            ("orientation", &self.orientation),
            ("direction", &self.direction),
        ]
    }
}

/// Fixed settings of the post-impact QP (not scenario fields; the friction coefficient is the
/// scene's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostSettings {
    /// Friction coefficient of the controller's contact model (linearised cone).
    pub friction: f64,
    /// Normal force each pad should hold on the box (force task, N).
    pub squeeze: f64,
    /// Weight of the force task.
    pub force_weight: f64,
    /// Fraction of the contact pose error corrected per step (the thesis's Err/Δt is 1).
    pub contact_err_gain: f64,
    /// Time constant used in place of Δt in the contact stabilisation (eq 2.52's Δt and Err/Δt):
    /// `None` is the thesis's per-step law (it changes with the control period); `Some(T)`
    /// keeps the same physical law at any period (equal to the thesis's at Δt = T). The
    /// relative-velocity law's own time constant T_v is `timing.contact_velocity_tc`.
    pub contact_time_constant: Option<f64>,
}

impl PostSettings {
    /// The post-impact QP's settings with the friction coefficient `friction`.
    pub fn with_friction(friction: f64) -> Self {
        Self {
            friction,
            squeeze: 30.0,
            force_weight: 10.0,
            contact_err_gain: 0.002,
            contact_time_constant: Some(1e-3),
        }
    }
}

impl Default for PostSettings {
    /// With the thesis's friction coefficient 0.8.
    fn default() -> Self {
        Self::with_friction(0.8)
    }
}

/// Controller options.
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
