//! The closed-loop runner: one [`RunSpec`] through [`crate::sim::run_with`] (plant + QP
//! controller) until the scenario's `timing.post_tf`; its record is the simulation's
//! [`crate::sim::RunRecord`].

use super::{GroupRun, RunOutput, RunSpec, Runner};
use crate::control::{AnteFamily, ControllerEntry, Gains, Timing};
use crate::outcome::Outcome;
use crate::scenario::{Ante, Post, Scenario};
use crate::scene::SceneConfig;
use crate::sim::setup::{InfeasiblePostState, NoNominalImpact};
use crate::sim::{run_variants, run_with, RunOptions, RunRecord, RunResult, Setup};
use anyhow::{anyhow, Result};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// What a calibrated setup depends on: the scene at the nominal box pose, the timing, gains
/// and reference conditions, and the controller's ante-impact family (the box pose
/// perturbation excluded, and the variant beyond its family). Compared by value.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupKey {
    family: AnteFamily,
    nominal: SceneConfig,
    timing: Timing,
    gains: Gains,
    ante: Ante,
    post: Post,
}

impl SetupKey {
    pub fn new(sc: &Scenario, scene: &SceneConfig, family: AnteFamily) -> Self {
        SetupKey {
            family,
            nominal: crate::sim::setup::nominal_scene(scene),
            timing: sc.timing,
            gains: sc.gains.clone(),
            ante: sc.ante.clone(),
            post: sc.post.clone(),
        }
    }
}

/// A setup calibrated at most once while it is cached; later users wait for the first.
type Calibration = Arc<OnceLock<Result<Arc<Setup>, CalibrationFailure>>>;

/// Why a setup has no calibration (kept in the cache, shared by the setup's runs).
#[derive(Clone, Debug)]
enum CalibrationFailure {
    /// No feasible post-impact state: an outcome of the setup's physics.
    Infeasible(InfeasiblePostState),
    /// The nominal impact never completed: an outcome of the setup's physics too.
    NoImpact(NoNominalImpact),
    /// Anything else (the message).
    Failed(String),
}

/// Calibrated setups kept at once (a setup's reference sample table is ≈ 2 MB). A sweep's
/// runs come point by point, so the setups in use at any moment are few; a setup evicted and
/// needed again is calibrated again, to the same bits (the calibration is deterministic), so
/// the bound changes wall time at most, never a result, and keeps memory flat in the number of
/// setups as well as of runs.
pub const SETUP_CACHE: usize = 16;

/// Runs the full closed-loop lift. The setup of each distinct nominal configuration (box
/// mass, pad size, skin, friction, …, gains and reference conditions — the box pose
/// perturbation excluded) is calibrated once per [`SetupKey`] — the nominal impact is
/// simulated and the post-impact reference built through the measured post-impact state —
/// and reused by every perturbed run of that setup (the [`SETUP_CACHE`] most recently used
/// setups are kept).
#[derive(Debug, Default)]
pub struct ClosedLoopRunner {
    /// At most [`SETUP_CACHE`] setups, least recently used first: a linear search by value.
    cache: Mutex<Vec<(SetupKey, Calibration)>>,
    /// Calibrations started so far (each setup's first user runs it; for tests).
    calibrations: AtomicUsize,
}

impl ClosedLoopRunner {
    /// The calibration slot of a key (created empty on first use), now the most recently used;
    /// the least recently used slot goes when the cache is full (its runs in flight keep it).
    fn slot(&self, key: SetupKey) -> Result<Calibration> {
        let mut cache = self
            .cache
            .lock()
            .map_err(|_| anyhow!("setup cache poisoned"))?;
        let entry = match cache.iter().position(|(k, _)| *k == key) {
            Some(i) => cache.remove(i),
            None => (key, Calibration::default()),
        };
        let c = entry.1.clone();
        cache.push(entry);
        if cache.len() > SETUP_CACHE {
            cache.remove(0);
        }
        Ok(c)
    }

    /// Setups cached now (for tests).
    pub fn cached_setups(&self) -> usize {
        self.cache.lock().map(|c| c.len()).unwrap_or(0)
    }

    /// Calibrations run so far: one per distinct setup while it stays cached (two threads that
    /// need the same setup share one calibration; distinct setups calibrate in parallel).
    pub fn calibrations(&self) -> usize {
        self.calibrations.load(Ordering::Relaxed)
    }

    fn setup(
        &self,
        sc: &Scenario,
        scene: &SceneConfig,
        family: AnteFamily,
    ) -> Result<Setup, CalibrationFailure> {
        let failed = |e: anyhow::Error| match e.downcast::<InfeasiblePostState>() {
            Ok(inf) => CalibrationFailure::Infeasible(inf),
            Err(e) => match e.downcast::<NoNominalImpact>() {
                Ok(no) => CalibrationFailure::NoImpact(no),
                Err(e) => CalibrationFailure::Failed(format!("{e:#}")),
            },
        };
        if !scene.box_present {
            let mut s = Setup::new(sc, false).map_err(failed)?;
            s.scene = scene.clone();
            return Ok(s);
        }
        let key = SetupKey::new(sc, scene, family);
        let nominal = key.nominal.clone();
        let slot = self
            .slot(key)
            .map_err(|e| CalibrationFailure::Failed(format!("{e:#}")))?;
        let base = slot
            .get_or_init(|| {
                self.calibrations.fetch_add(1, Ordering::Relaxed);
                Setup::calibrated_for(sc, &nominal, family)
                    .map(|(s, _)| Arc::new(s))
                    .map_err(failed)
            })
            .clone()?;
        let mut s = (*base).clone();
        s.scene = scene.clone(); // this run's box pose
        Ok(s)
    }
}

impl ClosedLoopRunner {
    /// The setup of a spec, or the record of a run whose setup has no calibration.
    fn setup_of(&self, spec: &RunSpec) -> Result<Result<Setup, RunRecord>> {
        let sc = &*spec.resolved;
        match self.setup(sc, &spec.scene, spec.variant.ante_family()) {
            Ok(s) => Ok(Ok(s)),
            // no feasible post-impact state: an outcome of the setup's physics, not a software
            // failure; the row's message says what the calibration measured
            Err(CalibrationFailure::Infeasible(inf)) => Ok(Err(RunRecord::noted(
                Outcome::InfeasiblePostState,
                inf.to_string(),
            ))),
            Err(CalibrationFailure::NoImpact(no)) => Ok(Err(RunRecord::noted(
                Outcome::NoFullContact,
                no.to_string(),
            ))),
            Err(CalibrationFailure::Failed(e)) => Err(anyhow!(e)),
        }
    }
}

/// The run options of a spec.
fn options(spec: &RunSpec) -> RunOptions {
    RunOptions {
        config: spec.config.clone(),
        q0: Some(spec.q0),
        variant: spec.variant,
        t_end: Some(spec.resolved.timing.post_tf),
        fault_seed: spec.seed,
        ..RunOptions::default()
    }
}

/// A finished run as the sweep keeps it.
fn output(r: RunResult, want_trace: bool) -> Result<RunOutput> {
    Ok(RunOutput {
        trace: if want_trace {
            Some(r.trace.to_frame()?)
        } else {
            None
        },
        record: r.summary.record,
        frontier: None,
    })
}

impl Runner for ClosedLoopRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunOutput> {
        let setup = match self.setup_of(spec)? {
            Ok(s) => s,
            Err(rec) => return Ok(rec.into()),
        };
        output(
            run_with(&spec.resolved, &setup, &options(spec))?,
            want_trace,
        )
    }

    /// The variants' common prefix simulated once ([`run_variants`]) when the specs differ in
    /// their variant only (else, or when their setup has no calibration, one run after the
    /// other). Each result is [`Runner::run`]'s to the bit.
    fn run_group(&self, specs: &[RunSpec], want_trace: bool) -> Vec<GroupRun> {
        let one_by_one = || super::run_each(self, specs, want_trace);
        let Some(first) = specs.first() else {
            return Vec::new();
        };
        let same_start = |s: &RunSpec| {
            Arc::ptr_eq(&s.resolved, &first.resolved)
                && s.config == first.config
                && s.seed == first.seed
                && s.q0 == first.q0
                && s.scene == first.scene
                && s.variant.ante_family() == first.variant.ante_family()
        };
        if specs.len() < 2 || !specs.iter().all(same_start) {
            return one_by_one();
        }
        let setup = match self.setup_of(first) {
            Ok(Ok(s)) => s,
            _ => return one_by_one(),
        };
        let opts: Vec<RunOptions> = specs.iter().map(options).collect();
        let entries: Vec<&ControllerEntry> = specs.iter().map(|s| s.variant.entry()).collect();
        let keep = |r: RunResult| {
            let wall_s = r.summary.wall_time_s;
            GroupRun {
                out: output(r, want_trace),
                wall_s,
            }
        };
        match run_variants(&first.resolved, &setup, &opts, &entries, keep) {
            Ok(results) => results,
            Err(_) => one_by_one(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cache keeps the most recently used setups: a setup in use stays, the least recently
    /// used goes, and an evicted setup gets a fresh slot (calibrated again when used).
    #[test]
    fn setup_cache_is_bounded_and_keeps_the_recent() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml");
        let sc = Scenario::load(&path).unwrap();
        let scene = sc.scene().unwrap();
        let key = |m: usize| {
            let mut s = scene.clone();
            s.box_mass = 1.0 + m as f64 * 0.125;
            SetupKey::new(&sc, &s, AnteFamily::Thesis)
        };
        let r = ClosedLoopRunner::default();
        let first = r.slot(key(0)).unwrap();
        for m in 1..SETUP_CACHE {
            r.slot(key(m)).unwrap();
        }
        assert_eq!(r.cached_setups(), SETUP_CACHE);
        // key 0 used again: now the most recent, the same slot
        assert!(Arc::ptr_eq(&first, &r.slot(key(0)).unwrap()));
        // one more setup: the least recently used (key 1) goes, key 0 stays
        r.slot(key(SETUP_CACHE)).unwrap();
        assert_eq!(r.cached_setups(), SETUP_CACHE);
        assert!(Arc::ptr_eq(&first, &r.slot(key(0)).unwrap()));
        let again = r.slot(key(1)).unwrap();
        assert!(again.get().is_none(), "an evicted setup gets a fresh slot");
        assert_eq!(r.cached_setups(), SETUP_CACHE);
    }
}
