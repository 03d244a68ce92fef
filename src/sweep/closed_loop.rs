//! The closed-loop runner: one [`RunSpec`] through [`crate::sim::run_with`] (plant + QP
//! controller) until the scenario's `timing.post_tf`; the metrics are the driver's
//! [`crate::sim::LiftMetrics`] (null where the driver reports NaN).

use super::{RunRecord, RunSpec, Runner};
use crate::scenario::{Ante, Gains, Post, Scenario, Timing};
use crate::scene::SceneConfig;
use crate::sim::{run_with, RunOptions, Setup};
use anyhow::{anyhow, Result};
use std::sync::{Arc, Mutex, OnceLock};

/// What a calibrated setup depends on: the scene at the nominal box pose, the timing, gains
/// and reference conditions (the box pose perturbation and the variant excluded). Compared by
/// value.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupKey {
    nominal: SceneConfig,
    timing: Timing,
    gains: Gains,
    ante: Ante,
    post: Post,
}

impl SetupKey {
    pub fn new(sc: &Scenario, scene: &SceneConfig) -> Self {
        SetupKey {
            nominal: crate::sim::setup::nominal_scene(scene),
            timing: sc.timing.clone(),
            gains: sc.gains.clone(),
            ante: sc.ante.clone(),
            post: sc.post.clone(),
        }
    }
}

/// A setup calibrated at most once; later users wait for the first.
type Calibration = Arc<OnceLock<Result<Arc<Setup>, String>>>;

/// Runs the full closed-loop lift. The setup of each distinct nominal configuration (box
/// mass, pad size, skin, friction, …, gains and reference conditions — the box pose
/// perturbation excluded) is calibrated once per [`SetupKey`] — the nominal impact is
/// simulated and the post-impact reference built through the measured post-impact state —
/// and reused by every perturbed run of that setup.
#[derive(Debug, Default)]
pub struct ClosedLoopRunner {
    /// A handful of distinct setups per sweep: a linear search by value.
    cache: Mutex<Vec<(SetupKey, Calibration)>>,
}

impl ClosedLoopRunner {
    /// The calibration slot of a key (created empty on first use).
    fn slot(&self, key: SetupKey) -> Result<Calibration> {
        let mut cache = self
            .cache
            .lock()
            .map_err(|_| anyhow!("setup cache poisoned"))?;
        if let Some((_, c)) = cache.iter().find(|(k, _)| *k == key) {
            return Ok(c.clone());
        }
        let c = Calibration::default();
        cache.push((key, c.clone()));
        Ok(c)
    }

    fn setup(&self, sc: &Scenario, scene: &SceneConfig) -> Result<Setup> {
        if !scene.box_present {
            let mut s = Setup::new(sc, false)?;
            s.scene = scene.clone();
            return Ok(s);
        }
        let key = SetupKey::new(sc, scene);
        let nominal = key.nominal.clone();
        let slot = self.slot(key)?;
        let base = slot
            .get_or_init(|| {
                Setup::calibrated(sc, &nominal)
                    .map(|(s, _)| Arc::new(s))
                    .map_err(|e| format!("{e:#}"))
            })
            .clone()
            .map_err(|e| anyhow!(e))?;
        let mut s = (*base).clone();
        s.scene = scene.clone(); // this run's box pose
        Ok(s)
    }
}

impl Runner for ClosedLoopRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunRecord> {
        let sc = &*spec.resolved;
        let setup = self.setup(sc, &spec.scene)?;
        let opts = RunOptions {
            config: spec.config.clone(),
            q0: Some(spec.q0),
            variant: spec.variant,
            t_end: Some(sc.timing.post_tf),
            fault_seed: spec.seed,
            ..RunOptions::default()
        };
        let r = run_with(sc, &setup, &opts)?;
        let s = &r.summary;
        Ok(RunRecord {
            outcome: s.outcome,
            metrics: s.lift.clone(),
            qp_failures: s.qp_failures as u64,
            qp_max_iterations: s.qp_iterations_max as u64,
            qp_solve_us_median: s.qp_solve_us_median,
            qp_solve_us_max: s.qp_solve_us_max,
            trace: if want_trace {
                Some(r.trace.to_frame()?)
            } else {
                None
            },
            wall_ms: f64::NAN,
        })
    }
}
