//! The closed-loop runner: one [`RunSpec`] through [`crate::sim::run_with`] (plant + QP
//! controller) until the scenario's `timing.post_tf`; the metrics are the driver's
//! [`crate::sim::LiftMetrics`] (null where the driver reports NaN).

use super::{RunRecord, RunSpec, Runner};
use crate::control::Variant;
use crate::sim::{run_with, RunOptions, Setup};
use anyhow::{anyhow, Result};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Runs the full closed-loop lift. The setup of each distinct nominal configuration (box
/// mass, pad size, skin, friction, …, gains and reference conditions — the box pose
/// perturbation excluded) is calibrated once — the nominal impact is simulated and the
/// post-impact reference built through the measured post-impact state — and reused by every
/// perturbed run of that setup.
#[derive(Debug, Default)]
pub struct ClosedLoopRunner {
    cache: Mutex<HashMap<String, Arc<Setup>>>,
}

impl ClosedLoopRunner {
    fn setup(
        &self,
        sc: &crate::scenario::Scenario,
        scene: &crate::scene::SceneConfig,
    ) -> Result<Setup> {
        if !scene.box_present {
            let mut s = Setup::new(sc, false)?;
            s.scene = scene.clone();
            return Ok(s);
        }
        let mut nominal = scene.clone();
        nominal.box_offset = nalgebra::Vector3::zeros();
        nominal.box_yaw = 0.0;
        let key = format!(
            "{nominal:?}|{:?}|{:?}|{:?}|{:?}",
            sc.timing, sc.gains, sc.ante, sc.post
        );
        let cached = self
            .cache
            .lock()
            .map_err(|_| anyhow!("setup cache poisoned"))?
            .get(&key)
            .cloned();
        let base = match cached {
            Some(s) => s,
            None => {
                let (s, _) = Setup::calibrated(sc, &nominal)?;
                let s = Arc::new(s);
                self.cache
                    .lock()
                    .map_err(|_| anyhow!("setup cache poisoned"))?
                    .insert(key, s.clone());
                s
            }
        };
        let mut s = (*base).clone();
        s.scene = scene.clone(); // this run's box pose
        Ok(s)
    }
}

impl Runner for ClosedLoopRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunRecord> {
        let variant = Variant::ALL
            .into_iter()
            .find(|v| v.as_str() == spec.variant)
            .ok_or_else(|| anyhow!("unknown variant `{}`", spec.variant))?;
        let sc = &*spec.resolved;
        let setup = self.setup(sc, &spec.scene)?;
        let opts = RunOptions {
            config: spec.config.clone(),
            q0: Some(spec.q0),
            variant,
            box_present: spec.scene.box_present,
            t_end: Some(sc.timing.post_tf),
            ..RunOptions::default()
        };
        let r = run_with(sc, &setup, &opts)?;
        let s = &r.summary;
        Ok(RunRecord {
            outcome: s.outcome.clone(),
            metrics: s.lift.pairs().to_vec(),
            qp_failures: s.qp_failures as u64,
            qp_max_iterations: s.qp_iterations_max as u64,
            qp_solve_us_median: s.qp_solve_us_median,
            qp_solve_us_max: s.qp_solve_us_max,
            trace: if want_trace {
                Some(r.trace.to_frame()?)
            } else {
                None
            },
            ..RunRecord::default()
        })
    }
}
