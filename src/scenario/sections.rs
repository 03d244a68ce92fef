//! The numeric sections of a scenario file that the scenario owns, and their field tables (one
//! `section!` list each): `[setup]` (sec 4.1–4.2, mapped onto [`crate::scene::SceneConfig`]),
//! `[perturbations]`, `[sensors]` and `[actuators]`; and [`SECTIONS`], every numeric section in
//! file order (with the controller's `[timing]` and `[gains]`, [`crate::control::settings`]).

use super::field_reference::Section;
use crate::control::{TaskGains, Timing};
use crate::fields::{
    closed, open, section, Allowed, DefaultValue, FieldSpec, Kind, SceneLink, Value,
};
use nalgebra::Vector3;

type V3 = [f64; 3];

const fn num(unit: &'static str, default: DefaultValue, allowed: Allowed) -> FieldSpec {
    FieldSpec::num(unit, default, allowed)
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
