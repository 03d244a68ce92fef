//! Scenario files (TOML): the setup, the reference conditions, the initial configurations
//! and the controller gains of a study. Unknown fields are errors; every error names the file
//! and the field.

use crate::model::mounting::MountingSpec;
use crate::model::{Pose, VecJ, NJ};
use crate::scene::SceneConfig;
use crate::trajectory::reference::{AnteSpec, Knots, PostSpec, PostState};
use anyhow::{bail, Context, Result};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThreeKnots {
    pub t0: V3,
    pub tau: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtTau {
    pub tau: V3,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AntePosition {
    pub p: ThreeKnots,
    pub dp: ThreeKnots,
    pub ddp: AccAtTau,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Direction {
    /// Thesis direction values; t0 defines the link-4 body vector, later knots guide the
    /// self-motion choice (the derived values replace them).
    pub u: ThreeKnots,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerArm<T> {
    pub kuka1: T,
    pub kuka2: T,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ante {
    pub position: PerArm<AntePosition>,
    /// Constant pad orientation, rows of world_from_pad (eqs 4.1/4.2).
    pub orientation: PerArm<M3>,
    pub direction: PerArm<Direction>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateKnots {
    pub t0: V3,
    pub t_state: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtState {
    pub t_state: V3,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostBoxPosition {
    pub p: StateKnots,
    /// Velocities; `t_state` is the post-impact state (replaced by the simulated impact later).
    pub dp: StateKnots,
    pub ddp: AccAtState,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct PostBoxOrientation {
    /// Box orientation at t0, t_state and tf (rows).
    pub R_all: M3,
    pub w: StateKnots,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostDirection {
    pub u: StateKnots,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Post {
    pub box_position: PostBoxPosition,
    pub box_orientation: PostBoxOrientation,
    pub direction: PerArm<PostDirection>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Nominal impact time τ (s).
    pub tau: f64,
    pub ante_t0: f64,
    pub ante_tf: f64,
    pub post_t0: f64,
    pub post_state_time: f64,
    pub post_tf: f64,
    /// Control period (s).
    #[serde(default = "default_period")]
    pub control_period: f64,
}

fn default_period() -> f64 {
    1e-3
}

/// One task's PD gains and weight (table 4.3).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskGains {
    pub kp: f64,
    pub kd: f64,
    pub weight: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    pub position: TaskGains,
    pub orientation: TaskGains,
    pub direction: TaskGains,
}

/// Physical setup; every field optional (defaults: [`SceneConfig::default`]).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    pub box_mass: Option<f64>,
    pub box_size: Option<V3>,
    pub box_present: Option<bool>,
    pub pad_side: Option<f64>,
    pub friction: Option<f64>,
    pub restitution: Option<f64>,
    pub contact_skin: Option<f64>,
    pub contact_natural_frequency: Option<f64>,
    pub contact_damping_ratio: Option<f64>,
    pub solver_iterations: Option<usize>,
}

/// A scenario file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub timing: Timing,
    #[serde(default)]
    pub setup: Setup,
    pub gains: Gains,
    pub ante: Ante,
    pub post: Post,
    /// Named initial configurations per arm (degrees); `nominal` is required (it defines the
    /// mounting of the arms).
    pub initial_configurations: PerArm<BTreeMap<String, [f64; NJ]>>,
}

fn v3(a: &V3) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn m3(a: &M3) -> Matrix3<f64> {
    Matrix3::new(a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2])
}

fn knots(k: &ThreeKnots) -> Knots {
    Knots { t0: v3(&k.t0), tau: v3(&k.tau), tf: v3(&k.tf) }
}

fn sknots(k: &StateKnots) -> Knots {
    Knots { t0: v3(&k.t0), tau: v3(&k.t_state), tf: v3(&k.tf) }
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the scenario file", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Scenario> {
        let s: Scenario = toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
        s.validate().map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
        Ok(s)
    }

    fn validate(&self) -> Result<()> {
        let t = &self.timing;
        if !(t.control_period > 0.0 && t.control_period <= 0.01) {
            bail!("field `timing.control_period`: expected a period in (0, 0.01] s, got {}", t.control_period);
        }
        if !(t.ante_t0 < t.tau && t.tau < t.ante_tf) {
            bail!("field `timing.tau`: expected ante_t0 < tau < ante_tf, got {} / {} / {}", t.ante_t0, t.tau, t.ante_tf);
        }
        if !(t.post_t0 < t.post_state_time && t.post_state_time < t.post_tf) {
            bail!(
                "field `timing.post_state_time`: expected post_t0 < post_state_time < post_tf, got {} / {} / {}",
                t.post_t0, t.post_state_time, t.post_tf
            );
        }
        if let Some(m) = self.setup.box_mass {
            if !(m > 0.0 && m.is_finite()) {
                bail!("field `setup.box_mass`: expected a positive mass in kg, got {m}");
            }
        }
        for (arm, map) in [("kuka1", &self.initial_configurations.kuka1), ("kuka2", &self.initial_configurations.kuka2)] {
            if !map.contains_key("nominal") {
                bail!("field `initial_configurations.{arm}`: expected a `nominal` configuration");
            }
        }
        let k1: Vec<_> = self.initial_configurations.kuka1.keys().collect();
        let k2: Vec<_> = self.initial_configurations.kuka2.keys().collect();
        if k1 != k2 {
            bail!("field `initial_configurations`: kuka1 and kuka2 must name the same configurations ({k1:?} vs {k2:?})");
        }
        Ok(())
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
        match (get(&self.initial_configurations.kuka1), get(&self.initial_configurations.kuka2)) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => bail!("unknown initial configuration `{name}`: expected one of {:?}", self.config_names()),
        }
    }

    /// The physical scene.
    pub fn scene(&self) -> Result<SceneConfig> {
        let mut c = SceneConfig::default();
        let s = &self.setup;
        if let Some(x) = s.box_mass { c.box_mass = x; }
        if let Some(x) = s.box_size { c.box_size = v3(&x); }
        if let Some(x) = s.box_present { c.box_present = x; }
        if let Some(x) = s.pad_side { c.pad_side = x; }
        if let Some(x) = s.friction { c.friction = x; }
        if let Some(x) = s.restitution { c.restitution = x; }
        if let Some(x) = s.contact_skin { c.contact_skin = x; }
        if let Some(x) = s.contact_natural_frequency { c.contact_natural_frequency = x; }
        if let Some(x) = s.contact_damping_ratio { c.contact_damping_ratio = x; }
        if let Some(x) = s.solver_iterations { c.solver_iterations = x; }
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
            rot: [m3(&self.ante.orientation.kuka1), m3(&self.ante.orientation.kuka2)],
            dir_thesis: [knots(&self.ante.direction.kuka1.u), knots(&self.ante.direction.kuka2.u)],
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
            dir_thesis: [sknots(&self.post.direction.kuka1.u), sknots(&self.post.direction.kuka2.u)],
            pad_offset_box: [Vector3::new(0.0, hw, 0.0), Vector3::new(0.0, -hw, 0.0)],
        }
    }
}
