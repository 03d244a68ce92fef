//! Scenario files (TOML): the setup, the reference conditions, the initial configurations,
//! the controller variants, gains, timing, seeds, perturbations and sweep axes of a study.
//!
//! Every scalar numeric field of `[timing]`, `[gains]`, `[setup]` and `[perturbations]` is a
//! [`Num`]: one number, or a non-empty list (a *sweep axis*). A file with axes is a
//! [`ScenarioFile`] that expands into the Cartesian product of its axes ([`ScenarioFile::points`]),
//! each point a concrete [`Scenario`]. Unknown fields are errors; every error names the file, the
//! line, the field path and what was expected. The format is documented in `scenarios/README.md`,
//! whose field reference is generated from the field tables ([`field_reference::markdown`]).
//!
//! The controller's sections (`[timing]`, `[gains]`) are its settings types
//! ([`crate::control::settings`]); the scene's, the perturbations' and the faults' are declared
//! here. Modules: `sections` (the scenario's numeric sections and their tables, [`SECTIONS`]),
//! `conditions` (`[ante]`, `[post]`), `validate` (validation), `file` (reading and expanding a
//! file), [`source`] (TOML, bases, locations), [`field_reference`] (the README's field tables).

mod conditions;
pub mod field_reference;
mod file;
pub mod frontier;
mod num;
pub mod renamed;
mod sections;
pub mod source;
mod validate;

pub use crate::fields::FieldError;
pub use conditions::{
    AccAtState, AccAtTau, Ante, AntePosition, Direction, PerArm, Post, PostBoxOrientation,
    PostBoxPosition, PostDirection, StateKnots, ThreeKnots, MIN_DIRECTION_NORM, ORTHONORMAL_TOL,
};
pub use file::{Axis, Point, ScenarioFile, MAX_POINTS};
pub use frontier::{Criterion, Frontier, Seek};
pub use num::Num;
pub use sections::{Actuators, Perturbations, Sensors, Setup, SECTIONS};

use crate::control::settings::{Gains, Timing};
use crate::control::Variant;
use crate::fields::{MapFn, Value};
use crate::model::mounting::MountingSpec;
use crate::model::{Pose, VecJ, NJ};
use crate::scene::SceneConfig;
use crate::trajectory::reference::{AnteSpec, Knots, PostSpec, PostState};
use anyhow::{bail, Context, Result};
use conditions::{m3, v3};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

fn d_seeds() -> u64 {
    1
}

fn d_variants() -> Vec<Variant> {
    Variant::default_set()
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
    /// Controller variants to run, by name (default: the rows of the controller registry
    /// marked `default_set`, [`Variant::default_set`]).
    #[serde(default = "d_variants")]
    pub variants: Vec<Variant>,
    /// Initial configurations to run (default: all, `nominal` first).
    #[serde(default)]
    pub configs: Option<Vec<String>>,
    pub timing: Timing<N>,
    #[serde(default)]
    pub setup: Setup<N>,
    pub gains: Gains<N>,
    #[serde(default)]
    pub perturbations: Perturbations<N>,
    #[serde(default)]
    pub sensors: Sensors<N>,
    #[serde(default)]
    pub actuators: Actuators<N>,
    pub ante: Ante<N>,
    pub post: Post,
    /// Named initial configurations per arm (degrees); `nominal` is required (it defines the
    /// mounting of the arms).
    pub initial_configurations: PerArm<BTreeMap<String, [f64; NJ]>>,
    /// A frontier search along one axis instead of a plain sweep of it ([`frontier`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frontier: Option<Frontier>,
}

/// A resolved scenario (one point of a sweep).
pub type Scenario = ScenarioT<f64>;
/// A scenario as written in a file.
pub type RawScenario = ScenarioT<Num>;

impl<N> ScenarioT<N> {
    /// Map every numeric leaf (with its field path) to another number type, in field-table
    /// order (the axis order).
    pub fn map<M>(&self, f: MapFn<N, M>) -> ScenarioT<M> {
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
            sensors: self.sensors.map("sensors", f),
            actuators: self.actuators.map("actuators", f),
            ante: self.ante.map("ante", f),
            post: self.post.clone(),
            initial_configurations: self.initial_configurations.clone(),
            frontier: self.frontier.clone(),
        }
    }
}

impl Scenario {
    /// The configurations a sweep runs: `configs` if given, else all (`nominal` first).
    pub fn run_configs(&self) -> Vec<String> {
        self.configs.clone().unwrap_or_else(|| self.config_names())
    }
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
        if let Some(fr) = &f.raw.frontier {
            bail!(
                "{}: section `[frontier]` searches `{}` over [{}, {}]: expected a file without a search for a single run (run the file with `refspread sweep`)",
                f.origin,
                fr.axis,
                fr.low,
                fr.high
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
        for (spec, v) in self.setup.values() {
            if let (Some(link), false) = (spec.scene, v == Value::Absent) {
                (link.set)(&mut c, v);
            }
        }
        let p = &self.perturbations;
        c.box_offset = Vector3::new(p.box_offset_x, p.box_offset_y, p.box_offset_z);
        c.box_yaw = p.box_yaw_deg.to_radians();
        c.box_width_error = p.box_width_error;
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
            vel: [&p.kuka1.dp, &p.kuka2.dp].map(|dp| {
                let k = knots(dp);
                let s = self.ante.impact_speed_scale;
                Knots {
                    t0: k.t0,
                    tau: s * k.tau,
                    tf: s * k.tf,
                }
            }),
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
