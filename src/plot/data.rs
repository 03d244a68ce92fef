//! Reading the bench's Parquet outputs for plotting: a thin, defensive wrapper around a polars
//! frame (missing columns are `None`, nulls are NaN), and the discovery of a folder's inputs.

use crate::polars::prelude::*;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// One Parquet table.
#[derive(Clone)]
pub struct Frame {
    df: DataFrame,
}

impl Frame {
    pub fn read(path: &Path) -> Result<Frame> {
        Ok(Frame {
            df: crate::output::read_parquet(path)?,
        })
    }

    pub fn from_frame(df: DataFrame) -> Frame {
        Frame { df }
    }

    /// The polars frame (for the statistics of `compare`).
    pub fn df(&self) -> &DataFrame {
        &self.df
    }

    pub fn height(&self) -> usize {
        self.df.height()
    }

    pub fn has(&self, name: &str) -> bool {
        self.df.column(name).is_ok()
    }

    pub fn names(&self) -> Vec<String> {
        self.df
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// A numeric column as f64 (nulls and non-numeric values: NaN); `None` if missing.
    pub fn f64(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.df.column(name).ok()?;
        let c = c.cast(&DataType::Float64).ok()?;
        let ca = c.f64().ok()?;
        Some(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
    }

    /// A column as strings (nulls: empty); `None` if missing.
    pub fn str(&self, name: &str) -> Option<Vec<String>> {
        let c = self.df.column(name).ok()?;
        let c = c.cast(&DataType::String).ok()?;
        let ca = c.str().ok()?;
        Some(ca.iter().map(|v| v.unwrap_or("").to_string()).collect())
    }

    /// The rows where `keep` is true.
    pub fn filter_rows(&self, keep: &[bool]) -> Frame {
        let mask = BooleanChunked::from_slice("keep".into(), keep);
        Frame {
            df: self.df.filter(&mask).unwrap_or_else(|_| DataFrame::empty()),
        }
    }

    /// Whether the column exists and has at least one finite value.
    pub fn has_values(&self, name: &str) -> bool {
        self.f64(name)
            .is_some_and(|v| v.iter().any(|x| x.is_finite()))
    }
}

/// The arms: trace column prefix and label.
pub const ARMS: [(&str, &str); 2] = [("kuka1", "KUKA 1"), ("kuka2", "KUKA 2")];
/// The world axes of the `_x`/`_y`/`_z` columns.
pub const XYZ: [&str; 3] = ["x", "y", "z"];
/// The time axis label.
pub const T_LABEL: &str = "t (s)";

/// The `outcome` column of a runs table, typed (None where a name is unknown or the column
/// missing).
pub fn outcomes(table: &Frame) -> Vec<Option<crate::outcome::Outcome>> {
    table
        .str("outcome")
        .map(|v| v.iter().map(|s| s.parse().ok()).collect())
        .unwrap_or_else(|| vec![None; table.height()])
}

/// The joint torque limits τ_max of the arm model (URDF effort), per joint.
pub fn torque_limits() -> Vec<f64> {
    crate::model::description::ArmDescription::default_arm()
        .joints
        .iter()
        .map(|j| j.max_torque)
        .collect()
}

/// Values at the given row indices.
pub fn pick(v: &[f64], idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|&i| v[i]).collect()
}

/// The axis column of the direction task's weight.
const DIRECTION_WEIGHT: &str = "gains.direction.weight";

/// One closed-loop run with its labels.
pub struct RunData {
    /// Where the trace came from.
    pub path: PathBuf,
    pub config: String,
    pub variant: String,
    /// Whether the link-4 direction task was on (false when a summary says so, or when the
    /// run's sweep point has `gains.direction.weight` = 0).
    pub direction_task: bool,
    /// Identity of the run apart from its variant (scenario, axis point, configuration, seed):
    /// runs with the same key differ only in the variant.
    pub group: String,
    /// Short label of the group: the configuration and the axis values (`nominal, box_mass=2`).
    pub label: String,
    /// First impact time (s), from the sweep table or the summary, else the first step whose
    /// mode is not `ante`.
    pub t_first_impact: Option<f64>,
    pub seed_index: u64,
    /// The scenario's name (`impact-timing`), empty if unknown.
    pub scenario: String,
    /// The outcome (`lifted`, …), if the table or summary gives it.
    pub outcome: Option<String>,
    /// The sweep axis values of the run (short names: `box_offset_y`), in table order.
    pub axes: Vec<(String, f64)>,
    /// The numeric values of the run's row of runs.parquet (or of its summary.json): metrics,
    /// keys and axes by column name.
    pub numbers: std::collections::BTreeMap<String, f64>,
    /// The trace, read on first use (a sweep may hold many).
    trace: std::cell::OnceCell<Frame>,
}

impl RunData {
    /// The trace (read from `path` on first use; empty, with a printed note, if unreadable).
    pub fn trace(&self) -> &Frame {
        self.trace.get_or_init(|| match Frame::read(&self.path) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("plot: note: {e:#}");
                Frame::from_frame(DataFrame::empty())
            }
        })
    }

    pub fn t(&self) -> Option<Vec<f64>> {
        self.trace().f64("t")
    }

    /// A finite numeric value of the run's table row or summary (a metric such as
    /// `t_full_contact`, or a key such as `seed_index`).
    pub fn number(&self, name: &str) -> Option<f64> {
        self.numbers.get(name).copied().filter(|x| x.is_finite())
    }

    /// The run's identity apart from its variant: scenario, configuration, seed index and axis
    /// values (`impact-timing · nominal · seed 0 · box_offset_y=0.01, box_yaw_deg=2`).
    pub fn identity(&self) -> String {
        let mut parts = Vec::new();
        if !self.scenario.is_empty() {
            parts.push(self.scenario.clone());
        }
        parts.push(self.config.clone());
        if self.numbers.contains_key("seed_index") {
            parts.push(format!("seed {}", self.seed_index));
        }
        if !self.direction_task {
            parts.push("no direction task".into());
        }
        let axes: Vec<String> = self
            .axes
            .iter()
            .map(|(n, v)| format!("{n}={}", fmt_value(*v)))
            .collect();
        if !axes.is_empty() {
            parts.push(axes.join(", "));
        }
        parts.join(" · ")
    }

    /// [`RunData::identity`] and the variant.
    pub fn identity_with_variant(&self) -> String {
        format!("{} · {}", self.identity(), self.variant)
    }

    /// The impact time from the trace's `mode` column (first step not in `ante`).
    pub fn mode_switch_time(&self) -> Option<f64> {
        let t = self.t()?;
        let m = self.trace().str("mode")?;
        m.iter()
            .position(|s| !s.is_empty() && s != "ante")
            .map(|i| t[i])
    }
}

/// A number as short as it reads exactly enough (`0.01`, `-2`, `1.5`).
pub fn fmt_value(v: f64) -> String {
    if v == v.round() && v.abs() < 1e9 {
        format!("{}", v as i64)
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Everything a folder offers to the plots.
pub struct Inputs {
    pub reference: Option<Frame>,
    pub runs: Vec<RunData>,
    /// `runs.parquet` of a sweep.
    pub table: Option<Frame>,
    /// Nominal impact time τ (s).
    pub tau: f64,
    /// Time of the post-impact state (middle knot of the post-impact reference) (s).
    pub t_post_state: f64,
    /// Notes on inputs that could not be read.
    pub notes: Vec<String>,
    /// The metric `outcome_vs_mismatch` draws (default `peak_tau_jump`).
    pub metric: Option<String>,
    /// Setup calibrations (`calibration.parquet` + `calibration.json` of run folders).
    pub calibrations: Vec<CalibrationData>,
    /// The scenario file these inputs are the part of, when `plot` split a folder by file.
    pub scenario: Option<String>,
    /// A sweep's `manifest.json` (the resolved scenario points of every file).
    pub manifest: Option<serde_json::Value>,
    /// `reference.json` next to `reference.parquet`: scenario, timing, the stated direction
    /// values.
    pub reference_about: Option<serde_json::Value>,
}

/// A setup's calibration, as `refspread run` writes it: the nominal run's pad and box angular
/// velocities around the impact and whether the post-impact state was feasible.
pub struct CalibrationData {
    /// The folder's name with the pad side and skin thickness (`skin-2mm: 10 cm pads, 2 mm skin`).
    pub label: String,
    pub pad_side: f64,
    pub skin_thickness: f64,
    pub feasible: bool,
    pub frame: Frame,
    /// The scenario's name (`calibration.json`), empty if unknown.
    pub scenario: String,
    /// The feasibility tolerance on ‖ω_pad − ω_box‖ (rad/s) the calibration applied, if
    /// `calibration.json` states it.
    pub tolerance_angvel: Option<f64>,
}

/// The calibration of a run folder, if it has one.
fn read_calibration(dir: &Path) -> Option<Result<CalibrationData>> {
    let p = dir.join("calibration.parquet");
    if !p.is_file() {
        return None;
    }
    Some((|| {
        let frame = Frame::read(&p)?;
        let json = read_json(&dir.join("calibration.json"));
        let setup = json.as_ref().and_then(|v| v.get("setup"));
        let num = |k: &str| setup.and_then(|s| s.get(k)).and_then(|x| x.as_f64());
        let (pad_side, skin_thickness) = (
            num("pad_side").unwrap_or(f64::NAN),
            num("skin_thickness").unwrap_or(0.0),
        );
        let feasible = json
            .as_ref()
            .and_then(|v| find_bool(v, "feasible"))
            .unwrap_or(true);
        let name = dir.file_name().and_then(|s| s.to_str()).unwrap_or("run");
        let label = format!(
            "{name}: {} cm pads, {} mm skin{}",
            fmt_value(pad_side * 100.0),
            fmt_value(skin_thickness * 1e3),
            if feasible { "" } else { " (infeasible)" }
        );
        let scenario = setup
            .and_then(|s| s.get("scenario"))
            .and_then(|x| x.as_str())
            .unwrap_or_default()
            .to_string();
        let tolerance_angvel = json
            .as_ref()
            .and_then(|v| v.get("tolerances"))
            .and_then(|t| t.get("relative_angvel"))
            .and_then(|x| x.as_f64());
        Ok(CalibrationData {
            label,
            pad_side,
            skin_thickness,
            feasible,
            frame,
            scenario,
            tolerance_angvel,
        })
    })())
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// The first numeric value under `key` anywhere in a JSON document (depth first).
pub fn find_number(v: &serde_json::Value, key: &str) -> Option<f64> {
    match v {
        serde_json::Value::Object(m) => {
            if let Some(x) = m.get(key).and_then(|x| x.as_f64()) {
                return Some(x);
            }
            m.values().find_map(|x| find_number(x, key))
        }
        serde_json::Value::Array(a) => a.iter().find_map(|x| find_number(x, key)),
        _ => None,
    }
}

fn find_bool(v: &serde_json::Value, key: &str) -> Option<bool> {
    match v {
        serde_json::Value::Object(m) => {
            if let Some(x) = m.get(key).and_then(|x| x.as_bool()) {
                return Some(x);
            }
            m.values().find_map(|x| find_bool(x, key))
        }
        _ => None,
    }
}

fn find_str(v: &serde_json::Value, key: &str) -> Option<String> {
    v.get(key).and_then(|x| x.as_str()).map(|s| s.to_string())
}

/// A run folder (`trace.parquet` + optional `summary.json`).
fn read_run_dir(dir: &Path) -> Result<RunData> {
    let path = dir.join("trace.parquet");
    let trace = Frame::read(&path)?;
    let summary = read_json(&dir.join("summary.json"));
    let fallback = dir
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("run")
        .to_string();
    let s = summary.as_ref();
    let config = s.and_then(|v| find_str(v, "config")).unwrap_or(fallback);
    let variant = s
        .and_then(|v| find_str(v, "variant"))
        .unwrap_or_else(|| "open-loop".into());
    let direction_task = s
        .and_then(|v| find_bool(v, "direction_task"))
        .unwrap_or(true);
    let t_first_impact = s.and_then(|v| find_number(v, "t_first_impact"));
    let box_present = s.and_then(|v| find_bool(v, "box_present")).unwrap_or(true);
    let group = format!(
        "{config}{}{}",
        if direction_task {
            ""
        } else {
            " (no direction task)"
        },
        if box_present { "" } else { " (no box)" }
    );
    let numbers: std::collections::BTreeMap<String, f64> = s
        .and_then(|v| v.as_object())
        .map(|m| {
            m.iter()
                .filter_map(|(k, x)| Some((k.clone(), x.as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    // the perturbations `refspread run` takes, when set, are the run's "axes"
    let axes: Vec<(String, f64)> = ["box_offset_x", "box_offset_y", "box_yaw_deg"]
        .iter()
        .filter_map(|&k| Some((k.to_string(), *numbers.get(k)?)))
        .filter(|(_, v)| *v != 0.0 && v.is_finite())
        .collect();
    let mut label = group.clone();
    let mut group = group;
    for (n, v) in &axes {
        label.push_str(&format!(", {n}={}", fmt_value(*v)));
        group.push_str(&format!(" {n}={v}"));
    }
    let mut r = RunData {
        path,
        label,
        config,
        variant,
        direction_task,
        group,
        t_first_impact,
        seed_index: 0,
        scenario: s.and_then(|v| find_str(v, "scenario")).unwrap_or_default(),
        outcome: s.and_then(|v| find_str(v, "outcome")),
        axes,
        numbers,
        trace: std::cell::OnceCell::from(trace),
    };
    if r.t_first_impact.is_none() {
        r.t_first_impact = r.mode_switch_time();
    }
    Ok(r)
}

/// The sweep-axis columns of a runs table (every numeric column that is not a key, metric or
/// outcome column), in table order.
pub fn axis_columns(table: &Frame) -> Vec<String> {
    table
        .names()
        .into_iter()
        .filter(|n| is_axis_column(n) && table.f64(n).is_some())
        .collect()
}

/// Columns of runs.parquet that are not axis columns.
fn is_axis_column(name: &str) -> bool {
    !(crate::sweep::table::KEY_COLUMNS.contains(&name)
        || crate::sweep::METRICS.contains(&name)
        || crate::sweep::frontier::COLUMNS.contains(&name)
        || ["outcome", "error", "qp_failures", "qp_max_iterations"].contains(&name))
}

/// The `run-<index>.parquet` files of a traces folder, by index (none if it is unreadable).
fn sweep_trace_files(dir: &Path) -> Vec<(u64, PathBuf)> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<(u64, PathBuf)> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            let name = p.file_name()?.to_str()?.to_string();
            let idx = name
                .strip_prefix("run-")?
                .strip_suffix(".parquet")?
                .parse()
                .ok()?;
            Some((idx, p))
        })
        .collect();
    files.sort();
    files
}

/// Traces of a sweep folder, labelled from `runs.parquet` (`traces/run-<index>.parquet`).
fn read_sweep_traces(dir: &Path, table: Option<&Frame>) -> Vec<RunData> {
    let files = sweep_trace_files(dir);
    if files.is_empty() {
        return Vec::new();
    }
    let idx_col = table.and_then(|t| t.f64("run_index"));
    let get_s = |name: &str| table.and_then(|t| t.str(name));
    let (configs, variants, scenarios) = (get_s("config"), get_s("variant"), get_s("scenario"));
    let outcomes = get_s("outcome");
    let numeric: Vec<(String, Vec<f64>)> = table
        .map(|t| {
            t.names()
                .into_iter()
                .filter_map(|n| {
                    let v = t.f64(&n)?;
                    // string columns cast to all-NaN: not numeric
                    v.iter().any(|x| x.is_finite()).then_some((n, v))
                })
                .collect()
        })
        .unwrap_or_default();
    let seeds = table.and_then(|t| t.f64("seed_index"));
    let t1 = table.and_then(|t| t.f64("t_first_impact"));
    let axes: Vec<(String, Vec<f64>)> = table
        .map(|t| {
            axis_columns(t)
                .into_iter()
                .filter_map(|n| t.f64(&n).map(|v| (n, v)))
                .collect()
        })
        .unwrap_or_default();
    let mut out = Vec::new();
    for (idx, p) in files {
        let row = idx_col
            .as_ref()
            .and_then(|c| c.iter().position(|&x| x == idx as f64));
        let at = |c: &Option<Vec<String>>| row.and_then(|r| c.as_ref().map(|v| v[r].clone()));
        let config = at(&configs).unwrap_or_else(|| format!("run {idx}"));
        let variant = at(&variants).unwrap_or_else(|| "unknown".into());
        let seed_index = row
            .and_then(|r| seeds.as_ref().map(|s| s[r]))
            .unwrap_or(0.0) as u64;
        let mut group = format!(
            "{} {config} seed {seed_index}",
            at(&scenarios).unwrap_or_default()
        );
        let mut label = config.clone();
        let mut run_axes = Vec::new();
        for (name, v) in &axes {
            if let Some(r) = row {
                if v[r].is_finite() {
                    group.push_str(&format!(" {name}={}", v[r]));
                    let short = axis_short(name);
                    label.push_str(&format!(", {short}={}", fmt_value(v[r])));
                    run_axes.push((short, v[r]));
                }
            }
        }
        let numbers = row
            .map(|r| numeric.iter().map(|(n, v)| (n.clone(), v[r])).collect())
            .unwrap_or_default();
        let mut r = RunData {
            path: p,
            label,
            config,
            variant,
            direction_task: true,
            group,
            t_first_impact: row
                .and_then(|r| t1.as_ref().map(|v| v[r]))
                .filter(|x| x.is_finite()),
            seed_index,
            scenario: at(&scenarios).unwrap_or_default(),
            outcome: at(&outcomes),
            axes: run_axes,
            numbers,
            trace: std::cell::OnceCell::new(),
        };
        if table.is_none() {
            r.t_first_impact = r.mode_switch_time();
        }
        // a sweep point with the direction task's weight at 0 runs without it (Fig D.2;
        // `scenarios/direction-task.toml`)
        if r.numbers.get(DIRECTION_WEIGHT) == Some(&0.0) {
            r.direction_task = false;
        }
        out.push(r);
    }
    out
}

/// Reads what a results folder, a run folder or a folder of run folders holds.
pub fn discover(input: &Path) -> Result<Inputs> {
    if !input.is_dir() {
        anyhow::bail!(
            "{}: expected a results folder or a run folder",
            input.display()
        );
    }
    let mut notes = Vec::new();
    let mut jsons = Vec::new();
    let mut reference = None;
    let mut runs = Vec::new();
    let mut table = None;
    let mut calibrations = Vec::new();
    let mut reference_about = None;
    let mut subdirs: Vec<PathBuf> = std::fs::read_dir(input)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    subdirs.sort();
    for dir in std::iter::once(input.to_path_buf()).chain(subdirs.iter().cloned()) {
        for name in ["manifest.json", "summary.json", "calibration.json"] {
            if let Some(v) = read_json(&dir.join(name)) {
                jsons.push(v);
            }
        }
        let rp = dir.join("reference.parquet");
        if reference.is_none() && rp.is_file() {
            match Frame::read(&rp) {
                Ok(f) => {
                    reference = Some(f);
                    reference_about = read_json(&dir.join("reference.json"));
                }
                Err(e) => notes.push(format!("{e:#}")),
            }
        }
        if dir.join("trace.parquet").is_file() {
            match read_run_dir(&dir) {
                Ok(r) => runs.push(r),
                Err(e) => notes.push(format!("{e:#}")),
            }
        }
        match read_calibration(&dir) {
            Some(Ok(c)) => calibrations.push(c),
            Some(Err(e)) => notes.push(format!("{e:#}")),
            None => {}
        }
    }
    let rp = input.join("runs.parquet");
    if rp.is_file() {
        match Frame::read(&rp) {
            Ok(f) => table = Some(f),
            Err(e) => notes.push(format!("{e:#}")),
        }
    }
    runs.extend(read_sweep_traces(&input.join("traces"), table.as_ref()));
    // the reference's own timing first, then a manifest's or a calibration's
    if let Some(v) = &reference_about {
        jsons.insert(0, v.clone());
    }
    let tau = jsons
        .iter()
        .find_map(|v| find_number(v, "tau"))
        .unwrap_or(1.0);
    let t_post_state = jsons
        .iter()
        .find_map(|v| find_number(v, "post_state_time"))
        .unwrap_or(tau + 0.01);
    let manifest = read_json(&input.join("manifest.json"));
    Ok(Inputs {
        reference,
        runs,
        table,
        tau,
        t_post_state,
        notes,
        metric: None,
        calibrations,
        scenario: None,
        manifest,
        reference_about,
    })
}

/// The unit of a sweep-axis column (`perturbations.box_offset_y` → `m`) from the scenario
/// field table the runs table's axis columns are named after (its schema, like the metric
/// table for the metric columns); `None` for a dimensionless or unknown field.
pub fn axis_unit(column: &str) -> Option<&'static str> {
    let (section, key) = column.rsplit_once('.')?;
    let sec = crate::scenario::SECTIONS.iter().find(|s| {
        s.path == section
            || s.path
                .strip_suffix("<task>")
                .is_some_and(|p| section.starts_with(p))
    })?;
    let unit = sec.fields.iter().find(|f| f.key == key)?.unit;
    (!matches!(unit, "" | "–" | "-")).then_some(unit)
}

/// The short name of a sweep axis: the field name (`box_offset_y`), with the task for the
/// gains (`direction weight`).
pub fn axis_short(column: &str) -> String {
    match column.strip_prefix("gains.") {
        Some(rest) => rest.replace('.', " "),
        None => column.rsplit('.').next().unwrap_or(column).to_string(),
    }
}

/// A sweep axis for a figure: its field name and unit (`box_offset_y (m)`).
pub fn axis_label(column: &str) -> String {
    let short = axis_short(column);
    match axis_unit(column) {
        Some(u) => format!("{short} ({u})"),
        None => short.to_string(),
    }
}

/// The distinct finite values of a column, sorted.
pub fn distinct(v: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    d.dedup();
    d
}
