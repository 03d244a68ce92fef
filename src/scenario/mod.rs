//! Scenario files (TOML): the setup, the reference conditions, the initial configurations,
//! the controller variants, gains, timing, seeds, perturbations and sweep axes of a study.
//!
//! Every scalar numeric field of `[timing]`, `[gains]`, `[setup]` and `[perturbations]` is a
//! [`Num`]: one number, or a non-empty list (a *sweep axis*). A file with axes is a
//! [`ScenarioFile`] that expands into the Cartesian product of its axes ([`ScenarioFile::points`]),
//! each point a concrete [`Scenario`]. Unknown fields are errors; every error names the file, the
//! field path and what was expected. The format is documented in `scenarios/README.md`.

mod num;
pub mod source;

pub use num::Num;

use crate::model::mounting::MountingSpec;
use crate::model::{Pose, VecJ, NJ};
use crate::scene::SceneConfig;
use crate::trajectory::reference::{AnteSpec, Knots, PostSpec, PostState};
use anyhow::{anyhow, bail, Context, Result};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use source::{join, Document};
use std::collections::BTreeMap;
use std::path::Path;

/// The controller variants a scenario may name (in this order in the default list).
pub const VARIANTS: [&str; 5] = [
    "open-loop",
    "partial-open-loop",
    "no-rs",
    "rs-no-intermediate",
    "feedforward",
];

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThreeKnots {
    pub t0: V3,
    pub tau: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtTau {
    pub tau: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AntePosition {
    pub p: ThreeKnots,
    pub dp: ThreeKnots,
    pub ddp: AccAtTau,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Direction {
    /// Thesis direction values; t0 defines the link-4 body vector, later knots guide the
    /// self-motion choice (the derived values replace them).
    pub u: ThreeKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerArm<T> {
    pub kuka1: T,
    pub kuka2: T,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ante {
    pub position: PerArm<AntePosition>,
    /// Constant pad orientation, rows of world_from_pad (eqs 4.1/4.2).
    pub orientation: PerArm<M3>,
    pub direction: PerArm<Direction>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateKnots {
    pub t0: V3,
    pub t_state: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtState {
    pub t_state: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostBoxPosition {
    pub p: StateKnots,
    /// Velocities; `t_state` is the post-impact state (replaced by the simulated impact later).
    pub dp: StateKnots,
    pub ddp: AccAtState,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct PostBoxOrientation {
    /// Box orientation at t0, t_state and tf (rows).
    pub R_all: M3,
    pub w: StateKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostDirection {
    pub u: StateKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Post {
    pub box_position: PostBoxPosition,
    pub box_orientation: PostBoxOrientation,
    pub direction: PerArm<PostDirection>,
}

fn d_period<N: From<f64>>() -> N {
    N::from(1e-3)
}

/// Timing (s). Generic over the number type: `Timing<Num>` in a file, `Timing<f64>` resolved.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct Timing<N = f64> {
    /// Nominal impact time τ (s).
    pub tau: N,
    pub ante_t0: N,
    pub ante_tf: N,
    pub post_t0: N,
    pub post_state_time: N,
    pub post_tf: N,
    /// Control period (s).
    #[serde(default = "d_period")]
    pub control_period: N,
}

/// One task's PD gains and weight (table 4.3).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct TaskGains<N = f64> {
    pub kp: N,
    pub kd: N,
    pub weight: N,
}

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

/// Physical setup; every field optional (defaults: [`SceneConfig::default`]).
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct Setup<N = f64> {
    pub box_mass: Option<N>,
    pub box_size: Option<V3>,
    pub box_center: Option<V3>,
    pub box_present: Option<bool>,
    pub platform_size_x: Option<N>,
    pub platform_size_y: Option<N>,
    pub pad_side: Option<N>,
    pub friction: Option<N>,
    pub restitution: Option<N>,
    pub contact_skin: Option<N>,
    pub contact_natural_frequency: Option<N>,
    pub contact_damping_ratio: Option<N>,
    pub solver_iterations: Option<N>,
    pub free_solver_iterations: Option<N>,
    pub hold_solver_iterations: Option<N>,
    pub hold_after: Option<N>,
    pub pgs_iterations: Option<N>,
    pub gravity_z: Option<N>,
}

/// Perturbations: deterministic box pose offsets (sweepable) and random draws per seed.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct Perturbations<N = f64> {
    /// Box position offset (m) added to the nominal centre.
    #[serde(default)]
    pub box_offset_x: N,
    #[serde(default)]
    pub box_offset_y: N,
    #[serde(default)]
    pub box_offset_z: N,
    /// Box yaw offset about world z (degrees).
    #[serde(default)]
    pub box_yaw_deg: N,
    /// Random: each joint of each arm uniform in ±bound (degrees) around its configuration.
    #[serde(default)]
    pub joint_uniform_deg: N,
    /// Random: each joint normal with this standard deviation (degrees)…
    #[serde(default)]
    pub joint_normal_sigma_deg: N,
    /// …truncated (resampled) at ±bound (degrees); default 3 σ.
    #[serde(default)]
    pub joint_normal_bound_deg: Option<N>,
    /// Random: box position offset uniform in ±[dx, dy, dz] (m).
    #[serde(default)]
    pub box_offset_uniform: V3,
    /// Random: box yaw uniform in ±bound (degrees).
    #[serde(default)]
    pub box_yaw_uniform_deg: N,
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

fn d_seeds() -> u64 {
    1
}

fn d_variants() -> Vec<String> {
    VARIANTS.iter().map(|s| s.to_string()).collect()
}

/// A scenario: `ScenarioT<Num>` as written in a file (may hold sweep axes),
/// [`Scenario`] = `ScenarioT<f64>` resolved (one point of the sweep).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct ScenarioT<N = f64> {
    pub name: String,
    /// Scenario seed: the root of every random number of its runs.
    #[serde(default)]
    pub seed: u64,
    /// Number of seeds (random draws) per axis point, configuration and variant.
    #[serde(default = "d_seeds")]
    pub seeds: u64,
    /// Controller variants to run (default: all of [`VARIANTS`]).
    #[serde(default = "d_variants")]
    pub variants: Vec<String>,
    /// Initial configurations to run (default: all, `nominal` first).
    #[serde(default)]
    pub configs: Option<Vec<String>>,
    pub timing: Timing<N>,
    #[serde(default)]
    pub setup: Setup<N>,
    pub gains: Gains<N>,
    #[serde(default)]
    pub perturbations: Perturbations<N>,
    pub ante: Ante,
    pub post: Post,
    /// Named initial configurations per arm (degrees); `nominal` is required (it defines the
    /// mounting of the arms).
    pub initial_configurations: PerArm<BTreeMap<String, [f64; NJ]>>,
}

/// A resolved scenario (one point of a sweep).
pub type Scenario = ScenarioT<f64>;
/// A scenario as written in a file.
pub type RawScenario = ScenarioT<Num>;

// --- mapping the numeric leaves (collecting axes, resolving points) ---------------------------

type F<'a, N, M> = &'a mut dyn FnMut(&str, &N) -> M;

impl<N> Timing<N> {
    fn map<M>(&self, p: &str, f: F<N, M>) -> Timing<M> {
        Timing {
            tau: f(&join(p, "tau"), &self.tau),
            ante_t0: f(&join(p, "ante_t0"), &self.ante_t0),
            ante_tf: f(&join(p, "ante_tf"), &self.ante_tf),
            post_t0: f(&join(p, "post_t0"), &self.post_t0),
            post_state_time: f(&join(p, "post_state_time"), &self.post_state_time),
            post_tf: f(&join(p, "post_tf"), &self.post_tf),
            control_period: f(&join(p, "control_period"), &self.control_period),
        }
    }
}

impl<N> TaskGains<N> {
    fn map<M>(&self, p: &str, f: F<N, M>) -> TaskGains<M> {
        TaskGains {
            kp: f(&join(p, "kp"), &self.kp),
            kd: f(&join(p, "kd"), &self.kd),
            weight: f(&join(p, "weight"), &self.weight),
        }
    }
}

impl<N> Gains<N> {
    fn map<M>(&self, p: &str, f: F<N, M>) -> Gains<M> {
        Gains {
            position: self.position.map(&join(p, "position"), f),
            orientation: self.orientation.map(&join(p, "orientation"), f),
            direction: self.direction.map(&join(p, "direction"), f),
        }
    }
}

fn opt<N, M>(p: &str, k: &str, v: &Option<N>, f: F<N, M>) -> Option<M> {
    v.as_ref().map(|x| f(&join(p, k), x))
}

impl<N> Setup<N> {
    fn map<M>(&self, p: &str, f: F<N, M>) -> Setup<M> {
        Setup {
            box_mass: opt(p, "box_mass", &self.box_mass, f),
            box_size: self.box_size,
            box_center: self.box_center,
            box_present: self.box_present,
            platform_size_x: opt(p, "platform_size_x", &self.platform_size_x, f),
            platform_size_y: opt(p, "platform_size_y", &self.platform_size_y, f),
            pad_side: opt(p, "pad_side", &self.pad_side, f),
            friction: opt(p, "friction", &self.friction, f),
            restitution: opt(p, "restitution", &self.restitution, f),
            contact_skin: opt(p, "contact_skin", &self.contact_skin, f),
            contact_natural_frequency: opt(
                p,
                "contact_natural_frequency",
                &self.contact_natural_frequency,
                f,
            ),
            contact_damping_ratio: opt(p, "contact_damping_ratio", &self.contact_damping_ratio, f),
            solver_iterations: opt(p, "solver_iterations", &self.solver_iterations, f),
            free_solver_iterations: opt(
                p,
                "free_solver_iterations",
                &self.free_solver_iterations,
                f,
            ),
            hold_solver_iterations: opt(
                p,
                "hold_solver_iterations",
                &self.hold_solver_iterations,
                f,
            ),
            hold_after: opt(p, "hold_after", &self.hold_after, f),
            pgs_iterations: opt(p, "pgs_iterations", &self.pgs_iterations, f),
            gravity_z: opt(p, "gravity_z", &self.gravity_z, f),
        }
    }
}

impl<N> Perturbations<N> {
    fn map<M>(&self, p: &str, f: F<N, M>) -> Perturbations<M> {
        Perturbations {
            box_offset_x: f(&join(p, "box_offset_x"), &self.box_offset_x),
            box_offset_y: f(&join(p, "box_offset_y"), &self.box_offset_y),
            box_offset_z: f(&join(p, "box_offset_z"), &self.box_offset_z),
            box_yaw_deg: f(&join(p, "box_yaw_deg"), &self.box_yaw_deg),
            joint_uniform_deg: f(&join(p, "joint_uniform_deg"), &self.joint_uniform_deg),
            joint_normal_sigma_deg: f(
                &join(p, "joint_normal_sigma_deg"),
                &self.joint_normal_sigma_deg,
            ),
            joint_normal_bound_deg: opt(
                p,
                "joint_normal_bound_deg",
                &self.joint_normal_bound_deg,
                f,
            ),
            box_offset_uniform: self.box_offset_uniform,
            box_yaw_uniform_deg: f(&join(p, "box_yaw_uniform_deg"), &self.box_yaw_uniform_deg),
        }
    }
}

impl<N> ScenarioT<N> {
    /// Map every numeric leaf (with its field path) to another number type.
    pub fn map<M>(&self, f: F<N, M>) -> ScenarioT<M> {
        ScenarioT {
            name: self.name.clone(),
            seed: self.seed,
            seeds: self.seeds,
            variants: self.variants.clone(),
            configs: self.configs.clone(),
            timing: self.timing.map("timing", f),
            setup: self.setup.map("setup", f),
            gains: self.gains.map("gains", f),
            perturbations: self.perturbations.map("perturbations", f),
            ante: self.ante.clone(),
            post: self.post.clone(),
            initial_configurations: self.initial_configurations.clone(),
        }
    }
}

// --- files, axes, points -----------------------------------------------------------------------

/// A sweep axis: a numeric field given as a list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    /// Field path, e.g. `setup.box_mass`.
    pub path: String,
    pub values: Vec<f64>,
}

/// One point of the Cartesian product of a file's axes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// Index of the point (the last axis varies fastest).
    pub index: usize,
    /// The axis values of this point, in axis order.
    pub values: Vec<(String, f64)>,
    pub scenario: Scenario,
}

/// A scenario file: the raw scenario, its axes and their expansion, all validated.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// The path (or origin) it was read from.
    pub origin: String,
    pub raw: RawScenario,
    /// Axes in field order (the order of the field reference in `scenarios/README.md`).
    pub axes: Vec<Axis>,
    pub points: Vec<Point>,
}

/// Upper bound of the number of axis points of one file.
pub const MAX_POINTS: usize = 1_000_000;

impl ScenarioFile {
    /// Read, expand and validate a scenario file.
    pub fn load(path: &Path) -> Result<ScenarioFile> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow!("{origin}: cannot read the scenario file: {e}"))?;
        Self::parse(&text, &origin)
    }

    /// Parse, expand and validate scenario text; `origin` names it in errors (and, when it is a
    /// path, locates `base` files relative to it).
    pub fn parse(text: &str, origin: &str) -> Result<ScenarioFile> {
        let dir = Path::new(origin)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let doc = Document::new(origin, text, &dir)?;
        let raw: RawScenario = toml::from_str(&doc.text).map_err(|e| doc.de_error(&e))?;
        let mut axes = Vec::new();
        raw.map(&mut |path, n: &Num| {
            if let Num::List(v) = n {
                axes.push(Axis {
                    path: path.to_string(),
                    values: v.clone(),
                });
            }
        });
        let count = axes
            .iter()
            .try_fold(1usize, |acc, a| acc.checked_mul(a.values.len()));
        match count {
            Some(n) if n <= MAX_POINTS => {}
            _ => bail!("{origin}: the sweep axes expand into more than {MAX_POINTS} points: expected fewer axis values"),
        }
        let count = count.unwrap_or(1);
        let mut points = Vec::with_capacity(count);
        for index in 0..count {
            // odometer: the last axis varies fastest
            let mut rem = index;
            let mut values = vec![(String::new(), 0.0); axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                values[k] = (a.path.clone(), a.values[rem % a.values.len()]);
                rem /= a.values.len();
            }
            let scenario = raw.map(&mut |path, n: &Num| match n {
                Num::One(x) => *x,
                Num::List(_) => values
                    .iter()
                    .find(|(p, _)| p == path)
                    .map(|v| v.1)
                    .unwrap_or(f64::NAN),
            });
            if let Err(e) = scenario.check() {
                let point = if axes.is_empty() {
                    String::new()
                } else {
                    let v: Vec<String> = values.iter().map(|(p, x)| format!("{p} = {x}")).collect();
                    format!(
                        " (at sweep point {} of {count}: {})",
                        index + 1,
                        v.join(", ")
                    )
                };
                bail!(
                    "{} field `{}`: {}{point}",
                    doc.where_is(&e.path),
                    e.path,
                    e.expected
                );
            }
            points.push(Point {
                index,
                values,
                scenario,
            });
        }
        Ok(ScenarioFile {
            origin: origin.to_string(),
            raw,
            axes,
            points,
        })
    }

    /// Number of runs of this file (points × configurations × seeds × variants).
    pub fn run_count(&self) -> usize {
        let s = &self.points[0].scenario;
        self.points.len() * s.run_configs().len() * s.seeds as usize * s.variants.len()
    }
}

/// A validation failure: the field path and what was expected (with the value found).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub path: String,
    pub expected: String,
}

fn fe(path: &str, expected: String) -> FieldError {
    FieldError {
        path: path.to_string(),
        expected,
    }
}

fn range(
    path: &str,
    x: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    what: &str,
) -> Result<(), FieldError> {
    let ok_lo = if lo_open { x > lo } else { x >= lo };
    if x.is_finite() && ok_lo && x <= hi {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(fe(
            path,
            format!("expected {what} in {l}{lo}, {hi}], got {x}"),
        ))
    }
}

fn name_ok(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !s.starts_with('.')
}

impl Scenario {
    /// Check every value of a resolved scenario; the error names the field and the expectation.
    pub fn check(&self) -> Result<(), FieldError> {
        if !name_ok(&self.name) {
            return Err(fe("name", format!("expected a non-empty name of letters, digits, `-`, `_` or `.` (it names the output folder), got {:?}", self.name)));
        }
        if self.seeds == 0 || self.seeds > 1_000_000 {
            return Err(fe(
                "seeds",
                format!(
                    "expected a number of seeds in [1, 1000000], got {}",
                    self.seeds
                ),
            ));
        }
        if self.variants.is_empty() {
            return Err(fe(
                "variants",
                "expected a non-empty list of controller variants".into(),
            ));
        }
        for (i, v) in self.variants.iter().enumerate() {
            if !VARIANTS.contains(&v.as_str()) {
                return Err(fe(
                    &format!("variants[{i}]"),
                    format!("expected one of {VARIANTS:?}, got {v:?}"),
                ));
            }
            if self.variants[..i].contains(v) {
                return Err(fe(
                    &format!("variants[{i}]"),
                    format!("expected each variant once, got {v:?} twice"),
                ));
            }
        }
        let t = &self.timing;
        range(
            "timing.control_period",
            t.control_period,
            0.0,
            0.01,
            true,
            "a control period (s)",
        )?;
        for (k, x) in [
            ("ante_t0", t.ante_t0),
            ("ante_tf", t.ante_tf),
            ("post_t0", t.post_t0),
            ("post_tf", t.post_tf),
        ] {
            range(&format!("timing.{k}"), x, 0.0, 60.0, false, "a time (s)")?;
        }
        if !(t.ante_t0 < t.tau && t.tau < t.ante_tf) {
            return Err(fe("timing.tau", format!("expected ante_t0 < tau < ante_tf (tau inside the ante-impact reference span), got {} / {} / {}", t.ante_t0, t.tau, t.ante_tf)));
        }
        if !(t.post_t0 < t.post_state_time && t.post_state_time < t.post_tf) {
            return Err(fe(
                "timing.post_state_time",
                format!(
                    "expected post_t0 < post_state_time < post_tf, got {} / {} / {}",
                    t.post_t0, t.post_state_time, t.post_tf
                ),
            ));
        }
        if t.post_state_time < t.tau {
            return Err(fe("timing.post_state_time", format!("expected post_state_time >= tau (the post-impact state follows the impact), got {} < {}", t.post_state_time, t.tau)));
        }
        for (task, g) in [
            ("position", &self.gains.position),
            ("orientation", &self.gains.orientation),
            ("direction", &self.gains.direction),
        ] {
            range(
                &format!("gains.{task}.kp"),
                g.kp,
                0.0,
                1e6,
                false,
                "a stiffness (1/s²)",
            )?;
            range(
                &format!("gains.{task}.kd"),
                g.kd,
                0.0,
                1e4,
                false,
                "a damping (1/s)",
            )?;
            range(
                &format!("gains.{task}.weight"),
                g.weight,
                0.0,
                1e9,
                false,
                "a task weight",
            )?;
        }
        let s = &self.setup;
        let chk = |k: &str, v: Option<f64>, lo: f64, hi: f64, open: bool, what: &str| match v {
            Some(x) => range(&format!("setup.{k}"), x, lo, hi, open, what),
            None => Ok(()),
        };
        chk(
            "box_mass",
            s.box_mass,
            0.0,
            100.0,
            true,
            "a positive mass (kg)",
        )?;
        chk("pad_side", s.pad_side, 0.02, 0.6, true, "a pad side (m)")?;
        chk(
            "platform_size_x",
            s.platform_size_x,
            0.0,
            2.0,
            true,
            "a platform edge (m)",
        )?;
        chk(
            "platform_size_y",
            s.platform_size_y,
            0.0,
            2.0,
            true,
            "a platform edge (m)",
        )?;
        chk(
            "friction",
            s.friction,
            0.0,
            10.0,
            false,
            "a non-negative friction coefficient",
        )?;
        chk(
            "restitution",
            s.restitution,
            0.0,
            1.0,
            false,
            "a restitution coefficient",
        )?;
        chk(
            "contact_skin",
            s.contact_skin,
            0.0,
            0.05,
            false,
            "a contact skin thickness (m)",
        )?;
        chk(
            "contact_natural_frequency",
            s.contact_natural_frequency,
            0.0,
            1e4,
            true,
            "a contact natural frequency (Hz)",
        )?;
        chk(
            "contact_damping_ratio",
            s.contact_damping_ratio,
            0.0,
            1e3,
            false,
            "a contact damping ratio",
        )?;
        chk(
            "hold_after",
            s.hold_after,
            0.0,
            10.0,
            false,
            "a duration (s)",
        )?;
        chk(
            "gravity_z",
            s.gravity_z,
            -100.0,
            100.0,
            false,
            "a gravity (m/s²)",
        )?;
        for (k, v) in [
            ("solver_iterations", s.solver_iterations),
            ("free_solver_iterations", s.free_solver_iterations),
            ("hold_solver_iterations", s.hold_solver_iterations),
            ("pgs_iterations", s.pgs_iterations),
        ] {
            if let Some(n) = v {
                if !(n.fract() == 0.0 && (1.0..=100.0).contains(&n)) {
                    return Err(fe(
                        &format!("setup.{k}"),
                        format!("expected an integer in [1, 100], got {n}"),
                    ));
                }
            }
        }
        for (k, v) in [("box_size", s.box_size), ("box_center", s.box_center)] {
            if let Some(v) = v {
                for (i, x) in v.iter().enumerate() {
                    let (lo, open, what) = if k == "box_size" {
                        (0.0, true, "an edge length (m)")
                    } else {
                        (-5.0, false, "a coordinate (m)")
                    };
                    range(&format!("setup.{k}[{i}]"), *x, lo, 5.0, open, what)?;
                }
            }
        }
        let p = &self.perturbations;
        for (k, x) in [
            ("box_offset_x", p.box_offset_x),
            ("box_offset_y", p.box_offset_y),
            ("box_offset_z", p.box_offset_z),
        ] {
            range(
                &format!("perturbations.{k}"),
                x,
                -0.2,
                0.2,
                false,
                "a box offset (m)",
            )?;
        }
        range(
            "perturbations.box_yaw_deg",
            p.box_yaw_deg,
            -45.0,
            45.0,
            false,
            "a box yaw offset (degrees)",
        )?;
        range(
            "perturbations.joint_uniform_deg",
            p.joint_uniform_deg,
            0.0,
            30.0,
            false,
            "a joint perturbation bound (degrees)",
        )?;
        range(
            "perturbations.joint_normal_sigma_deg",
            p.joint_normal_sigma_deg,
            0.0,
            10.0,
            false,
            "a joint perturbation standard deviation (degrees)",
        )?;
        if let Some(b) = p.joint_normal_bound_deg {
            range(
                "perturbations.joint_normal_bound_deg",
                b,
                0.0,
                30.0,
                true,
                "a truncation bound (degrees)",
            )?;
            if p.joint_normal_sigma_deg == 0.0 {
                return Err(fe(
                    "perturbations.joint_normal_bound_deg",
                    "expected joint_normal_sigma_deg > 0 with a truncation bound".into(),
                ));
            }
        }
        if p.joint_uniform_deg > 0.0 && p.joint_normal_sigma_deg > 0.0 {
            return Err(fe("perturbations.joint_normal_sigma_deg", "expected one joint distribution: joint_uniform_deg or joint_normal_sigma_deg, not both".into()));
        }
        for (i, x) in p.box_offset_uniform.iter().enumerate() {
            range(
                &format!("perturbations.box_offset_uniform[{i}]"),
                *x,
                0.0,
                0.2,
                false,
                "a box offset bound (m)",
            )?;
        }
        range(
            "perturbations.box_yaw_uniform_deg",
            p.box_yaw_uniform_deg,
            0.0,
            45.0,
            false,
            "a box yaw bound (degrees)",
        )?;
        let ic = &self.initial_configurations;
        for (arm, map) in [("kuka1", &ic.kuka1), ("kuka2", &ic.kuka2)] {
            if !map.contains_key("nominal") {
                return Err(fe(
                    &format!("initial_configurations.{arm}"),
                    "expected a `nominal` configuration".into(),
                ));
            }
            for (name, q) in map {
                if !name_ok(name) {
                    return Err(fe(
                        &format!("initial_configurations.{arm}.{name}"),
                        "expected a name of letters, digits, `-`, `_` or `.`".into(),
                    ));
                }
                for (j, x) in q.iter().enumerate() {
                    range(
                        &format!("initial_configurations.{arm}.{name}[{j}]"),
                        *x,
                        -360.0,
                        360.0,
                        false,
                        "a joint angle (degrees)",
                    )?;
                }
            }
        }
        let k1: Vec<_> = ic.kuka1.keys().collect();
        let k2: Vec<_> = ic.kuka2.keys().collect();
        if k1 != k2 {
            return Err(fe("initial_configurations", format!("expected kuka1 and kuka2 to name the same configurations, got {k1:?} vs {k2:?}")));
        }
        if let Some(c) = &self.configs {
            if c.is_empty() {
                return Err(fe(
                    "configs",
                    "expected a non-empty list of configuration names (omit it to run all)".into(),
                ));
            }
            for (i, n) in c.iter().enumerate() {
                if !ic.kuka1.contains_key(n) {
                    return Err(fe(
                        &format!("configs[{i}]"),
                        format!(
                            "expected the name of an initial configuration, one of {:?}, got {n:?}",
                            self.config_names()
                        ),
                    ));
                }
                if c[..i].contains(n) {
                    return Err(fe(
                        &format!("configs[{i}]"),
                        format!("expected each configuration once, got {n:?} twice"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The configurations a sweep runs: `configs` if given, else all (`nominal` first).
    pub fn run_configs(&self) -> Vec<String> {
        self.configs.clone().unwrap_or_else(|| self.config_names())
    }
}

fn v3(a: &V3) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn m3(a: &M3) -> Matrix3<f64> {
    Matrix3::new(
        a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2],
    )
}

fn knots(k: &ThreeKnots) -> Knots {
    Knots {
        t0: v3(&k.t0),
        tau: v3(&k.tau),
        tf: v3(&k.tf),
    }
}

fn sknots(k: &StateKnots) -> Knots {
    Knots {
        t0: v3(&k.t0),
        tau: v3(&k.t_state),
        tf: v3(&k.tf),
    }
}

impl Scenario {
    /// Read and validate a scenario file without sweep axes (a file with axes is an error:
    /// read it with [`ScenarioFile::load`] or run it with `refspread sweep`).
    pub fn load(path: &Path) -> Result<Scenario> {
        Self::single(ScenarioFile::load(path)?)
    }

    /// Parse and validate scenario text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Scenario> {
        Self::single(ScenarioFile::parse(text, origin)?)
    }

    fn single(f: ScenarioFile) -> Result<Scenario> {
        if let Some(a) = f.axes.first() {
            bail!(
                "{}: field `{}` is a sweep axis ({} values): expected one value for a single run (run the file with `refspread sweep`)",
                f.origin,
                a.path,
                a.values.len()
            );
        }
        f.points
            .into_iter()
            .next()
            .map(|p| p.scenario)
            .context("no scenario point")
    }

    /// Names of the initial configurations (`nominal` first).
    pub fn config_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.initial_configurations.kuka1.keys().cloned().collect();
        v.sort_by_key(|n| (n != "nominal", n.clone()));
        v
    }

    /// Initial joint angles (rad) of a named configuration.
    pub fn initial_q(&self, name: &str) -> Result<[VecJ; 2]> {
        let get = |m: &BTreeMap<String, [f64; NJ]>| {
            m.get(name).map(|d| VecJ::from(d.map(f64::to_radians)))
        };
        match (
            get(&self.initial_configurations.kuka1),
            get(&self.initial_configurations.kuka2),
        ) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => bail!(
                "unknown initial configuration `{name}`: expected one of {:?}",
                self.config_names()
            ),
        }
    }

    /// The physical scene (with the deterministic box pose offsets of `[perturbations]`; the
    /// random draws are added per run by the sweep).
    pub fn scene(&self) -> Result<SceneConfig> {
        let mut c = SceneConfig::default();
        let s = &self.setup;
        if let Some(x) = s.box_mass {
            c.box_mass = x;
        }
        if let Some(x) = s.box_size {
            c.box_size = v3(&x);
        }
        if let Some(x) = s.box_center {
            c.box_center = v3(&x);
        }
        if let Some(x) = s.box_present {
            c.box_present = x;
        }
        if let Some(x) = s.platform_size_x {
            c.platform_size_xy[0] = x;
        }
        if let Some(x) = s.platform_size_y {
            c.platform_size_xy[1] = x;
        }
        if let Some(x) = s.pad_side {
            c.pad_side = x;
        }
        if let Some(x) = s.friction {
            c.friction = x;
        }
        if let Some(x) = s.restitution {
            c.restitution = x;
        }
        if let Some(x) = s.contact_skin {
            c.contact_skin = x;
        }
        if let Some(x) = s.contact_natural_frequency {
            c.contact_natural_frequency = x;
        }
        if let Some(x) = s.contact_damping_ratio {
            c.contact_damping_ratio = x;
        }
        if let Some(x) = s.solver_iterations {
            c.solver_iterations = x as usize;
        }
        if let Some(x) = s.free_solver_iterations {
            c.free_solver_iterations = x as usize;
        }
        if let Some(x) = s.pgs_iterations {
            c.pgs_iterations = x as usize;
        }
        if let Some(x) = s.hold_solver_iterations {
            c.hold_solver_iterations = x as usize;
        }
        if let Some(x) = s.hold_after {
            c.hold_after = x;
        }
        if let Some(x) = s.gravity_z {
            c.gravity_z = x;
        }
        let p = &self.perturbations;
        c.box_offset = Vector3::new(p.box_offset_x, p.box_offset_y, p.box_offset_z);
        c.box_yaw = p.box_yaw_deg.to_radians();
        c.dt = self.timing.control_period;
        let q0 = self.initial_q("nominal")?;
        let a = &self.ante.position;
        c.mounting = MountingSpec {
            q0: [q0[0].into(), q0[1].into()],
            pad_pose: [
                Pose::new(m3(&self.ante.orientation.kuka1), v3(&a.kuka1.p.t0)),
                Pose::new(m3(&self.ante.orientation.kuka2), v3(&a.kuka2.p.t0)),
            ],
        };
        Ok(c)
    }

    /// Conditions of the extended ante-impact reference.
    pub fn ante_spec(&self) -> Result<AnteSpec> {
        let t = &self.timing;
        let p = &self.ante.position;
        let q0 = self.initial_q("nominal")?;
        Ok(AnteSpec {
            t0: t.ante_t0,
            tau: t.tau,
            tf: t.ante_tf,
            pos: [knots(&p.kuka1.p), knots(&p.kuka2.p)],
            vel: [knots(&p.kuka1.dp), knots(&p.kuka2.dp)],
            acc_tau: [v3(&p.kuka1.ddp.tau), v3(&p.kuka2.ddp.tau)],
            rot: [
                m3(&self.ante.orientation.kuka1),
                m3(&self.ante.orientation.kuka2),
            ],
            dir_thesis: [
                knots(&self.ante.direction.kuka1.u),
                knots(&self.ante.direction.kuka2.u),
            ],
            q0,
        })
    }

    /// Conditions of the extended post-impact reference (state at `post_state_time` from the file).
    pub fn post_spec(&self, scene: &SceneConfig) -> PostSpec {
        let t = &self.timing;
        let bp = &self.post.box_position;
        let bo = &self.post.box_orientation;
        let r = m3(&bo.R_all);
        let hw = 0.5 * scene.box_size.y;
        PostSpec {
            t0: t.post_t0,
            t_state: t.post_state_time,
            tf: t.post_tf,
            box_pos_t0: v3(&bp.p.t0),
            box_pos_tf: v3(&bp.p.tf),
            box_vel_t0: v3(&bp.dp.t0),
            box_vel_tf: v3(&bp.dp.tf),
            box_acc_state: v3(&bp.ddp.t_state),
            box_rot_t0: r,
            box_rot_tf: r,
            box_angvel_t0: v3(&bo.w.t0),
            box_angvel_tf: v3(&bo.w.tf),
            state: PostState {
                box_pos: v3(&bp.p.t_state),
                box_vel: v3(&bp.dp.t_state),
                box_rot: r,
                box_angvel: v3(&bo.w.t_state),
                dir: None,
            },
            dir_thesis: [
                sknots(&self.post.direction.kuka1.u),
                sknots(&self.post.direction.kuka2.u),
            ],
            pad_offset_box: [Vector3::new(0.0, hw, 0.0), Vector3::new(0.0, -hw, 0.0)],
        }
    }
}
