//! `refspread plot <results dir | run dir> [--out <dir>] [--format png|svg|both]`: the paper
//! figures from the Parquet outputs (see [`crate::plot`]).

use crate::plot::{plot_dir_with, Format, Options};
use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `refspread plot`.
#[derive(clap::Args, Debug, Clone)]
pub struct PlotArgs {
    /// A sweep folder (runs.parquet, traces/), a run folder (trace.parquet, summary.json), a
    /// folder of run folders, or a folder with reference.parquet.
    pub input: PathBuf,
    /// Output folder (default: <input>/figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Image format: png, svg or both.
    #[arg(long, default_value = "both")]
    pub format: String,
    /// The metric `outcome_vs_mismatch` draws against the impact timing and `metric_map` over
    /// two axes (a runs.parquet metric, docs/metrics.md; `metric_map` also takes `lifted` and
    /// `lifted_without_timeout`).
    #[arg(long, default_value = "peak_tau_jump")]
    pub metric: String,
    /// x axis of the robustness map (a sweep axis column, e.g. `perturbations.box_offset_y`;
    /// default: the sweep's first axis).
    #[arg(long)]
    pub map_x: Option<String>,
    /// y axis of the robustness map (default: the sweep's second axis).
    #[arg(long)]
    pub map_y: Option<String>,
    /// Variant the robustness map's difference panels subtract.
    #[arg(long, default_value = "no-rs")]
    pub map_baseline: String,
    /// The statistic of `--metric` per cell of `metric_map`: median, p90 or max.
    #[arg(long, default_value = "median")]
    pub stat: String,
}

pub fn main(args: &PlotArgs) -> Result<()> {
    let format = Format::parse(&args.format)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.input.join("figures"));
    let opts = Options {
        metric: Some(args.metric.clone()),
        map_x: args.map_x.clone(),
        map_y: args.map_y.clone(),
        map_baseline: Some(args.map_baseline.clone()),
        stat: Some(args.stat.clone()),
    };
    let files = plot_dir_with(&args.input, &out, format, &opts)?;
    for f in &files {
        println!("{}", f.display());
    }
    eprintln!("plot: wrote {} files to {}", files.len(), out.display());
    Ok(())
}
