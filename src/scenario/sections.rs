//! The numeric sections of a scenario file and their field tables (one `section!` list
//! each): `[timing]`, `[gains]` (table 4.3), `[setup]` (sec 4.1–4.2) and `[perturbations]`.

use super::fields::{
    closed, open, section, Allowed, DefaultValue, FieldSpec, Kind, SceneLink, Section, Value,
};
use super::source::join;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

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

const fn num(unit: &'static str, default: DefaultValue, allowed: Allowed) -> FieldSpec {
    FieldSpec::new(Kind::Num, unit, default, allowed)
}

const fn time(doc: &'static str) -> FieldSpec {
    num("s", DefaultValue::Required, closed(0.0, 60.0, "a time (s)")).doc(doc)
}

section! {
    /// Timing (s). Generic over the number type: `Timing<Num>` in a file, `Timing<f64>` resolved.
    pub struct Timing {
        tau: N => num, num("s", DefaultValue::Required,
            Allowed::Rule("`ante_t0 < tau < ante_tf`, and `tau ≤ post_state_time`"))
            .doc("nominal impact time τ");
        ante_t0: N => num, time("start of the ante-impact reference");
        ante_tf: N => num, time("end of the extended ante-impact reference");
        post_t0: N => num, time("start of the backward-extended post-impact reference");
        post_state_time: N => num, num("s", DefaultValue::Required,
            Allowed::Rule("`post_t0 < post_state_time < post_tf`"))
            .doc("time of the post-impact state (thesis: τ + 10 ms)");
        post_tf: N => num, time("end of the post-impact reference (and of a closed-loop run)");
        #[serde(default = "d_period")]
        control_period: N => num, num("s", DefaultValue::Value(CONTROL_PERIOD),
            open(0.0, 0.01, "a control period (s)")).doc("control period = plant step");
        #[serde(default = "d_contact_tc")]
        contact_velocity_tc: N => num, num("s", DefaultValue::Value(CONTACT_VELOCITY_TC),
            closed(1e-4, 1.0, "a time constant (s)"))
            .doc("T_v of the post-impact contact constraint: the pad–box relative twist is driven to its target with this time constant (eq 2.52 cancels it in one step: 0.001 is the thesis's formulation)");
        #[serde(default = "d_intermediate_timeout")]
        intermediate_timeout: N => num, num("s", DefaultValue::Value(INTERMEDIATE_TIMEOUT),
            open(0.0, 10.0, "a duration (s)"))
            .doc("longest intermediate mode without full surface contact on both pads; then the run gives up (`no_full_contact`) or, with `post_after_timeout`, enters the post-impact mode");
        #[serde(default = "d_post_after_timeout")]
        post_after_timeout: bool => copy, FieldSpec::new(Kind::Bool, "–",
            DefaultValue::Flag(POST_AFTER_TIMEOUT), Allowed::Any)
            .doc("at `intermediate_timeout` (or the end of the extended ante-impact reference) enter the post-impact mode with the pads in sensed contact instead of giving up (false: the thesis's formulation, sec 3.4.3)");
        #[serde(default = "d_post_blend")]
        post_blend: N => num, num("s", DefaultValue::Value(POST_BLEND),
            closed(0.0, 1.0, "a duration (s)"))
            .doc("torque blend of the post-impact mode: at its entry, and when a pad joins the sensed contact set, the command goes linearly from the last command before to the post-impact QP's over this window (0: at once, the thesis's formulation)");
    }
}

section! {
    /// One task's PD gains and weight (table 4.3).
    #[derive(Copy)]
    pub struct TaskGains {
        kp: N => num, num("1/s²", DefaultValue::Required, closed(0.0, 1e6, "a stiffness (1/s²)"))
            .doc("stiffness of the task's PD law");
        kd: N => num, num("1/s", DefaultValue::Required, closed(0.0, 1e4, "a damping (1/s)"))
            .doc("damping of the task's PD law (thesis: 2√kp)");
        weight: N => num, num("–", DefaultValue::Required, closed(0.0, 1e9, "a task weight"))
            .doc("task weight in the QP objective");
    }
}

/// The gains of the three ante-impact tasks (the post-impact box tasks reuse them).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct Gains<N = f64> {
    pub position: TaskGains<N>,
    pub orientation: TaskGains<N>,
    pub direction: TaskGains<N>,
}

impl<N> Gains<N> {
    pub(super) fn map<M>(&self, p: &str, f: super::F<N, M>) -> Gains<M> {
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

/// A `[setup]` field linked to its [`crate::scene::SceneConfig`] field (`num`: f64, `int`:
/// usize, `vec3`: Vector3, `flag`: bool, `platform i`: `platform_size_xy[i]`).
macro_rules! setup {
    (num $f:ident) => {
        SceneLink {
            get: |c| Value::Num(c.$f),
            set: |c, v| {
                if let Value::Num(x) = v {
                    c.$f = x
                }
            },
        }
    };
    (int $f:ident) => {
        SceneLink {
            get: |c| Value::Num(c.$f as f64),
            set: |c, v| {
                if let Value::Num(x) = v {
                    c.$f = x as usize
                }
            },
        }
    };
    (vec3 $f:ident) => {
        SceneLink {
            get: |c| Value::Vec3([c.$f.x, c.$f.y, c.$f.z]),
            set: |c, v| {
                if let Value::Vec3(a) = v {
                    c.$f = Vector3::new(a[0], a[1], a[2])
                }
            },
        }
    };
    (flag $f:ident) => {
        SceneLink {
            get: |c| Value::Bool(c.$f),
            set: |c, v| {
                if let Value::Bool(b) = v {
                    c.$f = b
                }
            },
        }
    };
    (platform $i:literal) => {
        SceneLink {
            get: |c| Value::Num(c.platform_size_xy[$i]),
            set: |c, v| {
                if let Value::Num(x) = v {
                    c.platform_size_xy[$i] = x
                }
            },
        }
    };
}

const fn scene(kind: Kind, unit: &'static str, allowed: Allowed, link: SceneLink) -> FieldSpec {
    FieldSpec::new(kind, unit, DefaultValue::Scene, allowed).scene(link)
}

const ITERATIONS: Allowed = Allowed::Int { lo: 1.0, hi: 100.0 };

section! {
    /// Physical setup; every field optional (defaults: [`crate::scene::SceneConfig::default`]).
    #[derive(Default)]
    pub struct Setup {
        box_mass: Option<N> => opt, scene(Kind::Num, "kg",
            open(0.0, 100.0, "a positive mass (kg)"), setup!(num box_mass))
            .doc("box mass (uniform density)");
        box_size: Option<V3> => copy, scene(Kind::Vec3, "m",
            open(0.0, 5.0, "an edge length (m)"), setup!(vec3 box_size))
            .doc("box edges x (depth), y (between the contact faces), z");
        box_center: Option<V3> => copy, scene(Kind::Vec3, "m",
            closed(-5.0, 5.0, "a coordinate (m)"), setup!(vec3 box_center))
            .doc("nominal box centre");
        box_present: Option<bool> => copy, scene(Kind::Bool, "–", Allowed::Any,
            setup!(flag box_present))
            .doc("whether box and platform exist (false: free motion)");
        platform_size_x: Option<N> => opt, scene(Kind::Num, "m",
            open(0.0, 2.0, "a platform edge (m)"), setup!(platform 0))
            .doc("x edge of the fixed pillar under the box");
        platform_size_y: Option<N> => opt, scene(Kind::Num, "m",
            open(0.0, 2.0, "a platform edge (m)"), setup!(platform 1))
            .doc("y edge of the fixed pillar under the box");
        pad_side: Option<N> => opt, scene(Kind::Num, "m",
            open(0.02, 0.6, "a pad side (m)"), setup!(num pad_side))
            .doc("side of the square pads (mass and inertia rescale)");
        friction: Option<N> => opt, scene(Kind::Num, "–",
            closed(0.0, 10.0, "a non-negative friction coefficient"), setup!(num friction))
            .doc("Coulomb friction pad–box and box–platform");
        restitution: Option<N> => opt, scene(Kind::Num, "–",
            closed(0.0, 1.0, "a restitution coefficient"), setup!(num restitution))
            .doc("restitution coefficient (0 = inelastic)");
        contact_margin: Option<N> => opt, scene(Kind::Num, "m",
            closed(0.0, 0.05, "a contact margin (m)"), setup!(num contact_margin))
            .doc("rapier's `contact_skin` of pads and box: contacts start this far before the \
                  surfaces touch (a margin, not the thesis's skin; was `contact_skin`)");
        skin_thickness: Option<N> => opt, scene(Kind::Num, "m",
            closed(0.0, 0.01, "a skin thickness (m)"), setup!(num skin_thickness))
            .doc("compliant skin layer between each pad plate and its flange (the thesis's \
                  skin thickness, sec 4.2; 0 = rigid pads)");
        skin_modulus: Option<N> => opt, scene(Kind::Num, "Pa",
            closed(1e4, 1e9, "a Young's modulus (Pa)"), setup!(num skin_modulus))
            .doc("Young's modulus of the skin layer");
        skin_retardation: Option<N> => opt, scene(Kind::Num, "s",
            closed(0.0, 0.1, "a retardation time (s)"), setup!(num skin_retardation))
            .doc("Kelvin–Voigt retardation time of the skin (damping = time × stiffness)");
        contact_natural_frequency: Option<N> => opt, scene(Kind::Num, "Hz",
            open(0.0, 1e4, "a contact natural frequency (Hz)"),
            setup!(num contact_natural_frequency))
            .doc("contact softness: natural frequency");
        contact_damping_ratio: Option<N> => opt, scene(Kind::Num, "–",
            closed(0.0, 1e3, "a contact damping ratio"), setup!(num contact_damping_ratio))
            .doc("contact softness: damping ratio");
        solver_iterations: Option<N> => opt, scene(Kind::Int, "–", ITERATIONS,
            setup!(int solver_iterations))
            .doc("rapier solver iterations (= substeps) per step while a pad is within 1 cm of \
                  the box (contact phase)");
        free_solver_iterations: Option<N> => opt, scene(Kind::Int, "–", ITERATIONS,
            setup!(int free_solver_iterations))
            .doc("substeps per step while both pads are farther than 1 cm from the box (free \
                  flight); set it (and `hold_solver_iterations`) equal to `solver_iterations` \
                  for uniform substeps");
        hold_solver_iterations: Option<N> => opt, scene(Kind::Int, "–", ITERATIONS,
            setup!(int hold_solver_iterations))
            .doc("substeps per step once both pads have been in contact with the box without a \
                  break for `hold_after` (the held grasp)");
        hold_after: Option<N> => opt, scene(Kind::Num, "s",
            closed(0.0, 10.0, "a duration (s)"), setup!(num hold_after))
            .doc("uninterrupted two-pad contact after which `hold_solver_iterations` apply");
        pgs_iterations: Option<N> => opt, scene(Kind::Int, "–", ITERATIONS,
            setup!(int pgs_iterations))
            .doc("rapier's internal PGS iterations per substep");
        gravity_z: Option<N> => opt, scene(Kind::Num, "m/s²",
            closed(-100.0, 100.0, "a gravity (m/s²)"), setup!(num gravity_z))
            .doc("gravity along world z");
        torque_limit_scale: Option<N> => opt, scene(Kind::Num, "–",
            closed(0.1, 1.0, "a torque limit scale"), setup!(num torque_limit_scale))
            .doc("the LWR's joint torque limits (176, 176, 100, 100, 100, 38, 38 N m) times this \
                  factor, for the plant's motor saturation and the controller's QP alike (a \
                  weaker arm)");
        rigid_pad_reference: Option<bool> => copy, scene(Kind::Bool, "–", Allowed::Any,
            setup!(flag rigid_pad_reference))
            .doc("calibrate the post-impact reference on rigid pads (the calibration's nominal \
                  impact with `skin_thickness = 0`) while the plant runs the skin: compliant \
                  pads with rigid-pad references (false: calibrated on the plant's own pads)");
    }
}

const fn pert(unit: &'static str, allowed: Allowed, doc: &'static str) -> FieldSpec {
    num(unit, DefaultValue::Value(0.0), allowed).doc(doc)
}

const OFFSET: Allowed = closed(-0.2, 0.2, "a box offset (m)");

section! {
    /// Perturbations: deterministic box pose offsets (sweepable, the same for every seed) and
    /// random draws per seed index (added to the offsets and to the named configuration).
    #[derive(Default)]
    pub struct Perturbations {
        #[serde(default)]
        box_offset_x: N => num, pert("m", OFFSET, "box position offset added to `box_center`, x");
        #[serde(default)]
        box_offset_y: N => num, pert("m", OFFSET, "box position offset added to `box_center`, y");
        #[serde(default)]
        box_offset_z: N => num, pert("m", OFFSET, "box position offset added to `box_center`, z");
        #[serde(default)]
        box_yaw_deg: N => num, pert("deg", closed(-45.0, 45.0, "a box yaw offset (degrees)"),
            "box yaw offset about world z");
        #[serde(default)]
        box_width_error: N => num, pert("m", closed(-0.1, 0.1, "a box width error (m)"),
            "the box between the contact faces this much wider (> 0: both pads arrive early) or narrower (< 0: late) than the references and the calibration plan; the plant's box only")
            .note("`setup.box_size[1] + box_width_error > 0`");
        #[serde(default)]
        joint_uniform_deg: N => num, pert("deg",
            closed(0.0, 30.0, "a joint perturbation bound (degrees)"),
            "random: every joint of both arms uniform in ±bound");
        #[serde(default)]
        joint_normal_sigma_deg: N => num, pert("deg",
            closed(0.0, 10.0, "a joint perturbation standard deviation (degrees)"),
            "random: every joint normal with this standard deviation (instead of uniform)")
            .note("not together with `joint_uniform_deg`");
        #[serde(default)]
        joint_normal_bound_deg: Option<N> => opt, num("deg", DefaultValue::Derived("3 σ"),
            open(0.0, 30.0, "a truncation bound (degrees)"))
            .doc("truncation of the normal draws (resampled beyond ±bound)")
            .note("needs `joint_normal_sigma_deg > 0`");
        #[serde(default)]
        box_offset_uniform: V3 => copy, FieldSpec::new(Kind::Vec3, "m", DefaultValue::Value(0.0),
            closed(0.0, 0.2, "a box offset bound (m)"))
            .doc("random: box position uniform in ±[dx, dy, dz]");
        #[serde(default)]
        box_yaw_uniform_deg: N => num, pert("deg", closed(0.0, 45.0, "a box yaw bound (degrees)"),
            "random: box yaw uniform in ±bound");
    }
}

impl Perturbations<f64> {
    /// Whether any random draw is configured.
    pub fn is_random(&self) -> bool {
        self.joint_uniform_deg > 0.0
            || self.joint_normal_sigma_deg > 0.0
            || self.box_offset_uniform.iter().any(|b| *b > 0.0)
            || self.box_yaw_uniform_deg > 0.0
    }
}

const fn sigma(unit: &'static str, hi: f64, what: &'static str, doc: &'static str) -> FieldSpec {
    num(unit, DefaultValue::Value(0.0), closed(0.0, hi, what)).doc(doc)
}

const fn steps(doc: &'static str) -> FieldSpec {
    FieldSpec::new(
        Kind::Int,
        "steps",
        DefaultValue::Value(0.0),
        Allowed::Int { lo: 0.0, hi: 100.0 },
    )
    .doc(doc)
}

section! {
    /// Sensor faults on the plant → controller path (sweepable; 0 = none). Noise is Gaussian,
    /// drawn per step from the run's fault seed, one stream per fault.
    #[derive(Default)]
    pub struct Sensors {
        #[serde(default)]
        joint_position_noise_deg: N => num, sigma("deg", 5.0, "a standard deviation (degrees)",
            "encoder noise: σ per joint per step");
        #[serde(default)]
        joint_velocity_noise: N => num, sigma("rad/s", 5.0, "a standard deviation (rad/s)",
            "joint velocity noise: σ per joint per step");
        #[serde(default)]
        joint_resolution_deg: N => num, sigma("deg", 5.0, "an encoder resolution (degrees)",
            "encoder quantisation: the reported angle is a multiple of this (0: exact)");
        #[serde(default)]
        delay_steps: N => num, steps("the controller sees readings this many control steps old (its clock is not delayed)");
        #[serde(default)]
        contact_force_noise: N => num, sigma("N", 1000.0, "a standard deviation (N)",
            "noise on each pad's reported normal, tangential and world forces (σ per step; the points' forces scale with the normal force)");
        #[serde(default)]
        contact_dropout: N => num, sigma("–", 1.0, "a probability",
            "probability per step that a pad's contact report is lost (reported as no contact)");
        #[serde(default)]
        box_position_noise: N => num, sigma("m", 0.1, "a standard deviation (m)",
            "motion capture: σ per axis per step on the box position (the reported box velocities stay exact)");
        #[serde(default)]
        box_orientation_noise_deg: N => num, sigma("deg", 30.0, "a standard deviation (degrees)",
            "motion capture: σ per axis per step of a small rotation applied to the box orientation");
    }
}

section! {
    /// Actuator faults on the controller → plant path (sweepable; 0 = none).
    #[derive(Default)]
    pub struct Actuators {
        #[serde(default)]
        torque_noise: N => num, sigma("N m", 100.0, "a standard deviation (N m)",
            "torque noise: σ per joint per step on what the plant receives");
        #[serde(default)]
        torque_bias_fraction: N => num, sigma("–", 0.5, "a fraction of the torque limit",
            "a constant bias per joint, drawn once per run uniform in ±fraction × the joint's torque limit");
        #[serde(default)]
        torque_rate_limit: N => num, sigma("N m/s", 1e7, "a torque rate (N m/s)",
            "the applied torque changes by at most this rate (0: unlimited)");
        #[serde(default)]
        torque_delay_steps: N => num, steps("the plant receives the command of this many control steps ago");
    }
}

impl Sensors<f64> {
    /// Whether any sensor fault is set.
    pub fn any(&self) -> bool {
        self.values().any(|(_, v)| v != Value::Num(0.0))
    }
}

impl Actuators<f64> {
    /// Whether any actuator fault is set.
    pub fn any(&self) -> bool {
        self.values().any(|(_, v)| v != Value::Num(0.0))
    }
}

/// The numeric sections in file and axis order, with their README headings.
pub const SECTIONS: &[Section] = &[
    Section {
        path: "timing",
        title: "`[timing]` (s)",
        intro: "",
        fields: Timing::<f64>::FIELDS,
    },
    Section {
        path: "setup",
        title: "`[setup]` (every field optional; defaults = the thesis setup, \
                `SceneConfig::default`)",
        intro: "",
        fields: Setup::<f64>::FIELDS,
    },
    Section {
        path: "gains.<task>",
        title: "`[gains]` (table 4.3)",
        intro: "`position`, `orientation`, `direction`, each an inline table \
                `{ kp, kd, weight }`, all required:",
        fields: TaskGains::<f64>::FIELDS,
    },
    Section {
        path: "perturbations",
        title: "`[perturbations]` (every field optional; default: none)",
        intro: "Deterministic offsets (sweepable, the same for every seed) and random draws \
                (one per seed index, added to the offsets and to the named configuration):",
        fields: Perturbations::<f64>::FIELDS,
    },
    Section {
        path: "ante",
        title: "`[ante]` numeric fields (the knots of tables 4.1/4.2 are not sweepable)",
        intro: "",
        fields: super::conditions::ANTE_FIELDS,
    },
    Section {
        path: "sensors",
        title: "`[sensors]` (every field optional; default: a perfect sensor)",
        intro: "Faults on the plant → controller path only (the plant and the controller's model \
                stay exact); noise drawn per step from the run's perturbation seed, one stream per \
                fault, so the variants of a seed see the same noise and enabling one fault never \
                changes another's draws:",
        fields: Sensors::<f64>::FIELDS,
    },
    Section {
        path: "actuators",
        title: "`[actuators]` (every field optional; default: a perfect actuator)",
        intro: "Faults on the controller → plant path (applied in this order: delay, bias, noise, \
                rate limit, then the joint torque limit as motor saturation):",
        fields: Actuators::<f64>::FIELDS,
    },
];
