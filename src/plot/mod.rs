//! `refspread plot`: the paper figures of the bench (thesis chapter 4, Figs 2.3/2.4, 3.14, D.1/D.2
//! and sweep summaries), drawn with plotters from the Parquet outputs only (never running the
//! simulator).
//!
//! - [`data`]: reading `reference.parquet`, run folders (`trace.parquet` + `summary.json`),
//!   folders of run folders, and sweep folders (`runs.parquet`, `traces/`, `manifest.json`);
//! - [`figure`]: a small figure description (panels of solid/dashed series, τ markers, shaded
//!   mode bands, a mode bar, stacked bars, box plots, a legend strip) rendered to PNG and SVG;
//! - [`catalog`]: the figure kinds (file stem, thesis figure, caption) in one table;
//! - [`figures`]: one builder per figure kind ([`impact`], [`peaking`], [`robustness`]: the
//!   impact, error-peaking and robustness-map figures).
//!
//! Text in PNGs uses DejaVu Sans, compiled into the binary from `assets/fonts/` (see
//! `assets/fonts/LICENSE-DejaVu.txt`), so no system font is needed. SVGs name the
//! `sans-serif` family and leave the font to the viewer.

pub mod catalog;
pub mod data;
pub mod figure;
pub mod figures;
pub mod frontier;
pub mod impact;
pub mod input_peaks;
pub mod metric_map;
pub mod peaking;
pub mod robustness;

pub use catalog::{FigureKind, FIGURES};

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
pub static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// Registers the bundled font as plotters' `sans-serif` family (once).
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        use plotters::style::FontStyle;
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            if plotters::style::register_font("sans-serif", style, FONT_BYTES).is_err() {
                panic!("the bundled font assets/fonts/DejaVuSans.ttf is not a valid font");
            }
        }
    });
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
    Both,
}

impl Format {
    pub fn parse(s: &str) -> Result<Format> {
        Ok(match s {
            "png" => Format::Png,
            "svg" => Format::Svg,
            "both" => Format::Both,
            _ => bail!("--format {s:?}: expected png, svg or both"),
        })
    }

    pub fn png(self) -> bool {
        matches!(self, Format::Png | Format::Both)
    }

    pub fn svg(self) -> bool {
        matches!(self, Format::Svg | Format::Both)
    }
}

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
    /// The metric `outcome_vs_mismatch` draws (a column of runs.parquet, [`crate::sweep::METRICS`]);
    /// default `peak_tau_jump`.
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
    if let Some(s) = opts
        .stat
        .as_deref()
        .filter(|s| metric_map::Stat::parse(s).is_none())
    {
        bail!(
            "--stat {s:?}: expected one of {}",
            metric_map::Stat::NAMES.join(", ")
        );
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
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut report = Report {
        notes: inp.notes.clone(),
        ..Report::default()
    };
    for spec in &FIGURES {
        let drawn = match spec.kind {
            catalog::FigureKind::MetricMap => {
                Some(metric_map::from_inputs(&inp, opts, out, format))
            }
            catalog::FigureKind::Frontier => Some(
                frontier::frontier(
                    &inp,
                    opts.map_x.as_deref(),
                    opts.map_baseline.as_deref().unwrap_or("no-rs"),
                )
                .and_then(|figs| render_all(&figs, out, format)),
            ),
            _ => None,
        };
        if let Some(r) = drawn {
            match r {
                Ok(files) => report.files.extend(files),
                Err(why) => report.skipped.push((spec.name.to_string(), why)),
            }
            continue;
        }
        if spec.kind == catalog::FigureKind::RobustnessMap {
            match robustness::from_inputs(&inp, opts, out, format) {
                Ok(files) => report.files.extend(files),
                Err(why) => report.skipped.push((spec.name.to_string(), why)),
            }
            continue;
        }
        match figures::build(spec.kind, &inp) {
            Ok(figs) => {
                for f in figs {
                    report.files.extend(f.render(out, format)?);
                }
            }
            Err(why) => report.skipped.push((spec.name.to_string(), why)),
        }
    }
    Ok(report)
}

/// Renders figures, the error as the reason a figure was skipped.
fn render_all(
    figs: &[figure::Figure],
    out: &Path,
    format: Format,
) -> std::result::Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    for f in figs {
        files.extend(f.render(out, format).map_err(|e| format!("{e:#}"))?);
    }
    Ok(files)
}
