//! `refspread report <sweep dir>`: one self-contained HTML page per sweep — no network, no
//! external script, style sheet or font; the figures inline SVG or `data:` URIs.
//!
//! One section per scenario file of the sweep (numbers and figures are never pooled across
//! files): the outcomes per variant with the lifted runs that went through the intermediate
//! timeout apart (`intermediate_timed_out`), the median and p90 of the key metrics with their
//! units from the one metric table, `compare`'s paired differences to the baseline variant with
//! their bootstrap intervals (the same code and numbers as `refspread compare` over the file's
//! runs), the figures `refspread plot` draws for the file, and the most extreme runs, each with
//! the `refspread replay` command that shows it.
//!
//! - [`study`]: the numbers of one file;
//! - [`figures`]: `plot`'s figures, embedded;
//! - [`html`]: the page.

pub mod figures;
pub mod html;
pub mod study;

use crate::plot::data::Frame;
use crate::sweep::compare::CompareOptions;
use anyhow::{bail, Result};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Choices of `refspread report`.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    /// The paired comparison (baseline variant, bootstrap resamples and seed), as `compare`'s.
    pub compare: CompareOptions,
    /// Leave the figures out.
    pub no_figures: bool,
    /// The page's size limit (bytes): figures that would pass it are left out, and listed
    /// ([`DEFAULT_MAX_BYTES`] when 0).
    pub max_bytes: usize,
}

/// The default size limit of a page: 20 MB.
pub const DEFAULT_MAX_BYTES: usize = 20_000_000;

/// What the page is about, beside its numbers.
pub struct Sweep {
    /// The sweep's name (its manifest's, else the folder's).
    pub name: String,
    /// The folder as the user named it (in the printed commands).
    pub dir_arg: String,
    pub opts: CompareOptions,
    /// The page's size limit (bytes).
    pub max_bytes: usize,
    /// `(label, HTML)` rows of the page's head table.
    pub about: Vec<(&'static str, String)>,
    /// Shown at the top (an unfinished sweep, unreadable inputs).
    pub warnings: Vec<String>,
    /// The scenario files, in run order.
    pub files: Vec<String>,
    /// The file each scenario was read from (the manifest's).
    paths: BTreeMap<String, String>,
    /// Whether the sweep was recorded with `--traces`, and which run indices have one.
    traced: bool,
    traces: BTreeSet<u64>,
    /// The sweep's command line (the manifest's; empty if unknown).
    command: String,
}

impl Sweep {
    /// The path of a scenario's file, if the manifest says.
    pub fn file_of(&self, scenario: &str) -> Option<&str> {
        self.paths.get(scenario).map(String::as_str)
    }

    pub fn has_trace(&self, run_index: u64) -> bool {
        self.traces.contains(&run_index)
    }

    /// What `replay` needs, said once per table.
    pub fn trace_note(&self) -> String {
        if self.traced {
            "<code>refspread replay</code> reads the run's trace, which this sweep recorded (<code>--traces</code>).".into()
        } else {
            let again = self
                .command_line()
                .map(|c| format!(": run it again with <code>--traces</code> (<code>{} --traces</code>) to replay these runs", crate::replay::html_escape(&c)))
                .unwrap_or_else(|| ": sweep again with <code>--traces</code> to replay these runs".into());
            format!("<code>refspread replay</code> needs the run's trace, and this sweep was recorded without <code>--traces</code>{again}.")
        }
    }

    fn command_line(&self) -> Option<String> {
        Some(self.command.clone()).filter(|c| !c.is_empty())
    }
}

/// The manifest's value at `key` as text.
fn text(m: &Value, key: &str) -> Option<String> {
    match m.get(key)? {
        Value::String(s) => Some(s.clone()),
        Value::Null => None,
        v => Some(v.to_string()),
    }
}

/// The run indices of a traces folder (`run-<index>.parquet`).
fn trace_indices(dir: &Path) -> BTreeSet<u64> {
    std::fs::read_dir(dir.join("traces"))
        .map(|rd| {
            rd.filter_map(|e| {
                let n = e.ok()?.file_name().into_string().ok()?;
                n.strip_prefix("run-")?
                    .strip_suffix(".parquet")?
                    .parse()
                    .ok()
            })
            .collect()
        })
        .unwrap_or_default()
}

/// The page of the sweep folder `dir` (to be written to `out`), with the number of figures it
/// embeds.
pub fn build(dir: &Path, out: &Path, opts: &ReportOptions) -> Result<(String, usize)> {
    let runs = dir.join("runs.parquet");
    if !runs.is_file() {
        let why = if dir.join("parts").is_dir() {
            " (a shard or an unfinished sweep: `refspread merge` its shards, or `sweep --resume` it)"
        } else {
            ""
        };
        bail!(
            "{}: no runs table: expected the results folder of a sweep{why}",
            runs.display()
        );
    }
    let table = Frame::read(&runs)?;
    if table.height() == 0 {
        bail!("{}: the runs table is empty", runs.display());
    }
    let manifest: Value = std::fs::read_to_string(dir.join("manifest.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let files = study::scenario_names(&table)?;
    let studies = files
        .iter()
        .map(|name| study::study_file(name, &study::file_rows(&table, name)?, &opts.compare))
        .collect::<Result<Vec<_>>>()?;
    let mut sweep = describe(dir, &manifest, files, &opts.compare);
    sweep.max_bytes = if opts.max_bytes == 0 {
        DEFAULT_MAX_BYTES
    } else {
        opts.max_bytes
    };
    if opts.no_figures {
        return Ok((
            html::page(&sweep, &studies, &figures::Figures::default()),
            0,
        ));
    }
    let mut figs = figures::draw(dir, out, &sweep.files)?;
    // the figures share what the page without them leaves of the limit (with 2 % for their
    // captions and the notes on those left out)
    let bare = figures::Figures {
        skipped: figs.skipped.clone(),
        notes: figs.notes.clone(),
        pooled: figs.pooled,
        ..Default::default()
    };
    let tables = html::page(&sweep, &studies, &bare).len();
    figs.fit(
        &sweep.files,
        (sweep.max_bytes * 98 / 100).saturating_sub(tables),
    );
    Ok((html::page(&sweep, &studies, &figs), figs.kept()))
}

/// What the manifest says about the sweep.
fn describe(dir: &Path, m: &Value, files: Vec<String>, opts: &CompareOptions) -> Sweep {
    let esc = crate::replay::html_escape;
    let mut about = Vec::new();
    let mut warnings = Vec::new();
    if m.is_null() {
        warnings.push(format!(
            "{}: no readable manifest.json: the sweep's provenance is unknown",
            dir.join("manifest.json").display()
        ));
    }
    match text(m, "status").as_deref() {
        Some("complete") | None => {}
        Some(s) => warnings.push(format!(
            "the manifest says the sweep is `{s}`: the page shows the runs of runs.parquet only"
        )),
    }
    let command = m
        .get("command_line")
        .and_then(Value::as_array)
        .map(|a| {
            let mut words: Vec<String> = a
                .iter()
                .filter_map(|w| w.as_str().map(str::to_string))
                .collect();
            if let Some(first) = words.first_mut() {
                // the program as a user types it
                if Path::new(first.as_str())
                    .file_name()
                    .is_some_and(|f| f == "refspread")
                {
                    *first = "refspread".into();
                }
            }
            words.join(" ")
        })
        .unwrap_or_default();
    if !command.is_empty() {
        about.push(("command", format!("<code>{}</code>", esc(&command))));
    }
    let when = match (text(m, "start_time"), text(m, "end_time")) {
        (Some(a), Some(b)) => Some(format!("{a} – {b}")),
        (Some(a), None) => Some(a),
        _ => None,
    };
    if let Some(w) = when {
        about.push(("run", esc(&w)));
    }
    let build: Vec<String> = [
        ("refspread ", "crate_version"),
        ("git ", "git_revision"),
        ("threads: ", "threads"),
    ]
    .iter()
    .filter_map(|(l, k)| text(m, k).map(|v| format!("{l}{}", esc(&v))))
    .collect();
    if !build.is_empty() {
        about.push(("build", build.join(" · ")));
    }
    let paths = m
        .get("scenarios")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|s| Some((text(s, "name")?, text(s, "file")?)))
                .collect()
        })
        .unwrap_or_default();
    let traces = trace_indices(dir);
    let traced = m
        .get("traces")
        .and_then(Value::as_bool)
        .unwrap_or(!traces.is_empty());
    Sweep {
        name: text(m, "sweep").unwrap_or_else(|| {
            dir.file_name().map_or_else(
                || dir.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        }),
        dir_arg: dir.display().to_string(),
        opts: opts.clone(),
        max_bytes: DEFAULT_MAX_BYTES,
        about,
        warnings,
        files,
        paths,
        traced,
        traces,
        command,
    }
}

/// Writes the page of `dir` to `out` (atomically); returns its size in bytes and the number of
/// figures it embeds.
pub fn write(dir: &Path, out: &Path, opts: &ReportOptions) -> Result<(usize, usize)> {
    let (page, figures) = build(dir, out, opts)?;
    crate::output::write_bytes_atomic(out, page.as_bytes())?;
    Ok((page.len(), figures))
}
