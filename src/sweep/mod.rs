//! Sweeps: scenario files expanded into an ordered run list, run in parallel (rayon) with
//! deterministic seeds, written as Parquet tables in batches, resumable, shardable.
//!
//! - [`Plan`]: the ordered run list (scenario file × axis point × configuration × seed ×
//!   variant), built before any parallelism;
//! - [`Runner`]: what one run does (pluggable: [`default_runner`] is the closed loop,
//!   [`synthetic::SyntheticRunner`] a stand-in for tests);
//! - [`exec::run_sweep`]: execution ([`exec`]), the part files and their assembly
//!   ([`parts`]), the folder's [`manifest`], resume ([`resume`]); [`merge::merge`]: shards
//!   combined.
//!
//! Seeds: a run's perturbation is drawn from `seed = mix(scenario seed, seed index)` — the same
//! draw for every variant, configuration and axis point of that seed index (common random
//! numbers, so variants are compared on identical perturbations); anything else random inside a
//! run uses `run_seed = mix(mix(scenario seed, RUN_DOMAIN), run index)`.

pub mod closed_loop;
pub mod compare;
pub mod exec;
pub mod frontier;
pub mod lock;
pub mod manifest;
pub mod merge;
pub mod parts;
pub mod progress;
pub mod regression;
pub mod resume;
pub use crate::rng;
pub mod synthetic;
pub mod table;

use crate::control::Variant;
use crate::model::{VecJ, NJ};
use crate::scenario::{Scenario, ScenarioFile};
use crate::scene::SceneConfig;
use anyhow::{bail, Result};
use nalgebra::Vector3;
use std::sync::Arc;

pub use crate::sim::{QpSummary, RunRecord};
pub use exec::{in_run, run_sweep, NotWritten, SweepOptions, SweepSummary, WriteFailure};
pub use manifest::{fingerprint, read_manifest, Manifest, SweepStatus};
pub use merge::merge;
pub use parts::{chunk_count, shard_runs, span, CHUNK};

/// The metric columns of `runs.parquet`, in order (fixed whatever the outcomes; null where a
/// metric does not apply): the names of [`crate::sim::METRIC_TABLE`].
pub const METRICS: [&str; crate::sim::metrics::METRIC_COUNT] = crate::sim::METRIC_NAMES;

/// Everything one run needs, resolved.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// Index in the sweep's run list (0-based, over all scenario files).
    pub run_index: usize,
    /// Scenario name (the file's `name`).
    pub scenario: String,
    /// Axis values of this run's point, `(field path, value)` in axis order.
    pub axes: Vec<(String, f64)>,
    /// Initial configuration name.
    pub config: String,
    /// Seed index `0..seeds`.
    pub seed_index: u64,
    /// Perturbation seed `mix(scenario seed, seed index)`.
    pub seed: u64,
    /// Per-run seed `mix(mix(scenario seed, RUN_DOMAIN), run index)` for any other randomness.
    pub run_seed: u64,
    /// Controller variant.
    pub variant: Variant,
    /// The resolved scenario of this point.
    pub resolved: Arc<Scenario>,
    /// Initial joint angles (rad): the named configuration plus the random joint perturbation.
    pub q0: [VecJ; 2],
    /// The scene: the point's setup with its box pose offsets plus the random box perturbation.
    pub scene: SceneConfig,
}

/// What a run produced: its record (the tables' outcome, `error`, metrics and QP columns) and,
/// when asked, its trace (written to `traces/run-<index>.parquet` with `--traces`). The sweep
/// itself records [`crate::outcome::Outcome::Error`] (the runner returned an error) and
/// [`crate::outcome::Outcome::Panicked`], and measures the wall time around [`Runner::run`].
#[derive(Debug)]
pub struct RunOutput {
    pub record: RunRecord,
    pub trace: Option<crate::polars::prelude::DataFrame>,
    /// The search of a `[frontier]` file's item ([`frontier::run_item`]; None for a run).
    pub frontier: Option<frontier::FrontierRecord>,
}

impl From<RunRecord> for RunOutput {
    /// A record without a trace.
    fn from(record: RunRecord) -> Self {
        RunOutput {
            record,
            trace: None,
            frontier: None,
        }
    }
}

/// One run. Must be a deterministic function of the spec (no clock, no thread identity) and
/// single-threaded; the sweep runs many at once. Panics are caught.
pub trait Runner: Sync {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunOutput>;

    /// The runs of `specs`, which share a [`Plan::prefix_key`] (the variants of one point,
    /// configuration and seed index, of one ante-impact family), in order: each result must
    /// be what [`Runner::run`] gives for its spec. A runner may simulate their common prefix
    /// once. Default: one [`Runner::run`] after the other.
    fn run_group(&self, specs: &[RunSpec], want_trace: bool) -> Vec<GroupRun> {
        run_each(self, specs, want_trace)
    }
}

/// The specs one [`Runner::run`] after the other, each with its own wall time (the default
/// [`Runner::run_group`], and a runner's fallback when it cannot share a prefix).
pub fn run_each<R: Runner + ?Sized>(
    runner: &R,
    specs: &[RunSpec],
    want_trace: bool,
) -> Vec<GroupRun> {
    specs
        .iter()
        .map(|s| {
            let start = std::time::Instant::now();
            let out = runner.run(s, want_trace);
            GroupRun {
                out,
                wall_s: start.elapsed().as_secs_f64(),
            }
        })
        .collect()
}

/// One result of [`Runner::run_group`] and the run's own wall time (s; its share of a
/// shared prefix included): the sweep splits the group's wall time in these proportions.
#[derive(Debug)]
pub struct GroupRun {
    pub out: Result<RunOutput>,
    pub wall_s: f64,
}

/// Runs whose keys are equal may share a simulated prefix ([`Plan::prefix_key`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrefixKey {
    pub file: usize,
    pub point: usize,
    pub config: usize,
    pub seed_index: u64,
    /// The controller's ante-impact family.
    pub family: crate::control::AnteFamily,
}

impl PrefixKey {
    /// The same initial state and inputs (all but the controller: any family).
    pub fn same_start(&self, other: &PrefixKey) -> bool {
        (self.file, self.point, self.config, self.seed_index)
            == (other.file, other.point, other.config, other.seed_index)
    }
}

/// The runner `refspread sweep` uses: the closed loop of `src/sim/`
/// ([`closed_loop::ClosedLoopRunner`]: the full closed-loop box lift).
pub fn default_runner() -> Result<Box<dyn Runner>> {
    Ok(Box::new(closed_loop::ClosedLoopRunner::default()))
}

/// Position of a run in its file's expansion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunKey {
    pub file: usize,
    pub point: usize,
    pub config: usize,
    pub seed_index: u64,
    pub variant: usize,
}

/// An ordered run list.
#[derive(Debug)]
pub struct Plan {
    /// Sweep name (output folder `results/<name>/`).
    pub name: String,
    pub files: Vec<ScenarioFile>,
    /// The resolved scenario of each file's points.
    pub scenarios: Vec<Vec<Arc<Scenario>>>,
    /// Configurations run per file.
    pub configs: Vec<Vec<String>>,
    /// Union of the axis paths of all files (columns of runs.parquet), in first-seen order.
    pub axis_columns: Vec<String>,
    /// Offsets: runs of file `f` are `offsets[f]..offsets[f + 1]`.
    offsets: Vec<usize>,
}

impl Plan {
    /// Expand validated scenario files into a run list. Order: file (as given), axis point
    /// (last axis fastest), configuration, seed index, variant.
    pub fn new(name: Option<String>, files: Vec<ScenarioFile>) -> Result<Plan> {
        if files.is_empty() {
            bail!("no scenario files: expected at least one");
        }
        let name = match name {
            Some(n) => n,
            None => files
                .iter()
                .map(|f| f.raw.name.clone())
                .collect::<Vec<_>>()
                .join("+"),
        };
        if name.is_empty() || name.contains('/') || name.starts_with('.') {
            bail!("sweep name {name:?}: expected a folder name");
        }
        let mut axis_columns: Vec<String> = Vec::new();
        let mut offsets = vec![0];
        let mut scenarios = Vec::new();
        let mut configs = Vec::new();
        for f in &files {
            for a in &f.axes {
                if !axis_columns.contains(&a.path) {
                    axis_columns.push(a.path.clone());
                }
            }
            offsets.push(offsets.last().unwrap() + f.run_count());
            scenarios.push(
                f.points
                    .iter()
                    .map(|p| Arc::new(p.scenario.clone()))
                    .collect(),
            );
            configs.push(f.points[0].scenario.run_configs());
        }
        Ok(Plan {
            name,
            files,
            scenarios,
            configs,
            axis_columns,
            offsets,
        })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The key of run `i`.
    pub fn key(&self, i: usize) -> RunKey {
        let file = self.offsets.partition_point(|&o| o <= i) - 1;
        let s = &self.scenarios[file][0];
        let (nv, ns, nc) = (s.variants.len(), s.seeds as usize, self.configs[file].len());
        let mut r = i - self.offsets[file];
        let variant = r % nv;
        r /= nv;
        let seed_index = (r % ns) as u64;
        r /= ns;
        let config = r % nc;
        r /= nc;
        RunKey {
            file,
            point: r,
            config,
            seed_index,
            variant,
        }
    }

    /// The axis values of run `i`, one per [`Plan::axis_columns`] entry (None: not an axis of
    /// its file).
    pub fn axis_values(&self, i: usize) -> Vec<Option<f64>> {
        let k = self.key(i);
        let vals = &self.files[k.file].points[k.point].values;
        self.axis_columns
            .iter()
            .map(|c| vals.iter().find(|(p, _)| p == c).map(|v| v.1))
            .collect()
    }

    /// Seeds of run `i`: (perturbation seed, run seed).
    pub fn seeds(&self, i: usize) -> (u64, u64) {
        let k = self.key(i);
        let root = self.scenarios[k.file][k.point].seed;
        (
            rng::mix(root, k.seed_index),
            rng::mix(rng::mix(root, rng::RUN_DOMAIN), i as u64),
        )
    }

    /// Scenario name, configuration and variant of run `i`.
    pub fn labels(&self, i: usize) -> (&str, &str, Variant) {
        let k = self.key(i);
        let s = &self.scenarios[k.file][k.point];
        (
            &s.name,
            &self.configs[k.file][k.config],
            s.variants[k.variant],
        )
    }

    /// Which runs may share a simulated prefix: the variants of one axis point, configuration
    /// and seed index (the same scenario, initial state, box pose and fault seed) whose
    /// controllers are of one ante-impact family ([`crate::control::AnteFamily`]); `None` for
    /// the items of a `[frontier]` file (searches). The one place the grouping is decided.
    pub fn prefix_key(&self, i: usize) -> Option<PrefixKey> {
        let k = self.key(i);
        if self.files[k.file].raw.frontier.is_some() {
            return None;
        }
        let variant = self.scenarios[k.file][k.point].variants[k.variant];
        Some(PrefixKey {
            file: k.file,
            point: k.point,
            config: k.config,
            seed_index: k.seed_index,
            family: variant.ante_family(),
        })
    }

    /// Whether a file of the plan has a `[frontier]` search (its items are searches; the tables
    /// get the frontier columns).
    pub fn has_frontier(&self) -> bool {
        self.files.iter().any(|f| f.raw.frontier.is_some())
    }

    /// The resolved spec of run `i` (initial configuration and scene perturbed).
    pub fn spec(&self, i: usize) -> Result<RunSpec> {
        let k = self.key(i);
        let resolved = self.scenarios[k.file][k.point].clone();
        let config = self.configs[k.file][k.config].clone();
        let (seed, run_seed) = self.seeds(i);
        let (q0, scene) = perturbed(&resolved, &config, seed)?;
        Ok(RunSpec {
            run_index: i,
            scenario: resolved.name.clone(),
            axes: self.files[k.file].points[k.point].values.clone(),
            config,
            seed_index: k.seed_index,
            seed,
            run_seed,
            variant: resolved.variants[k.variant],
            resolved,
            q0,
            scene,
        })
    }
}

/// The initial configuration `config` plus the random joint perturbation of `seed`, and the
/// scene with its box pose offsets plus the random box perturbation.
pub(crate) fn perturbed(
    resolved: &Scenario,
    config: &str,
    seed: u64,
) -> Result<([VecJ; 2], SceneConfig)> {
    let d = rng::draw(&resolved.perturbations, seed);
    let mut q0 = resolved.initial_q(config)?;
    for (a, q) in q0.iter_mut().enumerate() {
        for j in 0..NJ {
            q[j] += d.dq_deg[a][j].to_radians();
        }
    }
    let mut scene = resolved.scene()?;
    scene.box_offset += Vector3::new(d.box_offset[0], d.box_offset[1], d.box_offset[2]);
    scene.box_yaw += d.box_yaw_deg.to_radians();
    Ok((q0, scene))
}
