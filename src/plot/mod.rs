//! `refspread plot`: the paper figures of the bench (thesis chapter 4, Figs 2.3/2.4, 3.14, D.1/D.2
//! and sweep summaries), drawn with plotters from the Parquet outputs only (never running the
//! simulator).
//!
//! Layers, each using only those above it (no import cycle):
//!
//! - [`canvas`]: the drawing library (figures of panels, lines, bars, boxes, intervals, marker
//!   lines, a legend strip and a mode bar) rendered to PNG and SVG, with the bundled font;
//! - [`catalog`]: the figure kinds (file stem, thesis figure, caption) in one table;
//! - [`palette`]: the fixed colours of outcomes, variants and modes;
//! - [`data`]: reading the outputs (`reference.parquet`, run folders, sweep folders);
//!   [`files`]: the scenario files they come from (one folder of figures per file);
//! - [`select`]: which runs a figure draws; [`markers`]: the impact instants every impact
//!   figure marks;
//! - one module per figure family ([`reference`], [`tracking`], [`velocity`], [`modes`],
//!   [`peaking`], [`summary`], [`torques`], [`contact`], [`paired`], [`mismatch`],
//!   [`robustness`], [`skin`], the envelope's [`metric_map`], [`frontier`] and
//!   [`input_peaks`]), and [`build`], the dispatch from a kind to its builder.

pub mod box_tracking;
pub mod build;
pub mod canvas;
pub mod catalog;
pub mod contact;
pub mod data;
pub mod files;
pub mod frontier;
pub mod impact_map;
pub mod input_peaks;
pub mod intermediate;
pub mod markers;
pub mod metric_map;
pub mod mismatch;
pub mod modes;
pub mod paired;
pub mod palette;
pub mod peaking;
pub mod reference;
pub mod robustness;
pub mod select;
pub mod skin;
pub mod summary;
pub mod torques;
pub mod tracking;
pub mod transition;
pub mod velocity;

pub use canvas::{register_fonts, Format, FONT_BYTES};
pub use catalog::{FigureKind, FIGURES};

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// What [`plot_dir_report`] did.
#[derive(Debug, Default)]
pub struct Report {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Figures not drawn: `(figure name, reason)`.
    pub skipped: Vec<(String, String)>,
    /// Inputs that could not be read.
    pub notes: Vec<String>,
}

/// Choices of `refspread plot`.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The metric `outcome_vs_mismatch` (default `peak_tau_jump`) and `metric_map` (default
    /// `peak_tau_ratio`; also `lifted`, `lifted_without_timeout`) draw: a column of
    /// runs.parquet, [`crate::sweep::METRICS`].
    pub metric: Option<String>,
    /// The robustness map's axes (default: the sweep's first two) and baseline variant
    /// (default `no-rs`).
    pub map_x: Option<String>,
    pub map_y: Option<String>,
    pub map_baseline: Option<String>,
    /// The statistic `metric_map` draws per cell (`median`, `p90`, `max`; default median).
    pub stat: Option<String>,
}

/// Draws every figure the folder's inputs allow into `out`; prints a note per skipped figure.
pub fn plot_dir(input: &Path, out: &Path, format: Format) -> Result<Vec<PathBuf>> {
    plot_dir_with(input, out, format, &Options::default())
}

/// [`plot_dir`] with [`Options`].
pub fn plot_dir_with(
    input: &Path,
    out: &Path,
    format: Format,
    opts: &Options,
) -> Result<Vec<PathBuf>> {
    let r = plot_dir_report_with(input, out, format, opts)?;
    for n in &r.notes {
        eprintln!("plot: note: {n}");
    }
    for (name, why) in &r.skipped {
        eprintln!("plot: skipped {name}: {why}");
    }
    Ok(r.files)
}

/// [`plot_dir`] without printing.
pub fn plot_dir_report(input: &Path, out: &Path, format: Format) -> Result<Report> {
    plot_dir_report_with(input, out, format, &Options::default())
}

/// [`plot_dir_with`] without printing.
pub fn plot_dir_report_with(
    input: &Path,
    out: &Path,
    format: Format,
    opts: &Options,
) -> Result<Report> {
    if let Some(m) = &opts.metric {
        if metric_map::MapValue::parse(m).is_none() {
            bail!(
                "--metric {m:?}: not a metric of runs.parquet; expected one of {}, or {}",
                crate::sweep::METRICS.join(", "),
                metric_map::MapValue::RATES.join(", ")
            );
        }
    }
    if let Some(s) = opts.stat.as_deref() {
        if metric_map::Stat::parse(s).is_none() {
            bail!(
                "--stat {s:?}: expected one of {}",
                metric_map::Stat::NAMES.join(", ")
            );
        }
    }
    let mut inp = data::discover(input)?;
    inp.metric = opts.metric.clone();
    if opts.map_x.is_some() || opts.map_y.is_some() {
        robustness::check_axes(&inp, opts).map_err(|why| anyhow::anyhow!(why))?;
    }
    if inp.reference.is_none() && inp.runs.is_empty() && inp.table.is_none() {
        bail!(
            "{}: nothing to plot (expected reference.parquet, trace.parquet, run folders or runs.parquet)",
            input.display()
        );
    }
    let mut report = Report {
        notes: inp.notes.clone(),
        ..Report::default()
    };
    let (whole, files) = files::split_by_scenario(inp);
    if files.is_empty() {
        draw_kinds(&whole, opts, out, format, "", |_| true, &mut report)?;
        return Ok(report);
    }
    // several scenario files: one folder per file, never a figure across them, except the
    // comparisons that are across files by design
    for (name, part) in &files {
        if part.reference.is_none() && part.runs.is_empty() && part.table.is_none() {
            report.notes.push(format!(
                "{name}: only a calibration (drawn across the files, in skin_feasibility)"
            ));
            continue;
        }
        let dir = out.join(folder_name(name));
        let prefix = format!("{}/", folder_name(name));
        draw_kinds(
            part,
            opts,
            &dir,
            format,
            &prefix,
            |k| !k.across_files(),
            &mut report,
        )?;
    }
    draw_kinds(
        &whole,
        opts,
        out,
        format,
        "",
        |k| k.across_files(),
        &mut report,
    )?;
    Ok(report)
}

/// The folder of a scenario file's figures: its name, with anything but letters, digits, `-`,
/// `_` and `.` replaced.
pub fn folder_name(scenario: &str) -> String {
    scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Draws the kinds `which` selects into `out` (created on the first figure); skipped kinds are
/// reported as `<prefix><name>`.
fn draw_kinds(
    inp: &data::Inputs,
    opts: &Options,
    out: &Path,
    format: Format,
    prefix: &str,
    which: impl Fn(FigureKind) -> bool,
    report: &mut Report,
) -> Result<()> {
    let mkdir =
        || std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()));
    for spec in FIGURES.iter().filter(|s| which(s.kind)) {
        let skipped = |why: String| (format!("{prefix}{}", spec.name), why);
        if build::draws_itself(spec.kind) {
            mkdir()?;
            match build::draw_itself(spec.kind, inp, opts, out, format) {
                Ok(files) => report.files.extend(files),
                Err(why) => report.skipped.push(skipped(why)),
            }
            continue;
        }
        match build::build(spec.kind, inp, opts) {
            Ok(figs) => {
                mkdir()?;
                for f in figs {
                    report.files.extend(f.render(out, format)?);
                }
            }
            Err(why) => report.skipped.push(skipped(why)),
        }
    }
    // a folder the map's check created but nothing was drawn into
    if std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_none()) {
        let _ = std::fs::remove_dir(out);
    }
    Ok(())
}
