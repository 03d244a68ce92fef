//! Where a replayed run comes from: a run folder (`refspread run --out`) or one run of a sweep
//! folder recorded with `--traces`.

use super::{find_scenario, Markers};
use crate::control::Variant;
use crate::outcome::Outcome;
use crate::plot::data::Frame;
use crate::scenario::Scenario;
use crate::scene::SceneConfig;
use crate::sweep::read_manifest;
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Who a run is.
#[derive(Clone, Debug)]
pub struct Identity {
    pub scenario: String,
    pub config: String,
    pub seed: Option<String>,
    pub variant: Variant,
    pub outcome: Outcome,
    /// The folder (and run index) it was read from.
    pub source: String,
}

impl Identity {
    pub fn to_json(&self) -> Value {
        json!({
            "scenario": self.scenario,
            "config": self.config,
            "seed": self.seed,
            "variant": self.variant.as_str(),
            "outcome": self.outcome.as_str(),
            "source": self.source,
        })
    }

    pub fn title(&self) -> String {
        format!(
            "replay: {} / {} / {} / {}",
            self.scenario, self.config, self.variant, self.outcome
        )
    }
}

/// One run to replay, fully resolved (nothing is read from it but the trace afterwards).
#[derive(Clone, Debug)]
pub struct RunSource {
    /// For messages.
    pub label: String,
    pub trace_path: PathBuf,
    pub identity: Identity,
    pub markers: Markers,
    pub scene: SceneConfig,
}

fn no_trace(dir: &Path, what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: {what}: nothing to replay. A run folder needs trace.parquet (`refspread run … --out {}`); \
         a sweep needs its per-run traces (`refspread sweep … --traces`)",
        dir.display(),
        dir.display()
    )
}

fn no_sweep_trace(dir: &Path, what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: {what}: nothing to replay. Record the sweep's per-run traces with \
         `refspread sweep … --traces --out {}`",
        dir.display(),
        dir.display()
    )
}

fn num(v: &Value, key: &str) -> f64 {
    v.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// A variant or outcome name (`key` of `what`), typed.
fn named<T: std::str::FromStr>(text: &str, key: &str, what: &str) -> Result<T>
where
    T::Err: std::fmt::Display,
{
    text.parse()
        .map_err(|e| anyhow::anyhow!("{what}: `{key}`: {e}"))
}

fn text(v: &Value, key: &str) -> String {
    match v.get(key) {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None => String::new(),
        Some(x) => x.to_string(),
    }
}

/// A run folder: `trace.parquet` and `summary.json`; the scenario is `scenario` or found by
/// the summary's name under `scenario_dirs`.
pub fn load_run_dir(
    dir: &Path,
    scenario: Option<&Path>,
    scenario_dirs: &[PathBuf],
) -> Result<RunSource> {
    if !dir.is_dir() {
        bail!("{}: not a folder", dir.display());
    }
    if dir.join("manifest.json").is_file() {
        bail!(
            "{}: a sweep folder: pick one of its runs with --run <run_index> (recorded with `refspread sweep … --traces`)",
            dir.display()
        );
    }
    let trace_path = dir.join("trace.parquet");
    if !trace_path.is_file() {
        return Err(no_trace(dir, "no trace.parquet"));
    }
    let sp = dir.join("summary.json");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(&sp)
            .with_context(|| format!("{}: cannot read summary.json", dir.display()))?,
    )
    .with_context(|| format!("{}: not a run summary", sp.display()))?;
    let name = text(&summary, "scenario");
    let sc = find_scenario(&name, scenario, scenario_dirs)
        .with_context(|| format!("{}: scenario of the run", dir.display()))?;
    let scene = scene_of(&sc, summary.get("box_present").and_then(Value::as_bool))?;
    Ok(RunSource {
        label: dir.display().to_string(),
        trace_path,
        identity: Identity {
            scenario: name,
            config: text(&summary, "config"),
            seed: None,
            variant: named(
                &text(&summary, "variant"),
                "variant",
                &sp.display().to_string(),
            )?,
            outcome: named(
                &text(&summary, "outcome"),
                "outcome",
                &sp.display().to_string(),
            )?,
            source: dir.display().to_string(),
        },
        markers: Markers {
            t_first_impact: num(&summary, "t_first_impact"),
            tau: sc.timing.tau,
            t_full_contact: num(&summary, "t_full_contact"),
            t_enter_post: num(&summary, "t_enter_post"),
        },
        scene,
    })
}

fn scene_of(sc: &Scenario, box_present: Option<bool>) -> Result<SceneConfig> {
    let mut scene = sc.scene()?;
    if let Some(b) = box_present {
        scene.box_present = b;
    }
    Ok(scene)
}

/// The rows of a sweep's runs.parquet.
struct Runs {
    frame: Frame,
    index: Vec<f64>,
}

impl Runs {
    fn read(dir: &Path) -> Result<Runs> {
        let p = dir.join("runs.parquet");
        if !p.is_file() {
            bail!("{}: no runs.parquet (an unfinished sweep?)", dir.display());
        }
        let frame = Frame::read(&p)?;
        let index = frame
            .f64("run_index")
            .with_context(|| format!("{}: no run_index column", p.display()))?;
        Ok(Runs { frame, index })
    }

    fn row(&self, run: usize) -> Option<usize> {
        self.index.iter().position(|x| *x == run as f64)
    }

    fn str(&self, name: &str, row: usize) -> String {
        self.frame
            .str(name)
            .map(|v| v[row].clone())
            .unwrap_or_default()
    }

    fn f64(&self, name: &str, row: usize) -> f64 {
        self.frame.f64(name).map(|v| v[row]).unwrap_or(f64::NAN)
    }
}

/// Run `run` of the sweep folder `dir` (recorded with `--traces`).
pub fn load_sweep_run(dir: &Path, run: usize) -> Result<RunSource> {
    let manifest = read_manifest(dir)?.ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no manifest.json: not a sweep folder (for a run folder, omit --run)",
            dir.display()
        )
    })?;
    if !manifest.traces {
        return Err(no_sweep_trace(
            dir,
            "the sweep was not recorded with --traces",
        ));
    }
    let runs = Runs::read(dir)?;
    let row = runs.row(run).with_context(|| {
        format!(
            "{}: no run {run} in runs.parquet ({} runs)",
            dir.display(),
            runs.index.len()
        )
    })?;
    let trace_path = dir.join("traces").join(format!("run-{run:06}.parquet"));
    if !trace_path.is_file() {
        return Err(no_sweep_trace(
            dir,
            &format!("no traces/run-{run:06}.parquet (run {run} was not recorded with --traces)"),
        ));
    }
    let scenario_name = runs.str("scenario", row);
    let axes: Vec<(String, f64)> = manifest
        .axis_columns
        .iter()
        .map(|c| (c.clone(), runs.f64(c, row)))
        .collect();
    let sc = manifest_scenario(dir, &manifest.scenarios, &scenario_name, &axes)?;
    let scene = scene_of(&sc, None)?;
    let seed = runs.str("seed", row);
    let seed_index = runs.str("seed_index", row);
    let what = format!("{} run {run}", dir.join("runs.parquet").display());
    Ok(RunSource {
        label: format!("{} run {run}", dir.display()),
        trace_path,
        identity: Identity {
            scenario: scenario_name,
            config: runs.str("config", row),
            seed: Some(format!("{seed} (index {seed_index})")),
            variant: named(&runs.str("variant", row), "variant", &what)?,
            outcome: named(&runs.str("outcome", row), "outcome", &what)?,
            source: format!("{} run {run}", dir.display()),
        },
        markers: Markers {
            t_first_impact: runs.f64("t_first_impact", row),
            tau: sc.timing.tau,
            t_full_contact: runs.f64("t_full_contact", row),
            t_enter_post: runs.f64("t_enter_post", row),
        },
        scene,
    })
}

/// The resolved scenario of the manifest point of `name` with these axis values.
fn manifest_scenario(
    dir: &Path,
    scenarios: &Value,
    name: &str,
    axes: &[(String, f64)],
) -> Result<Scenario> {
    let files = scenarios.as_array().map(Vec::as_slice).unwrap_or_default();
    for f in files {
        if f.get("name").and_then(Value::as_str) != Some(name) {
            continue;
        }
        let points = f.get("points").and_then(Value::as_array);
        for p in points.map(Vec::as_slice).unwrap_or_default() {
            let values = p.get("values").and_then(Value::as_array);
            let matches = values
                .map(Vec::as_slice)
                .unwrap_or_default()
                .iter()
                .all(|v| {
                    let path = v.get(0).and_then(Value::as_str).unwrap_or("");
                    let x = v.get(1).and_then(Value::as_f64).unwrap_or(f64::NAN);
                    axes.iter()
                        .any(|(c, y)| c == path && (x - y).abs() <= 1e-12 * x.abs().max(1.0))
                });
            if matches {
                let s = p.get("scenario").cloned().unwrap_or(Value::Null);
                return serde_json::from_value(s).with_context(|| {
                    format!("{}: manifest.json: scenario `{name}` point", dir.display())
                });
            }
        }
    }
    bail!(
        "{}: manifest.json has no point of scenario `{name}` with axis values {axes:?}",
        dir.display()
    )
}

/// The run paired with `run` in variant `variant` (same scenario, point, configuration and
/// seed).
pub fn sweep_pair(dir: &Path, run: usize, variant: Variant) -> Result<usize> {
    let runs = Runs::read(dir)?;
    let row = runs
        .row(run)
        .with_context(|| format!("{}: no run {run} in runs.parquet", dir.display()))?;
    let manifest = read_manifest(dir)?.context("no manifest.json")?;
    let mut keys: Vec<String> = vec!["scenario".into(), "config".into(), "seed_index".into()];
    keys.extend(manifest.axis_columns.iter().cloned());
    let cols: Vec<Vec<String>> = keys
        .iter()
        .map(|k| runs.frame.str(k).unwrap_or_default())
        .collect();
    let variants = runs.frame.str("variant").unwrap_or_default();
    let variant = variant.as_str();
    let mut seen: Vec<String> = Vec::new();
    for r in 0..runs.index.len() {
        let same = cols.iter().all(|c| c.get(r) == c.get(row));
        if !same {
            continue;
        }
        if variants.get(r).map(String::as_str) == Some(variant) {
            return Ok(runs.index[r] as usize);
        }
        if let Some(v) = variants.get(r) {
            seen.push(v.clone());
        }
    }
    bail!(
        "{}: run {run} has no paired run of variant `{variant}` (paired variants: {})",
        dir.display(),
        seen.join(", ")
    )
}
