//! `manifest.json` of a sweep folder: what the sweep is (its resolved scenarios, their
//! [`fingerprint`]), where it stands ([`SweepStatus`]) and where it came from (build, command
//! line, shards).

use super::parts::{chunk_count, shard_runs, CHUNK};
use super::{Plan, SweepOptions, METRICS};
use crate::host::now_utc;
use crate::output::write_bytes_atomic;
use crate::rng::fnv1a;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::Path;

/// Sweep folder format (in manifest.json and the fingerprint).
pub const FORMAT: &str = "refspread-sweep/1";

/// The resolved scenarios of a plan (for the manifest and the fingerprint).
pub(super) fn scenarios_json(plan: &Plan) -> Value {
    Value::Array(
        plan.files
            .iter()
            .enumerate()
            .map(|(f, file)| {
                json!({
                    "name": file.raw.name,
                    "file": file.origin,
                    "axes": file.axes,
                    "configs": plan.configs[f],
                    "runs": file.run_count(),
                    "points": file.points,
                })
            })
            .collect(),
    )
}

/// A fingerprint of the run list (resolved scenarios, order, format; not file paths): resume
/// and merge refuse parts of another sweep.
pub fn fingerprint(plan: &Plan) -> String {
    let mut s = scenarios_json(plan);
    if let Value::Array(a) = &mut s {
        for f in a.iter_mut() {
            f.as_object_mut().map(|o| o.remove("file"));
        }
    }
    let v = json!({ "format": FORMAT, "chunk": CHUNK, "runs": plan.len(), "axis_columns": plan.axis_columns, "scenarios": s });
    format!("{:016x}", fnv1a(v.to_string().as_bytes()))
}

/// Git revision of the source tree this binary was built from (`unknown` without git), with
/// `-dirty` when tracked files differ from it.
pub fn git_revision() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let rev = std::process::Command::new("git")
        .args(["-C", dir, "rev-parse", "HEAD"])
        .output();
    match rev {
        Ok(o) if o.status.success() => {
            let mut r = String::from_utf8_lossy(&o.stdout).trim().to_string();
            let clean = std::process::Command::new("git")
                .args(["-C", dir, "diff", "--quiet", "HEAD"])
                .status()
                .map(|s| s.success())
                .unwrap_or(true);
            if !clean {
                r.push_str("-dirty");
            }
            r
        }
        _ => "unknown".into(),
    }
}

/// Where a sweep folder stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepStatus {
    Running,
    /// Every run of the sweep is in runs.parquet.
    Complete,
    /// This shard's chunks are done; `merge` combines the shards.
    ShardComplete,
    Interrupted,
    /// Some outputs could not be written (`not_written`): `--resume` writes them.
    Incomplete,
}

/// Which shard of a sweep a folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    pub index: usize,
    pub count: usize,
    /// Its runs `[first, end)` (absent in folders written before shards were run-level).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<(usize, usize)>,
}

/// One shard folder a merged sweep came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MergedFrom {
    pub folder: String,
    pub shard: Option<ShardInfo>,
    pub threads: Option<usize>,
    pub git_revision: String,
    pub start_time: String,
    pub end_time: Option<String>,
}

/// `manifest.json` of a sweep folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub sweep: String,
    pub status: SweepStatus,
    pub crate_version: String,
    pub git_revision: String,
    /// Worker threads (None for a merged sweep).
    pub threads: Option<usize>,
    pub start_time: String,
    pub end_time: Option<String>,
    pub command_line: Vec<String>,
    /// [`fingerprint`] of the run list: resume and merge refuse another sweep's parts.
    pub fingerprint: String,
    pub runs: usize,
    pub chunk_size: usize,
    pub chunks: usize,
    pub shard: Option<ShardInfo>,
    pub axis_columns: Vec<String>,
    pub metrics: Vec<String>,
    pub traces: bool,
    /// The resolved scenarios: file, axes, configurations, run count and every point.
    pub scenarios: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged_from: Option<Vec<MergedFrom>>,
    /// The outputs the last invocation could not write (relative to the folder).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub not_written: Vec<String>,
}

/// The manifest of a folder, if it has one.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let p = dir.join("manifest.json");
    if !p.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| {
        format!("{}: not a sweep manifest", p.display())
    })?))
}

pub(super) fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m)? + "\n";
    write_bytes_atomic(&dir.join("manifest.json"), text.as_bytes())
}

impl Manifest {
    /// The manifest of a sweep that starts now (or resumes, keeping its start time).
    pub(super) fn start(
        plan: &Plan,
        opts: &SweepOptions,
        threads: usize,
        fingerprint: String,
        previous: Option<Manifest>,
    ) -> Self {
        let start_time = previous
            .filter(|_| opts.resume)
            .map(|m| m.start_time)
            .unwrap_or_else(now_utc);
        Manifest {
            format: FORMAT.into(),
            sweep: plan.name.clone(),
            status: SweepStatus::Running,
            crate_version: env!("CARGO_PKG_VERSION").into(),
            git_revision: git_revision(),
            threads: Some(threads),
            start_time,
            end_time: None,
            command_line: opts.command_line.clone(),
            fingerprint,
            runs: plan.len(),
            chunk_size: CHUNK,
            chunks: chunk_count(plan.len()),
            shard: opts.shard.map(|(index, count)| ShardInfo {
                index,
                count,
                runs: shard_runs(plan.len(), index, count)
                    .ok()
                    .map(|r| (r.start, r.end)),
            }),
            axis_columns: plan.axis_columns.clone(),
            metrics: METRICS.iter().map(|m| m.to_string()).collect(),
            traces: opts.traces,
            scenarios: scenarios_json(plan),
            merged_from: None,
            not_written: Vec::new(),
        }
    }
}
