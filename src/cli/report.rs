//! `refspread report <sweep dir> [--out FILE] [--baseline V] [--no-figures] [--max-mb MB]`: one
//! self-contained HTML page of a sweep (see [`crate::report`]).

use crate::control::Variant;
use crate::report::{self, ReportOptions};
use crate::sweep::compare::{self, CompareOptions};
use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Results folder of a sweep (its runs.parquet and manifest.json).
    pub results: PathBuf,
    /// Output HTML file (default: <results>/report.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Variant the paired differences subtract, as `compare --baseline` (a file without it uses
    /// its first variant, and the page says so).
    #[arg(long, value_enum, default_value_t = compare::DEFAULT_BASELINE)]
    pub baseline: Variant,
    /// Seed of the bootstrap resampling.
    #[arg(long, default_value_t = compare::DEFAULT_SEED)]
    pub seed: u64,
    /// Bootstrap resamples of the 95 % intervals.
    #[arg(long, default_value_t = compare::DEFAULT_RESAMPLES)]
    pub resamples: usize,
    /// Leave the figures out (tables only).
    #[arg(long)]
    pub no_figures: bool,
    /// The page's size limit (MB): figures that would pass it are left out, and listed.
    #[arg(long, default_value_t = 20.0)]
    pub max_mb: f64,
}

pub fn main(args: &ReportArgs) -> Result<()> {
    if !(args.max_mb.is_finite() && args.max_mb > 0.0) {
        bail!(
            "--max-mb {}: expected a size in MB greater than 0",
            args.max_mb
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.results.join("report.html"));
    let opts = ReportOptions {
        compare: CompareOptions {
            baseline: args.baseline,
            seed: args.seed,
            resamples: args.resamples,
        },
        no_figures: args.no_figures,
        max_bytes: ((args.max_mb * 1e6) as usize).max(1),
    };
    let (bytes, figures) = report::write(&args.results, &out, &opts)?;
    println!(
        "{}: {:.2} MB, {figures} figure{}",
        out.display(),
        bytes as f64 / 1e6,
        if figures == 1 { "" } else { "s" }
    );
    if bytes > opts.max_bytes {
        eprintln!(
            "warning: {}: the tables alone take {:.2} MB, over the {} MB limit (--max-mb): no figure embedded",
            out.display(),
            bytes as f64 / 1e6,
            args.max_mb
        );
    }
    Ok(())
}
